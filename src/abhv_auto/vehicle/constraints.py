"""Operational constraints on trims, as first-class objects (Extended Bifurcation Analysis).

A `Constraint` is one equation g(x, p) = 0 on the equilibrium together with the input it
frees: as in COCO, every added equation comes with one added unknown, so the augmented
problem stays square and can be continued like any equilibrium problem.  Appending the
constraints c_1..c_k to the 4-state ABHV model gives the problem with NDIM = 4 + k that
`abhv_auto.codegen.generate_c(constraints=...)` prints as C:

    U(1..4)      Ma, alpha [rad], theta [rad], Q [rad/s]
    U(4+j)       the input freed by c_j: phi, or delta_e [deg]
    F(4+j)       g_j, the residual of c_j
    PAR(3/8/9)   the constraint targets: gamma_c [deg], Ma_c, alpha_c [deg]

The inputs that stay parameters keep their places (PAR(1) = delta_e [deg], PAR(2) = phi),
so a level-flight schedule is continued in PAR(1) and a constant-alpha one in PAR(2).
`FlightPathAngle(gamma_c)` with phi freed is exactly MODEL.md's NDIM = 5 problem
(U(5) = phi, F(5) = (theta - alpha) - PAR(3)*pi/180).

Targets live in parameters, not in the C text, so one compiled library serves every
target value and a continuation in the target itself (gamma_c, say) is possible; the
library's stpnt puts each target at its value in the nominal trim, where every
constraint therefore holds exactly.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np
import sympy

from ..engine.errors import AbhvAutoError
from .model import NOMINAL_TRIM, Parameters, SymbolicRHS, symbolic_rhs

__all__ = [
    "Constraint", "FlightPathAngle", "FixedMach", "FixedAlpha", "ConstraintError",
    "FREEABLE", "FREED_LIMITS", "TARGET_PARNAMES", "as_constraints", "augmented_rhs",
    "augmented_names", "is_ndim5_contract", "freed_value",
]

#: The inputs a constraint may free: name -> (PAR index it leaves, unit).
FREEABLE: Dict[str, Tuple[int, str]] = {"de": (1, "deg"), "phi": (2, "-")}

#: Default admissible range of a freed input while a constrained branch is followed.
#: phi: no negative fuel, and at most 1.5 (a little past the curve fit's validity limit
#: 1.2 of the paper's Table 1) -- the "thrust available"; delta_e: a generous +-45 deg.
FREED_LIMITS: Dict[str, Tuple[float, float]] = {"phi": (0.0, 1.5), "de": (-45.0, 45.0)}

#: PAR indices of the constraint targets and of the outputs pvls writes for them.
TARGET_PARNAMES: Dict[int, str] = {3: "gamma_c", 8: "Ma_c", 9: "alpha_c", 10: "de_out"}

_DEG = sympy.pi / 180


class ConstraintError(AbhvAutoError):
    """A constraint that is malformed, or cannot be met (message names the constraint)."""

    def __init__(self, message: str, constraint: Optional["Constraint"] = None):
        super().__init__(message)
        self.constraint = constraint


@dataclass(frozen=True)
class _States:
    """The state symbols a residual is written in."""

    Ma: sympy.Symbol
    alpha: sympy.Symbol
    theta: sympy.Symbol
    Q: sympy.Symbol


class Constraint(ABC):
    """g(x, p) = 0 on a trim, paired with the input (`frees`: 'phi' or 'de') it frees.

    Subclasses set the class attributes: `quantity` (what is constrained), `target_index`
    (the PAR that holds the target), `target_name` (its parnames name), `unit`
    (of the target, at the user interface) and `symbol` (the sympy name of the target).
    """

    quantity: ClassVar[str]
    target_index: ClassVar[int]
    target_name: ClassVar[str]
    unit: ClassVar[str]
    symbol: ClassVar[str]
    frees: str

    @property
    @abstractmethod
    def target(self) -> float:
        """The target value, in `unit`."""

    @abstractmethod
    def residual(self, x: _States, target: sympy.Symbol) -> sympy.Expr:
        """g as a sympy expression (angles in radians, the target in `unit`)."""

    @abstractmethod
    def value(self, u: Sequence[float]) -> float:
        """The constrained quantity at state U (in `unit`)."""

    def nominal_target(self) -> float:
        """The target at which the nominal trim meets the constraint (stpnt's value)."""
        return float(self.value(NOMINAL_TRIM.u))

    def _validate(self) -> None:
        if self.frees not in FREEABLE:
            raise ConstraintError(f"{self.describe()}: the freed input must be one of "
                                  f"{sorted(FREEABLE)}, got {self.frees!r}", self)
        if not math.isfinite(float(self.target)):
            raise ConstraintError(f"{type(self).__name__}: the target must be finite, got "
                                  f"{self.target!r}", self)

    def structure(self) -> Tuple[str, str]:
        """What the generated C depends on: (quantity, freed input); not the target."""
        return (self.quantity, self.frees)

    def describe(self) -> str:
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{self.quantity} = {self.target:g}{unit}, frees {self.frees}"

    def __str__(self) -> str:
        return f"{type(self).__name__}({self.describe()})"


@dataclass(frozen=True)
class FlightPathAngle(Constraint):
    """gamma = theta - alpha = gamma_c [deg]; frees phi by default (level flight: 0)."""

    gamma_c_deg: float = 0.0
    frees: str = "phi"

    quantity: ClassVar[str] = "gamma"
    target_index: ClassVar[int] = 3
    target_name: ClassVar[str] = "gamma_c"
    unit: ClassVar[str] = "deg"
    symbol: ClassVar[str] = "gamma_c_deg"

    def __post_init__(self) -> None:
        self._validate()

    @property
    def target(self) -> float:
        return float(self.gamma_c_deg)

    def residual(self, x: _States, target: sympy.Symbol) -> sympy.Expr:
        # the same expression as model.symbolic_rhs(ndim=5)'s F(5)
        return (x.theta - x.alpha) - target * _DEG

    def value(self, u: Sequence[float]) -> float:
        return math.degrees(float(u[2]) - float(u[1]))


@dataclass(frozen=True)
class FixedMach(Constraint):
    """Ma = Ma_c; frees phi by default (an auto-throttle holding the speed)."""

    mach: float = NOMINAL_TRIM.u[0]
    frees: str = "phi"

    quantity: ClassVar[str] = "Ma"
    target_index: ClassVar[int] = 8
    target_name: ClassVar[str] = "Ma_c"
    unit: ClassVar[str] = "-"
    symbol: ClassVar[str] = "Ma_c"

    def __post_init__(self) -> None:
        self._validate()
        if not self.mach > 0:
            raise ConstraintError(f"FixedMach: the Mach number must be positive, got "
                                  f"{self.mach!r}", self)

    @property
    def target(self) -> float:
        return float(self.mach)

    def residual(self, x: _States, target: sympy.Symbol) -> sympy.Expr:
        return x.Ma - target

    def value(self, u: Sequence[float]) -> float:
        return float(u[0])


@dataclass(frozen=True)
class FixedAlpha(Constraint):
    """alpha = alpha_c [deg]; frees delta_e by default (the elevator holds the incidence)."""

    alpha_deg: float = math.degrees(NOMINAL_TRIM.u[1])
    frees: str = "de"

    quantity: ClassVar[str] = "alpha"
    target_index: ClassVar[int] = 9
    target_name: ClassVar[str] = "alpha_c"
    unit: ClassVar[str] = "deg"
    symbol: ClassVar[str] = "alpha_c_deg"

    def __post_init__(self) -> None:
        self._validate()

    @property
    def target(self) -> float:
        return float(self.alpha_deg)

    def residual(self, x: _States, target: sympy.Symbol) -> sympy.Expr:
        return x.alpha - target * _DEG

    def value(self, u: Sequence[float]) -> float:
        return math.degrees(float(u[1]))


def as_constraints(constraints: Iterable[Constraint]) -> Tuple[Constraint, ...]:
    """Validate a constraint list: 1 or 2 constraints, distinct quantities, each input
    freed at most once (there are two inputs, delta_e and phi)."""
    cs = tuple(constraints)
    if not cs:
        raise ConstraintError("at least one constraint is needed")
    for c in cs:
        if not isinstance(c, Constraint):
            raise ConstraintError(f"not a Constraint: {c!r} ({type(c).__name__}); use "
                                  "FlightPathAngle, FixedMach or FixedAlpha")
    freed = [c.frees for c in cs]
    if len(set(freed)) != len(freed):
        raise ConstraintError("each input can be freed by one constraint only, but "
                              + " and ".join(str(c) for c in cs) + f" all free {freed[0]}")
    quantities = [c.quantity for c in cs]
    if len(set(quantities)) != len(quantities):
        raise ConstraintError(f"the same quantity is constrained twice: {[str(c) for c in cs]}")
    return cs


def is_ndim5_contract(constraints: Sequence[Constraint]) -> bool:
    """True for [FlightPathAngle(..., frees='phi')]: MODEL.md's NDIM = 5 problem."""
    cs = tuple(constraints)
    return len(cs) == 1 and cs[0].structure() == ("gamma", "phi")


def augmented_rhs(params: Optional[Parameters], constraints: Sequence[Constraint],
                  substitute: bool = True) -> SymbolicRHS:
    """The ABHV equations with the constraints appended (see the module docstring).

    Freed inputs move from PAR to U (in constraint order), each constraint adds its
    residual and its target PAR.  For [FlightPathAngle()] the result equals
    `model.symbolic_rhs(ndim=5)` expression for expression.
    """
    cs = as_constraints(constraints)
    base = symbolic_rhs(params, ndim=4, substitute=substitute)
    inputs = {"de": base.par[1], "phi": base.par[2]}
    par = dict(base.par)
    u: List[sympy.Symbol] = list(base.u)
    for c in cs:
        par.pop(FREEABLE[c.frees][0])
        u.append(inputs[c.frees])
    x = _States(*base.u)
    f = list(base.f)
    for c in cs:
        target = sympy.Symbol(c.symbol, real=True)
        par[c.target_index] = target
        f.append(c.residual(x, target))
    return SymbolicRHS(ndim=4 + len(cs), u=tuple(u), par=dict(sorted(par.items())), f=tuple(f),
                       constants=base.constants, schedule=None)


def augmented_names(constraints: Sequence[Constraint]) -> Tuple[Dict[int, str], Dict[int, str]]:
    """(unames, parnames) for constants files of the augmented problem."""
    cs = as_constraints(constraints)
    unames = {1: "Ma", 2: "alpha", 3: "theta", 4: "Q"}
    for j, c in enumerate(cs):
        unames[5 + j] = c.frees
    parnames = {1: "de", 2: "phi", 3: "gamma_c", 4: "gamma", 5: "alpha_deg", 6: "theta_deg",
                7: "phi_out", 11: "PERIOD"}
    for c in cs:
        parnames[c.target_index] = c.target_name
    if any(c.frees == "de" for c in cs):
        parnames[10] = TARGET_PARNAMES[10]
    return unames, dict(sorted(parnames.items()))


def freed_value(constraints: Sequence[Constraint], name: str, u: np.ndarray,
                par: np.ndarray) -> float:
    """The value of input `name` ('de' [deg] or 'phi') at a point of the augmented
    problem: the state U(4+j) if a constraint frees it, else its PAR."""
    for j, c in enumerate(constraints):
        if c.frees == name:
            return float(u[4 + j])
    return float(par[FREEABLE[name][0] - 1])
