"""Models written in Python: sympy right-hand sides printed as an AUTO C user file.

    import sympy as sp, abhv_auto
    x, y, a, b = sp.symbols("x y a b")
    bru = abhv_auto.Model([x, y], [a, b], [a - (b + 1) * x + x**2 * y, b * x - x**2 * y],
                          start={a: 1.0, b: 0.5, x: 1.0, y: 0.5}, name="brusselator")
    res = abhv_auto.run("c.brusselator.1", equations=bru, outdir="out")

The model is generated to C with its exact first derivatives (dF/dU and dF/dPAR, so
JAC = 1 is honoured), common subexpressions shared (sympy.cse) - the same printer as
the ABHV vehicle's generated model (engine/ccode.py) - then compiled and loaded like
any user file.  Both steps are cached by content: the C file is named by a hash of the
model's expressions and the generator, the library by the C text as for every user
file, so an unchanged model is neither regenerated nor recompiled.

A Model is an ``os.PathLike`` to its generated C file, so everything that takes a C user
file path takes a Model (``run(equations=model)``, ``load_equations(model)``).

``Model.from_function(fn, states, parameters)`` traces a plain Python function of
numpy-like operations ``fn(u, p)`` or ``fn(u, p, xp)`` with sympy symbols: ``u`` and
``p`` are arrays of symbols (0-based, p[k-1] is PAR(k); names also work: ``p.a``,
``p['a']``), ``xp`` a numpy-like namespace of sympy functions (xp.exp, xp.sin, xp.where,
...), so the same function also runs numerically with ``xp=numpy``.
"""
from __future__ import annotations

import inspect
import json
import math
import re
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Union

import sympy

from . import ccode
from .build import BUILD_STATS, Equations, atomic_write, cache_dir, load_source, sha
from .constants import NPARX

__all__ = ["Model", "xp"]

#: Bumped whenever the generated text changes for the same model.
GENERATOR_VERSION = "abhv_auto-symbolic 1"

SymbolLike = Union[sympy.Symbol, str]
#: PAR(1), PAR(2), ... in order, or {index: symbol-or-name} (or {symbol-or-name: index})
ParametersLike = Union[Sequence[SymbolLike], Mapping[Any, Any]]

# identifiers of the generated C that a model's symbol may not take (C keywords, the
# routines' arguments, the CSE temporaries w0, w1, ..., the math library's names)
_C_RESERVED = set("""auto break case char const continue default do double else enum extern
float for goto if inline int long register restrict return short signed sizeof static struct
switch typedef union unsigned void volatile while _Bool _Complex _Imaginary
u par f dfdu dfdp ndim icp ijac t integer doublereal main exp log sin cos tan sqrt pow fabs
fmax fmin atan2 sinh cosh tanh asin acos atan asinh acosh atanh erf erfc tgamma lgamma floor
ceil round trunc fmod hypot cbrt log10 log2 log1p exp2 expm1 abs M_PI M_E NAN INFINITY
HUGE_VAL""".split())
_C_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def _c_name(name: str, fallback: str, taken: set) -> str:
    """`name` when it is a usable C identifier, else `fallback` (U_1, PAR_2)."""
    ok = (_C_NAME.match(name) and name not in _C_RESERVED and not re.match(r"^w\d+$", name)
          and name not in taken)
    out = name if ok else fallback
    taken.add(out)
    return out


def _as_symbol(s: SymbolLike, what: str) -> sympy.Symbol:
    if isinstance(s, str):
        if not s.strip():
            raise ValueError(f"{what}: an empty name")
        return sympy.Symbol(s.strip())
    if isinstance(s, sympy.Symbol):
        return s
    raise TypeError(f"{what}: expected a sympy Symbol or a name, got {type(s).__name__} {s!r}")


def _parameter_table(parameters: ParametersLike) -> Dict[int, sympy.Symbol]:
    """{AUTO index: symbol} from a sequence (PAR(1), PAR(2), ...) or a mapping
    {index: symbol-or-name} (or {symbol-or-name: index})."""
    if isinstance(parameters, Mapping):
        table = {}
        for k, v in parameters.items():
            index, sym = (k, v) if isinstance(k, int) else (v, k)
            if not isinstance(index, int) or isinstance(index, bool):
                raise TypeError(f"parameters: {k!r}: {v!r} pairs a name with no integer "
                                "PAR index (use {1: a, 2: b} or {a: 1, b: 2})")
            table[int(index)] = _as_symbol(sym, f"parameter PAR({index})")
    else:
        table = {i + 1: _as_symbol(s, f"parameter PAR({i + 1})")
                 for i, s in enumerate(parameters)}
    for index in table:
        if not 1 <= index <= NPARX:
            raise ValueError(f"parameter index PAR({index}) is out of range 1..{NPARX}")
    return dict(sorted(table.items()))


class Model:
    """An AUTO problem written in Python (sympy), run through the generated C.

    states: the unknowns U(1..NDIM), sympy Symbols or names.
    parameters: PAR(1), PAR(2), ... as a sequence, or a mapping {index: symbol} (e.g.
        ``{1: a, 2: b, 11: T}``); names are the symbols' names.
    rhs: F(1..NDIM) as sympy expressions of the states and parameters (a sequence in
        state order, or a mapping {state: expression}).
    start: the start point stpnt returns (IRS = 0): {state-or-parameter (symbol or
        name): value}; states not given start at 0, parameters at 0.
    outputs: pvls, {PAR index (or a parameter's symbol/name): expression}: values the
        b. and s. files carry as parameters (on periodic branches evaluated at the
        orbit's first mesh point, as AUTO's pvls U is).
    name: the stem of the generated file (and of the library).

    ``model.c_source()`` is the generated C text, ``model.source_path()`` the file in
    the build cache, ``model.load()`` the compiled `Equations`; ``os.fspath(model)``
    is that file, so ``run(constants, equations=model)`` runs it.
    """

    def __init__(self, states: Sequence[SymbolLike], parameters: ParametersLike,
                 rhs: Union[Sequence[Any], Mapping[SymbolLike, Any]], *,
                 start: Optional[Mapping[SymbolLike, float]] = None,
                 outputs: Optional[Mapping[Union[int, SymbolLike], Any]] = None,
                 name: str = "model") -> None:
        self.name = str(name)
        if not re.match(r"^[A-Za-z0-9_.+-]+$", self.name):
            raise ValueError(f"model name {self.name!r}: use letters, digits and _ . + - "
                             "(it names the generated file)")
        self.states: List[sympy.Symbol] = [_as_symbol(s, f"state U({i + 1})")
                                           for i, s in enumerate(states)]
        if not self.states:
            raise ValueError(f"model {self.name!r}: no states")
        self.parameters: Dict[int, sympy.Symbol] = _parameter_table(parameters)
        known = self.states + list(self.parameters.values())
        names = [s.name for s in known]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"model {self.name!r}: {', '.join(dup)} named twice among the "
                             "states and parameters")
        self._by_name = {s.name: s for s in known}
        self.rhs: List[sympy.Expr] = self._rhs_list(rhs)
        self.outputs: Dict[int, sympy.Expr] = self._outputs(outputs or {})
        self.start: Dict[sympy.Symbol, float] = self._start(start or {})
        self._path: Optional[Path] = None

    # ------------------------------------------------------------ construction
    @classmethod
    def from_function(cls, fn: Callable[..., Any], states: Sequence[SymbolLike],
                      parameters: ParametersLike, **kwargs: Any) -> "Model":
        """A Model from a Python function ``fn(u, p)`` or ``fn(u, p, xp)`` returning
        F(1..NDIM), traced with sympy symbols: ``u`` an array of the states, ``p`` of
        PAR(1..max index) (0-based: p[1] is PAR(2); also p.b, p['b']), ``xp`` the
        numpy-like namespace ``abhv_auto.engine.symbolic.xp``.  Keywords as for Model
        (start=, outputs=, name=; name defaults to the function's name)."""
        import numpy as np
        sts = [_as_symbol(s, f"state U({i + 1})") for i, s in enumerate(states)]
        table = _parameter_table(parameters)
        u = np.array(sts, dtype=object)
        p = _Parameters(table)
        nargs = _positional_count(fn)
        try:
            out = fn(u, p, xp) if nargs >= 3 else fn(u, p)
        except TypeError as exc:
            raise TypeError(f"tracing {getattr(fn, '__name__', fn)!r} with sympy symbols "
                            f"failed: {exc} (use xp.exp, xp.sin, ... of the third argument "
                            "for functions: numpy's own do not take symbols)") from None
        if isinstance(out, sympy.MatrixBase):
            out = list(out)
        out = list(np.asarray(out, dtype=object).ravel())
        kwargs.setdefault("name", getattr(fn, "__name__", "model").strip("<>") or "model")
        return cls(sts, table, out, **kwargs)

    def _rhs_list(self, rhs: Any) -> List[sympy.Expr]:
        if isinstance(rhs, Mapping):
            by_state = {self._symbol(k, "rhs"): v for k, v in rhs.items()}
            missing = [s.name for s in self.states if s not in by_state]
            if missing:
                raise ValueError(f"model {self.name!r}: rhs has no equation for "
                                 f"{', '.join(missing)}")
            rhs = [by_state[s] for s in self.states]
        rhs = list(rhs)
        if len(rhs) != len(self.states):
            raise ValueError(f"model {self.name!r}: {len(rhs)} right-hand side(s) for "
                             f"{len(self.states)} state(s)")
        return [self._expr(e, f"F({i + 1})") for i, e in enumerate(rhs)]

    def _outputs(self, outputs: Mapping) -> Dict[int, sympy.Expr]:
        out: Dict[int, sympy.Expr] = {}
        for k, e in outputs.items():
            index: Optional[int]
            if isinstance(k, int) and not isinstance(k, bool):
                index = k
            else:
                sym = self._symbol(k, "outputs")
                index = next((i for i, s in self.parameters.items() if s == sym), None)
                if index is None:
                    raise ValueError(f"model {self.name!r}: output {k!r} is not a parameter "
                                     "(give its PAR index)")
            if not 1 <= index <= NPARX:
                raise ValueError(f"model {self.name!r}: output PAR({index}) is out of range "
                                 f"1..{NPARX}")
            read = set().union(*(f.free_symbols for f in self.rhs))
            if self.parameters.get(index) in read:
                raise ValueError(f"model {self.name!r}: output PAR({index}) is "
                                 f"{self.parameters[index].name}, which the right-hand side "
                                 "reads: pvls would overwrite it (give the output its own "
                                 "PAR index)")
            out[index] = self._expr(e, f"output PAR({index})")
        return dict(sorted(out.items()))

    def _start(self, start: Mapping) -> Dict[sympy.Symbol, float]:
        out: Dict[sympy.Symbol, float] = {}
        for k, v in start.items():
            sym = self._symbol(k, "start")
            try:
                value = float(v)
            except (TypeError, ValueError):
                raise ValueError(f"model {self.name!r}: start value of {sym.name} is not a "
                                 f"number: {v!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"model {self.name!r}: start value of {sym.name} is not "
                                 f"finite: {value!r}")
            out[sym] = value
        return out

    def _symbol(self, key: Any, where: str) -> sympy.Symbol:
        name = key.name if isinstance(key, sympy.Symbol) else str(key)
        if name not in self._by_name:
            raise ValueError(f"model {self.name!r}: {where}: {name!r} is neither a state nor "
                             f"a parameter (known: {', '.join(self._by_name)})")
        return self._by_name[name]

    def _expr(self, e: Any, where: str) -> sympy.Expr:
        try:
            expr = sympy.sympify(e)
        except (sympy.SympifyError, TypeError) as exc:
            raise ValueError(f"model {self.name!r}: {where} is not an expression: {exc}") from None
        if not isinstance(expr, sympy.Expr):
            raise ValueError(f"model {self.name!r}: {where} is not a scalar expression: {expr!r}")
        twins = sorted(s.name for s in expr.free_symbols
                       if s.name in self._by_name and self._by_name[s.name] != s)
        if twins:
            raise ValueError(f"model {self.name!r}: {where} uses a symbol {', '.join(twins)} "
                             "with other assumptions than the declared one of that name: use "
                             "the same Symbol in both places")
        extra = sorted(s.name for s in expr.free_symbols if s.name not in self._by_name)
        if extra:
            raise ValueError(f"model {self.name!r}: {where} uses {', '.join(extra)}, which "
                             "is neither a state nor a parameter")
        if expr.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            raise ValueError(f"model {self.name!r}: {where} is not finite: {expr}")
        return expr

    # ------------------------------------------------------------ views
    @property
    def ndim(self) -> int:
        """NDIM: the number of states."""
        return len(self.states)

    @property
    def unames(self) -> Dict[int, str]:
        """{i: name} of the states, as a constants file's unames."""
        return {i + 1: s.name for i, s in enumerate(self.states)}

    @property
    def parnames(self) -> Dict[int, str]:
        """{i: name} of the parameters, as a constants file's parnames."""
        return {i: s.name for i, s in self.parameters.items()}

    def __repr__(self) -> str:
        return (f"<Model {self.name!r}: U = ({', '.join(s.name for s in self.states)}), "
                f"PAR = {{{', '.join(f'{i}: {s.name}' for i, s in self.parameters.items())}}}>")

    # ------------------------------------------------------------ generation
    def _c_symbols(self) -> Dict[sympy.Symbol, sympy.Symbol]:
        """The model's symbols -> real symbols with C-safe names (real: d|x|/dx is
        sign(x), not a complex derivative)."""
        taken: set = set()
        sub = {s: sympy.Symbol(_c_name(s.name, f"U_{i + 1}", taken), real=True)
               for i, s in enumerate(self.states)}
        sub.update({s: sympy.Symbol(_c_name(s.name, f"PAR_{k}", taken), real=True)
                    for k, s in self.parameters.items()})
        return sub

    def c_source(self) -> str:
        """The generated AUTO C user file (func with exact dfdu/dfdp, stpnt, pvls)."""
        sub = self._c_symbols()
        states = [sub[s] for s in self.states]
        f = [e.xreplace(sub) for e in self.rhs]
        ncols = max(self.parameters, default=0)
        columns = [sub.get(self.parameters.get(j)) for j in range(1, ncols + 1)]
        dfdu, dfdp = ccode.jacobians(f, states, columns)
        inputs = {sub[s]: f"u[{i}]" for i, s in enumerate(self.states)}
        inputs.update({sub[s]: f"par[{k - 1}]" for k, s in self.parameters.items()})
        n = self.ndim
        try:
            body = ccode.problem_functions("model", f, dfdu, dfdp, inputs)
            pvls = ccode.assign_block([f"par[{k - 1}]" for k in self.outputs],
                                      [e.xreplace(sub) for e in self.outputs.values()], inputs)
        except sympy.printing.codeprinter.PrintMethodNotImplementedError as exc:
            what = str(exc).splitlines()[0].split(":")[-1].strip()
            raise ValueError(f"model {self.name!r}: {what} has no C99 equivalent; write the "
                             "model with functions C has (exp, log, sin, sqrt, Abs, Max, "
                             "Piecewise, ...)") from None
        out = self._header(ncols)
        out += ['#include "auto_f2c.h"', ""] + body
        out += ["int func(integer ndim, const doublereal *u, const integer *icp,",
                "         const doublereal *par, integer ijac, doublereal *f, doublereal *dfdu,",
                "         doublereal *dfdp)",
                "{",
                "    (void)icp;",
                f"    if (ndim != {n}) return -1; /* the file implements NDIM = {n} only */",
                f"    model_f{n}(u, par, f);",
                f"    if (ijac >= 1) model_dfdu{n}(u, par, dfdu);",
                f"    if (ijac >= 2) model_dfdp{n}(u, par, dfdp);",
                "    return 0;",
                "}", "",
                "/* the start of IRS = 0: the same constant for every t of a periodic start */",
                "int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)",
                "{",
                "    (void)t;",
                f"    if (ndim != {n}) return -1; /* NDIM = {n} only */"]
        for k, s in self.parameters.items():
            if s in self.start:
                out.append(f"    par[{k - 1}] = {self.start[s]!r}; /* {s.name} */")
        for i, s in enumerate(self.states):
            out.append(f"    u[{i}] = {self.start.get(s, 0.0)!r}; /* {s.name} */")
        out += ["    return 0;", "}", "",
                "int pvls(integer ndim, const doublereal *u, doublereal *par)",
                "{",
                f"    if (ndim != {n}) return -1; /* NDIM = {n} only */"]
        out += ccode.void_unused(pvls) if pvls else ["    (void)u; (void)par;"]
        out += ["    return 0;", "}", ""] + ccode.STUB_ROUTINES
        return "\n".join(out) + "\n"

    def _header(self, ncols: int) -> List[str]:
        from .. import __version__
        safe = ccode.comment_safe
        lines = ["/*",
                 f" * {safe(self.name)}: an AUTO-07p C user file generated from a model written "
                 "in Python",
                 f" * (abhv_auto.Model, {GENERATOR_VERSION}, abhv_auto {__version__}); do not "
                 "edit.",
                 " *   " + ", ".join(f"U({i + 1}) = {safe(s.name)}"
                                     for i, s in enumerate(self.states)),
                 " *   " + (", ".join(f"PAR({k}) = {safe(s.name)}"
                                      for k, s in self.parameters.items()) or "no parameters")]
        for i, e in enumerate(self.rhs):
            lines.append(f" *   F({i + 1}) = {safe(_short(e))}")
        for k, e in self.outputs.items():
            lines.append(f" *   pvls: PAR({k}) = {safe(_short(e))}")
        lines += [" *   func: exact dfdu (ijac >= 1) and dfdp (ijac >= 2), column-major; dfdp "
                  f"columns PAR(1..{ncols})",
                  " *   are written, no others.",
                  " */"]
        return lines

    def _key(self) -> str:
        """The content hash naming the generated file: the expressions, names, start,
        outputs, and everything else that shapes the text (generator, sympy, printer)."""
        parts = [GENERATOR_VERSION, sympy.__version__, _generator_sources(), self.name,
                 [sympy.srepr(s) for s in self.states],
                 [[k, sympy.srepr(s)] for k, s in self.parameters.items()],
                 [sympy.srepr(e) for e in self.rhs],
                 [[k, sympy.srepr(e)] for k, e in self.outputs.items()],
                 [[sympy.srepr(s), repr(v)] for s, v in self.start.items()]]
        return sha(json.dumps(parts))[:20]

    def source_path(self) -> Path:
        """The generated C file in the build cache (src/<name>-<hash>.c), written once
        per content."""
        if self._path is not None and self._path.is_file():
            return self._path
        path = cache_dir() / "src" / f"{self.name}-{self._key()}.c"
        if not path.is_file():
            atomic_write(path, self.c_source())
            BUILD_STATS["generated"] += 1
        self._path = path
        return path

    def __fspath__(self) -> str:
        return str(self.source_path())

    def load(self, *, asan: Optional[bool] = None, kernel: bool = True,
             extra_cflags: Sequence[str] = ()) -> Equations:
        """The model compiled (cached) and loaded, NDIM set: ``eq.func(u, par, ijac=2)``."""
        return load_source(self.source_path(), ndim=self.ndim, asan=asan, kernel=kernel,
                           extra_cflags=extra_cflags)


def _short(e: sympy.Expr, width: int = 90) -> str:
    text = str(e)
    return text if len(text) <= width else text[:width - 4] + " ..."


_SOURCES: Optional[str] = None


def _generator_sources() -> str:
    """The hash of this module's and the printer's source: a change regenerates."""
    global _SOURCES
    if _SOURCES is None:
        _SOURCES = sha(json.dumps([sha(Path(str(m.__file__)).read_bytes())
                                   for m in (ccode, __import__(__name__, fromlist=["_"]))]))
    return _SOURCES


def _positional_count(fn: Callable) -> int:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return 2
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    if any(p.kind == inspect.Parameter.VAR_POSITIONAL for p in sig.parameters.values()):
        return 3
    return sum(1 for p in sig.parameters.values() if p.kind in kinds)


class _Parameters:
    """The p of a traced function: p[k-1] is PAR(k) (0-based, as numpy and C index),
    p.name / p['name'] by name; an index the model does not declare is an error."""

    def __init__(self, table: Dict[int, sympy.Symbol]):
        self._table = table
        self._names = {s.name: s for s in table.values()}
        self._size = max(table, default=0)

    def __getitem__(self, key):
        if isinstance(key, str):
            try:
                return self._names[key]
            except KeyError:
                raise KeyError(f"no parameter {key!r}; declared: {', '.join(self._names)}") \
                    from None
        if isinstance(key, slice):
            return [self[i] for i in range(*key.indices(self._size))]
        k = int(key) + 1 if int(key) >= 0 else self._size + int(key) + 1
        if k not in self._table:
            raise IndexError(f"p[{key}] is PAR({k}), which the model does not declare "
                             f"(declared: {', '.join(f'PAR({i})' for i in self._table)})")
        return self._table[k]

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._names[name]
        except KeyError:
            raise AttributeError(f"no parameter {name!r}; declared: "
                                 f"{', '.join(self._names)}") from None

    def __len__(self) -> int:
        return self._size

    def __iter__(self):
        return iter(self[i] for i in range(self._size))


class _Namespace:
    """A numpy-like namespace of sympy functions for traced model functions: the same
    model function runs numerically with numpy itself as `xp`."""

    pi = sympy.pi
    e = sympy.E

    exp = staticmethod(sympy.exp)
    log = staticmethod(sympy.log)
    sqrt = staticmethod(sympy.sqrt)
    sin = staticmethod(sympy.sin)
    cos = staticmethod(sympy.cos)
    tan = staticmethod(sympy.tan)
    arcsin = staticmethod(sympy.asin)
    arccos = staticmethod(sympy.acos)
    arctan = staticmethod(sympy.atan)
    arctan2 = staticmethod(sympy.atan2)
    sinh = staticmethod(sympy.sinh)
    cosh = staticmethod(sympy.cosh)
    tanh = staticmethod(sympy.tanh)
    abs = staticmethod(sympy.Abs)
    absolute = abs

    @staticmethod
    def power(a, b):
        return sympy.Pow(a, b)

    @staticmethod
    def log10(a):
        return sympy.log(a, 10)

    @staticmethod
    def maximum(a, b):
        return sympy.Max(a, b)

    @staticmethod
    def minimum(a, b):
        return sympy.Min(a, b)

    @staticmethod
    def where(cond, a, b):
        return sympy.Piecewise((a, cond), (b, True))

    @staticmethod
    def asarray(a, dtype=None):
        import numpy as np
        return np.asarray(a, dtype=object)

    array = asarray

    @staticmethod
    def dot(a, b):
        import numpy as np
        return np.dot(np.asarray(a, dtype=object), np.asarray(b, dtype=object))

    @staticmethod
    def sum(a):
        return sympy.Add(*list(a))


#: The numpy-like namespace handed to traced model functions as their third argument.
xp = _Namespace()
