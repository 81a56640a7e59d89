"""Generate the ABHV model as an AUTO-07p C user file (func/stpnt/bcnd/icnd/fopt/pvls).

The file is printed from the sympy model of `abhv_auto.model` with common-subexpression
elimination; func returns the exact Jacobians (dfdu for ijac >= 1, dfdp for ijac >= 2).
The vehicle constants are compiled in as full-precision literals, so a parameter change
means a new file (named by content in the build cache), never hand-edited C.

One file serves both problems of the MODEL.md contract, picked at run time by NDIM
(as with one `e='abhv'` for every constants file): NDIM 4 (PAR(2) = phi) and NDIM 5
(U(5) = phi, F(5) = gamma - PAR(3)). `ndim=4` or `ndim=5` restricts it to one of them;
a schedule phi = p1(PAR(1)) (EBA step 2) implies NDIM 4.

`constraints` (abhv_auto.constraints) appends operational constraints, each with the
input it frees, as extra equations and unknowns: the file then serves NDIM 4 and
NDIM 4 + k (see constraints.py for the layout); [FlightPathAngle()] gives exactly the
NDIM 5 problem of the contract.

dfdp convention: column j (0-based) holds dF/dPAR(j+1); the file writes columns
PAR(1..2) for NDIM 4 and PAR(1..3) for NDIM 5 (unread parameters as zeros) and nothing
beyond, so any caller buffer of ndim x NPAR with NPAR >= 3 is safe (AUTO and the
bundled kernel allocate ndim x 36).
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple, Union

import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from .. import __version__
from .model import (NOMINAL_TRIM, Parameters, PhiSchedule, ScheduleLike, SymbolicRHS,
                    as_schedule, symbolic_rhs)

__all__ = ["generate_c", "write_model_c", "GENERATOR_VERSION"]

#: Bumped whenever the generated text changes for the same inputs.
GENERATOR_VERSION = "abhv_auto-codegen 1"

_RAD2DEG = repr(180.0 / math.pi)
_SCHED_PHI = "phi_sched"
_SCHED_DPHI = "dphi_sched"


class _Printer(C99CodePrinter):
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


_PRINTER = _Printer({"user_functions": {_SCHED_PHI: _SCHED_PHI, _SCHED_DPHI: _SCHED_DPHI}})


def _c(expr) -> str:
    return _PRINTER.doprint(expr)


def _block(targets: Sequence[str], exprs: Sequence[sympy.Expr], inputs: Dict[sympy.Symbol, str],
           indent: str = "    ") -> List[str]:
    """C statements assigning `exprs` to `targets`, with CSE temporaries.

    Only the inputs that the expressions read are declared (no unused variables).
    """
    temps, reduced = sympy.cse(list(exprs), symbols=sympy.numbered_symbols("w"))
    used = set()
    for e in [t[1] for t in temps] + list(reduced):
        used |= sympy.sympify(e).free_symbols
    lines = [f"{indent}const double {sym} = {src};" for sym, src in inputs.items() if sym in used]
    lines += [f"{indent}const double {sym} = {_c(e)};" for sym, e in temps]
    lines += [f"{indent}{t} = {_c(e)};" for t, e in zip(targets, reduced)]
    return lines


def _inputs(model: SymbolicRHS) -> Dict[sympy.Symbol, str]:
    """Map the model's symbols to the C lvalues they are read from."""
    inputs: Dict[sympy.Symbol, str] = {s: f"u[{i}]" for i, s in enumerate(model.u)}
    inputs.update({s: f"par[{k - 1}]" for k, s in model.par.items()})
    return inputs


def _problem_functions(model: SymbolicRHS) -> List[str]:
    """Static C functions abhv_f<N>, abhv_dfdu<N>, abhv_dfdp<N> for one NDIM."""
    n = model.ndim
    inputs = _inputs(model)
    dfdu = model.dfdu()
    dfdp = model.dfdp()
    sig = "const doublereal *u, const doublereal *par"
    out = [f"/* NDIM = {n}: F(U, PAR) */",
           f"static void abhv_f{n}({sig}, doublereal *f)", "{"]
    out += _unused(_block([f"f[{i}]" for i in range(n)], model.f, inputs))
    out += ["}", "",
            f"/* NDIM = {n}: dfdu[i + j*{n}] = dF(i+1)/dU(j+1), exact */",
            f"static void abhv_dfdu{n}({sig}, doublereal *dfdu)", "{"]
    out += _unused(_block([f"dfdu[{i + j * n}]" for j in range(n) for i in range(n)],
                          [dfdu[i, j] for j in range(n) for i in range(n)], inputs))
    out += ["}", "",
            f"/* NDIM = {n}: dfdp[i + j*{n}] = dF(i+1)/dPAR(j+1), exact, "
            f"columns PAR(1..{dfdp.shape[1]}) */",
            f"static void abhv_dfdp{n}({sig}, doublereal *dfdp)", "{"]
    out += _unused(_block([f"dfdp[{i + j * n}]" for j in range(dfdp.shape[1]) for i in range(n)],
                          [dfdp[i, j] for j in range(dfdp.shape[1]) for i in range(n)], inputs))
    out += ["}", ""]
    return out


def _unused(lines: List[str]) -> List[str]:
    """Prefix `(void)u;` / `(void)par;` when a body does not read them (some augmented
    problems have Jacobian blocks that are constant), keeping -Wextra quiet."""
    body = "\n".join(lines)
    voids = [f"    (void){name};" for name in ("u", "par")
             if not re.search(rf"\b{name}\[", body)]
    return voids + lines


def _schedule_c(schedule: PhiSchedule) -> List[str]:
    """phi = p1(delta_e [deg]) and its derivative, evaluated as scipy's CubicSpline does."""
    spline = schedule.spline()
    x = spline.x
    c = spline.c  # c[k, i]: coefficient of (x - x_i)^(3 - k) on interval i
    n = len(x)
    rows = ",\n".join("    {" + ", ".join(repr(float(c[k, i])) for k in range(4)) + "}"
                      for i in range(n - 1))
    return [
        f"/* phi = p1(delta_e [deg]): cubic spline ({schedule.bc_type}) through {n} nodes,",
        " * from scipy.interpolate.CubicSpline; outside the nodes the end polynomials",
        " * continue.  On interval i: sum_k sched_c[i][k] (x - sched_x[i])^(3-k). */",
        f"#define SCHED_N {n}",
        "static const double sched_x[SCHED_N] = {"
        + ", ".join(repr(float(a)) for a in x) + "};",
        "static const double sched_c[SCHED_N - 1][4] = {", rows, "};", "",
        "/* the interval i with sched_x[i] <= x < sched_x[i+1], clamped to the end intervals */",
        "static int sched_interval(double x)",
        "{",
        "    int lo = 0, hi = SCHED_N - 1;",
        "    while (hi - lo > 1) {",
        "        int mid = (lo + hi) / 2;",
        "        if (x >= sched_x[mid]) lo = mid; else hi = mid;",
        "    }",
        "    return lo;",
        "}", "",
        f"static double {_SCHED_PHI}(double x)",
        "{",
        "    const int i = sched_interval(x);",
        "    const double *k = sched_c[i], h = x - sched_x[i];",
        "    return ((k[0] * h + k[1]) * h + k[2]) * h + k[3];",
        "}", "",
        f"static double {_SCHED_DPHI}(double x)",
        "{",
        "    const int i = sched_interval(x);",
        "    const double *k = sched_c[i], h = x - sched_x[i];",
        "    return (3.0 * k[0] * h + 2.0 * k[1]) * h + k[2];",
        "}", "",
    ]


def _comment_safe(text: str) -> str:
    return text.replace("*/", "* /")


def _header(params: Parameters, ndims: Iterable[int], schedule: Optional[PhiSchedule]) -> List[str]:
    lines = [
        "/*",
        " * ABHV longitudinal model (Ma, alpha, theta, Q) as an AUTO-07p C user file.",
        f" * Generated by {GENERATOR_VERSION} (abhv_auto {__version__}); do not edit:",
        " * regenerate with abhv_auto.codegen.write_model_c().",
        f" * Parameter set sha256: {params.content_hash()}",
        f" * Problems (chosen by NDIM at run time): {', '.join(f'NDIM = {n}' for n in ndims)}",
        " *   U(1..4) = Ma, alpha [rad], theta [rad], Q [rad/s];  PAR(1) = delta_e [deg]",
    ]
    if schedule is not None:
        lines.append(" *   phi = p1(PAR(1)) from the compiled schedule below; PAR(2) is not read"
                     f" (schedule sha256 {schedule.content_hash()})")
    else:
        if 4 in ndims:
            lines.append(" *   NDIM 4: PAR(2) = phi")
        if 5 in ndims:
            lines.append(" *   NDIM 5: U(5) = phi, F(5) = (theta - alpha) - PAR(3)*pi/180,"
                         " PAR(3) = gamma_c [deg]")
    lines += [
        " *   pvls: PAR(4) = gamma, PAR(5) = alpha, PAR(6) = theta [deg], PAR(7) = phi",
        " *   func: exact dfdu (ijac >= 1) and dfdp (ijac >= 2), column-major; dfdp columns",
        " *   PAR(1..2) (NDIM 4) / PAR(1..3) (NDIM 5) are written, no others.",
        " * Compile with -std=gnu17 (the header's `static int func();` needs pre-C23 rules).",
        " */",
    ]
    return lines


def _constants_c(params: Parameters) -> List[str]:
    out = ["/* vehicle and model constants: name = value; unit; provenance */"]
    for row in params.describe():
        out.append(f"static const double P_{row.name} = {row.value!r}; "
                   f"/* {_comment_safe(row.unit)}; {_comment_safe(row.provenance)} */")
    return out + [""]


def generate_c(params: Optional[Parameters] = None, ndim: Optional[int] = None,
               schedule: ScheduleLike = None, constraints=None) -> str:
    """The complete C user file for `params` (default: MODEL.md's set).

    ndim: None (default) for a file serving NDIM 4 and 5, or 4 / 5 for one problem
    (func, stpnt and pvls return -1 for any other NDIM).
    schedule: (delta_e_nodes_deg, phi_nodes[, bc_type]) or a PhiSchedule: phi becomes a
    cubic spline of PAR(1) compiled into the file (NDIM 4 only).
    constraints: a sequence of abhv_auto.constraints.Constraint: the file serves NDIM 4
    and the augmented NDIM 4 + len(constraints) (ndim None), or one of them; not
    together with a schedule.
    """
    params = Parameters.default() if params is None else params
    schedule = as_schedule(schedule)
    if constraints:
        from .constraints import as_constraints, is_ndim5_contract
        constraints = as_constraints(constraints)
        if schedule is not None:
            raise ValueError("a phi(delta_e) schedule and constraints cannot be combined: "
                             "the schedule is for the unconstrained 4-state system")
        if not is_ndim5_contract(constraints):
            return _generate_constrained(params, ndim, constraints)
        # gamma = gamma_c freeing phi IS the contract's NDIM 5 problem: the same file
    if ndim is None:
        ndims = (4,) if schedule is not None else (4, 5)
    elif ndim in (4, 5):
        if schedule is not None and ndim != 4:
            raise ValueError("a phi(delta_e) schedule applies to the 4-state system only "
                             "(ndim=4); for ndim 5 phi is the state U(5)")
        ndims = (ndim,)
    else:
        raise ValueError(f"ndim must be None (both), 4 or 5, got {ndim!r}")

    out = _header(params, ndims, schedule)
    out += ['#include "auto_f2c.h"', ""]
    out += _constants_c(params)
    if schedule is not None:
        out += _schedule_c(schedule)
    for n in ndims:
        out += _problem_functions(symbolic_rhs(params, ndim=n, schedule=schedule,
                                               substitute=False))
    out += _auto_routines(ndims, schedule)
    return "\n".join(out) + "\n"


def _pvls_head(ndim_ok: str, phi_src: str) -> List[str]:
    """pvls up to PAR(7): the outputs every generated model has (MODEL.md's contract)."""
    return ["int pvls(integer ndim, const doublereal *u, doublereal *par)",
            "{",
            f"    const double rad2deg = {_RAD2DEG};",
            f"    if ({ndim_ok}) return -1;",
            "    par[3] = (u[2] - u[1]) * rad2deg; /* gamma [deg] */",
            "    par[4] = u[1] * rad2deg;          /* alpha [deg] */",
            "    par[5] = u[2] * rad2deg;          /* theta [deg] */",
            f"    par[6] = {phi_src}; /* phi */"]


def _auto_routines(ndims: Sequence[int], schedule: Optional[PhiSchedule]) -> List[str]:
    """func, stpnt, pvls and the bcnd/icnd/fopt stubs with AUTO's prototypes."""
    t = NOMINAL_TRIM
    out = ["int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,",
           "         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)",
           "{",
           "    (void)icp;"]
    for n in ndims:
        out += [f"    if (ndim == {n}) {{",
                f"        abhv_f{n}(u, par, f);",
                f"        if (ijac >= 1) abhv_dfdu{n}(u, par, dfdu);",
                f"        if (ijac >= 2) abhv_dfdp{n}(u, par, dfdp);",
                "        return 0;",
                "    }"]
    ndim_ok = " && ".join(f"ndim != {n}" for n in ndims)
    out += ["    return -1; /* an NDIM this file does not implement */", "}", "",
            "/* the nominal level-flight trim of MODEL.md (alpha = theta = 1.6473636 deg);",
            " * the same constant for every t of a periodic start */",
            "int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)",
            "{",
            "    (void)t;",
            f"    if ({ndim_ok}) return -1;",
            f"    par[0] = {t.de_deg!r}; /* delta_e [deg] */",
            f"    par[1] = {t.phi!r}; /* phi */",
            f"    par[2] = {t.gamma_c_deg!r}; /* gamma_c [deg] */"]
    out += [f"    u[{i}] = {v!r};" for i, v in enumerate(t.u)]
    if 5 in ndims:
        out += [f"    if (ndim == 5) u[4] = {t.phi!r};"]
    if schedule is not None:
        phi_src = f"{_SCHED_PHI}(par[0])"
    elif 5 in ndims and 4 in ndims:
        phi_src = "ndim == 5 ? u[4] : par[1]"
    elif 5 in ndims:
        phi_src = "u[4]"
    else:
        phi_src = "par[1]"
    out += ["    return 0;", "}", ""] + _pvls_head(ndim_ok, phi_src)
    out += ["    return 0;",
            "}", "",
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
            "}"]
    return out


def write_model_c(path: Union[str, Path], params: Optional[Parameters] = None,
                  ndim: Optional[int] = None, schedule: ScheduleLike = None,
                  constraints=None) -> Path:
    """Write `generate_c(params, ndim, schedule, constraints)` to `path`; returns the path."""
    path = Path(path)
    path.write_text(generate_c(params, ndim=ndim, schedule=schedule, constraints=constraints))
    return path


# ---------------------------------------------------------------------------
# constrained (augmented) problems

def _generate_constrained(params: Parameters, ndim: Optional[int], constraints) -> str:
    from .constraints import as_constraints, augmented_rhs
    cs = as_constraints(constraints)
    n = 4 + len(cs)
    if ndim is None:
        ndims: Tuple[int, ...] = (4, n)
    elif ndim in (4, n):
        ndims = (int(ndim),)
    else:
        raise ValueError(f"with {len(cs)} constraint(s) the file serves NDIM 4 and {n}; "
                         f"ndim must be None, 4 or {n}, got {ndim!r}")
    models = {k: (symbolic_rhs(params, ndim=4, substitute=False) if k == 4
                  else augmented_rhs(params, cs, substitute=False)) for k in ndims}
    out = _constrained_header(params, ndims, cs, {k: m.dfdp().shape[1] for k, m in models.items()})
    out += ['#include "auto_f2c.h"', ""]
    out += _constants_c(params)
    for k in ndims:
        out += _problem_functions(models[k])
    out += _constrained_routines(ndims, cs)
    return "\n".join(out) + "\n"


def _constrained_header(params: Parameters, ndims: Sequence[int], cs,
                        dfdp_columns: Dict[int, int]) -> List[str]:
    from .constraints import FREEABLE
    n = 4 + len(cs)
    lines = [
        "/*",
        " * ABHV longitudinal model (Ma, alpha, theta, Q) with operational constraints,",
        " * as an AUTO-07p C user file.",
        f" * Generated by {GENERATOR_VERSION} (abhv_auto {__version__}); do not edit:",
        " * regenerate with abhv_auto.codegen.write_model_c(..., constraints=...).",
        f" * Parameter set sha256: {params.content_hash()}",
        f" * Problems (chosen by NDIM at run time): {', '.join(f'NDIM = {k}' for k in ndims)}",
        " *   U(1..4) = Ma, alpha [rad], theta [rad], Q [rad/s];  PAR(1) = delta_e [deg]",
    ]
    if 4 in ndims:
        lines.append(" *   NDIM 4: PAR(2) = phi")
    if n in ndims:
        lines.append(f" *   NDIM {n}: {len(cs)} constraint(s), each freeing one input:")
        for j, c in enumerate(cs):
            index, unit = FREEABLE[c.frees]
            lines.append(_comment_safe(
                f" *     U({5 + j}) = {c.frees} [{unit}] (PAR({index}) not read), "
                f"F({5 + j}) = {c.quantity} - PAR({c.target_index}), "
                f"PAR({c.target_index}) = {c.target_name} [{c.unit}]"))
    lines.append(" *   pvls: PAR(4) = gamma, PAR(5) = alpha, PAR(6) = theta [deg], PAR(7) = phi")
    if n in ndims and any(c.frees == "de" for c in cs):
        lines.append(f" *   pvls, NDIM {n}: PAR(10) = delta_e [deg] (a state there)")
    lines += [
        " *   func: exact dfdu (ijac >= 1) and dfdp (ijac >= 2), column-major; dfdp columns",
        " *   " + " / ".join(f"PAR(1..{dfdp_columns[k]}) (NDIM {k})" for k in ndims)
        + " are written, no others.",
        " * Compile with -std=gnu17 (the header's `static int func();` needs pre-C23 rules).",
        " */",
    ]
    return lines


def _constrained_routines(ndims: Sequence[int], cs) -> List[str]:
    """func/stpnt/pvls (and the stubs) of a constrained file: stpnt is the nominal trim,
    with each freed input's nominal value as its state and each target at its value
    there, so every constraint holds exactly at the start."""
    t = NOMINAL_TRIM
    n = 4 + len(cs)
    nominal_input = {"de": t.de_deg, "phi": t.phi}
    std = _auto_routines(ndims, None)
    start = std.index("int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)")
    stop = std.index("int bcnd(integer ndim, const doublereal *par, const integer *icp, integer nbc,")
    ndim_ok = " && ".join(f"ndim != {k}" for k in ndims)
    routines = ["int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)",
                "{",
                "    (void)t;",
                f"    if ({ndim_ok}) return -1;",
                f"    par[0] = {t.de_deg!r}; /* delta_e [deg] */",
                f"    par[1] = {t.phi!r}; /* phi */",
                f"    par[2] = {t.gamma_c_deg!r}; /* gamma_c [deg] */"]
    routines += [f"    u[{i}] = {v!r};" for i, v in enumerate(t.u)]
    if n in ndims:
        routines.append(f"    if (ndim == {n}) {{")
        for j, c in enumerate(cs):
            routines.append(f"        u[{4 + j}] = {nominal_input[c.frees]!r}; /* {c.frees} */")
        for c in cs:
            if c.target_index != 3:  # PAR(3) is set above, for every NDIM
                routines.append(f"        par[{c.target_index - 1}] = {c.nominal_target()!r};"
                                f" /* {c.target_name} [{c.unit}] */")
        routines.append("    }")
    phi_src = "par[1]"
    de_src = None
    for j, c in enumerate(cs):
        if c.frees == "phi":
            phi_src = f"ndim == {n} ? u[{4 + j}] : par[1]" if 4 in ndims else f"u[{4 + j}]"
        else:
            de_src = f"u[{4 + j}]"
    if n not in ndims:
        phi_src, de_src = "par[1]", None
    routines += ["    return 0;", "}", ""] + _pvls_head(ndim_ok, phi_src)
    if de_src is not None:
        routines.append(f"    if (ndim == {n}) par[9] = {de_src}; /* delta_e [deg] */")
    routines += ["    return 0;", "}", ""]
    return std[:start] + routines + std[stop:]
