"""sympy expressions printed as the C of an AUTO user file: the one printer of the package.

Both generated models use it: a model written in Python (engine/symbolic.py) and the
ABHV vehicle (vehicle/codegen.py).  What it prints:

* ``c_expr``: one expression as C99, with small integer powers as products (x*x is
  exact and faster than pow), pi and floats as full-precision literals (no M_PI).
* ``assign_block``: C statements assigning expressions to targets, with common
  subexpressions (sympy.cse) as ``const double`` temporaries; only the inputs the
  expressions read are declared, so gcc -Wall stays quiet.
* ``problem_functions``: the static F, dF/dU and dF/dPAR functions of one NDIM, the
  derivatives written column-major as AUTO's func expects them (exact, JAC = 1).
"""
from __future__ import annotations

import math
import re
from typing import Dict, List, Mapping, Optional, Sequence

import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

__all__ = ["CPrinter", "c_expr", "assign_block", "problem_functions", "void_unused",
           "jacobians", "comment_safe", "STUB_ROUTINES"]


class CPrinter(C99CodePrinter):
    """C99 printer: small integer powers as products, pi as a literal (no M_PI needed)."""

    def _print_Pow(self, expr):
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
            factor = self.parenthesize(base, precedence(expr), strict=True)
            prod = "(" + "*".join([factor] * abs(int(exp))) + ")"
            return prod if exp > 0 else "(1.0/" + prod + ")"
        return super()._print_Pow(expr)

    def _print_Pi(self, expr):
        return repr(math.pi)

    def _print_Float(self, expr):
        return repr(float(expr))


_PRINTERS: Dict[tuple, CPrinter] = {}


def _printer(user_functions: Optional[Mapping[str, str]]) -> CPrinter:
    key = tuple(sorted((user_functions or {}).items()))
    p = _PRINTERS.get(key)
    if p is None:
        p = _PRINTERS[key] = CPrinter({"user_functions": dict(key)})
    return p


def c_expr(expr, user_functions: Optional[Mapping[str, str]] = None) -> str:
    """`expr` as one C99 expression; `user_functions`: sympy function name -> C name
    (functions the generated file defines itself, e.g. a compiled spline)."""
    return _printer(user_functions).doprint(expr)


def assign_block(targets: Sequence[str], exprs: Sequence[sympy.Expr],
                 inputs: Mapping[sympy.Symbol, str], indent: str = "    ",
                 user_functions: Optional[Mapping[str, str]] = None) -> List[str]:
    """C statements assigning `exprs` to `targets`, with CSE temporaries w0, w1, ...

    `inputs` maps the symbols to the C lvalues they are read from (u[0], par[1]); only
    the inputs that the expressions read are declared (no unused variables).
    """
    temps, reduced = sympy.cse(list(exprs), symbols=sympy.numbered_symbols("w"))
    used = set()
    for e in [t[1] for t in temps] + list(reduced):
        used |= sympy.sympify(e).free_symbols
    lines = [f"{indent}const double {sym} = {src};" for sym, src in inputs.items() if sym in used]
    lines += [f"{indent}const double {sym} = {c_expr(e, user_functions)};" for sym, e in temps]
    lines += [f"{indent}{t} = {c_expr(e, user_functions)};" for t, e in zip(targets, reduced)]
    return lines


def void_unused(lines: List[str], names: Sequence[str] = ("u", "par")) -> List[str]:
    """Prefix `(void)u;` / `(void)par;` when a body does not read them (a constant
    Jacobian block, a right-hand side free of parameters), keeping -Wextra quiet."""
    body = "\n".join(lines)
    voids = [f"    (void){name};" for name in names
             if not re.search(rf"\b{name}\[", body)]
    return voids + lines


def jacobians(f: Sequence[sympy.Expr], states: Sequence[sympy.Symbol],
              par_columns: Sequence[Optional[sympy.Symbol]]):
    """(dF/dU, dF/dPAR) as sympy matrices; par_columns[j] is the symbol of PAR(j+1), or
    None for a parameter the model does not read (a zero column)."""
    F = sympy.Matrix(list(f))
    dfdu = F.jacobian(list(states))
    cols = [F.diff(p) if p is not None else sympy.zeros(len(f), 1) for p in par_columns]
    dfdp = sympy.Matrix.hstack(*cols) if cols else sympy.zeros(len(f), 0)
    return dfdu, dfdp


def problem_functions(prefix: str, f: Sequence[sympy.Expr], dfdu, dfdp,
                      inputs: Mapping[sympy.Symbol, str],
                      user_functions: Optional[Mapping[str, str]] = None) -> List[str]:
    """Static C functions <prefix>_f<N>, <prefix>_dfdu<N>, <prefix>_dfdp<N> for one NDIM
    N = len(f): F(U, PAR) and its exact derivatives, column-major
    (dfdu[i + j*N] = dF(i+1)/dU(j+1), dfdp[i + j*N] = dF(i+1)/dPAR(j+1)); dfdp writes
    the columns PAR(1..dfdp.shape[1]) and no others."""
    n = len(f)
    uf = user_functions
    sig = "const doublereal *u, const doublereal *par"
    out = [f"/* NDIM = {n}: F(U, PAR) */",
           f"static void {prefix}_f{n}({sig}, doublereal *f)", "{"]
    out += void_unused(assign_block([f"f[{i}]" for i in range(n)], list(f), inputs,
                                    user_functions=uf))
    out += ["}", "",
            f"/* NDIM = {n}: dfdu[i + j*{n}] = dF(i+1)/dU(j+1), exact */",
            f"static void {prefix}_dfdu{n}({sig}, doublereal *dfdu)", "{"]
    out += void_unused(assign_block([f"dfdu[{i + j * n}]" for j in range(n) for i in range(n)],
                                    [dfdu[i, j] for j in range(n) for i in range(n)], inputs,
                                    user_functions=uf))
    m = dfdp.shape[1]
    out += ["}", "",
            f"/* NDIM = {n}: dfdp[i + j*{n}] = dF(i+1)/dPAR(j+1), exact, "
            f"columns PAR(1..{m}) */",
            f"static void {prefix}_dfdp{n}({sig}, doublereal *dfdp)", "{"]
    out += void_unused(assign_block([f"dfdp[{i + j * n}]" for j in range(m) for i in range(n)],
                                    [dfdp[i, j] for j in range(m) for i in range(n)], inputs,
                                    user_functions=uf))
    out += ["}", ""]
    return out


def comment_safe(text: str) -> str:
    """`text` made safe inside a C block comment."""
    return text.replace("*/", "* /")


#: bcnd, icnd and fopt with AUTO's prototypes, for problems without boundary or integral
#: conditions or an objective (every user file defines all six routines)
STUB_ROUTINES = [
    "int bcnd(integer ndim, const doublereal *par, const integer *icp, integer nbc,",
    "         const doublereal *u0, const doublereal *u1, integer ijac, doublereal *fb,",
    "         doublereal *dbc)",
    "{",
    "    (void)ndim; (void)par; (void)icp; (void)nbc; (void)u0; (void)u1; (void)ijac;",
    "    (void)fb; (void)dbc;",
    "    return 0;",
    "}", "",
    "int icnd(integer ndim, const doublereal *par, const integer *icp, integer nint,",
    "         const doublereal *u, const doublereal *uold, const doublereal *udot,",
    "         const doublereal *upold, integer ijac, doublereal *fi, doublereal *dint)",
    "{",
    "    (void)ndim; (void)par; (void)icp; (void)nint; (void)u; (void)uold; (void)udot;",
    "    (void)upold; (void)ijac; (void)fi; (void)dint;",
    "    return 0;",
    "}", "",
    "int fopt(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,",
    "         integer ijac, doublereal *fs, doublereal *dfdu, doublereal *dfdp)",
    "{",
    "    (void)ndim; (void)u; (void)icp; (void)par; (void)ijac; (void)fs; (void)dfdu;",
    "    (void)dfdp;",
    "    return 0;",
    "}",
]
