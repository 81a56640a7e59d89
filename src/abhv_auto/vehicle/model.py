"""The ABHV longitudinal model (docs/model.md): parameters, equations, helpers.

Three layers, all from the same definitions:

* `Parameters`: every constant of the model, with unit and provenance, validated,
  hashable by content (the hash names generated C files and cached libraries).
* `symbolic_rhs`: the right-hand side as sympy expressions in AUTO's indexing
  (U(1..4) = Ma, alpha, theta, Q; PAR(1) = delta_e [deg]; PAR(2) = phi for NDIM 4;
  NDIM 5 adds U(5) = phi and F(5) = gamma - PAR(3)), the source of the generated C.
* numpy helpers (aerodynamic coefficients, thrust, pitching moments, flight-path
  angle) for plots and analyses written in Python.

Angles are radians inside every formula; degrees appear only at the AUTO
interface (PAR(1), PAR(3)) and in the names ending in ``_deg``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np


class _LazySympy:
    """sympy, imported on first use: running a cached model never needs it,
    and it is the slowest import of the package."""

    def __getattr__(self, name):
        import sympy as _sympy
        return getattr(_sympy, name)


sympy = _LazySympy()

from ..engine.constants import NPARX
from ..engine.errors import AbhvAutoError

__all__ = [
    "Parameters", "ParameterRow", "ParameterError", "PhiSchedule", "SymbolicRHS", "TrimPoint",
    "Range", "NOMINAL_TRIM", "UNAMES", "PARNAMES", "VALIDITY", "NPARX",
    "symbolic_rhs", "aero_coefficients", "thrust", "dynamic_pressure",
    "pitching_moment_coefficients", "flight_path_angle", "as_schedule",
]


#: AUTO names (1-based indices, as in constants files) of the states and parameters.
UNAMES: Dict[int, str] = {1: "Ma", 2: "alpha", 3: "theta", 4: "Q", 5: "phi"}
PARNAMES: Dict[int, str] = {1: "de", 2: "phi", 3: "gamma_c", 4: "gamma", 5: "alpha_deg",
                            6: "theta_deg", 7: "phi_out"}


class ParameterError(AbhvAutoError, ValueError):
    """An unknown parameter name or an invalid (non-finite, non-positive) value."""


def _p(value: float, unit: str, provenance: str, positive: bool = False,
       description: str = "") -> Any:
    return field(default=value, metadata={"unit": unit, "provenance": provenance,
                                          "positive": positive, "description": description})


_T2 = "paper Table 2 (Parker et al. 2007)"
_T3 = "paper Table 3 (Parker et al. 2007)"
_REC = "reconstructed, MODEL.md: "


@dataclass(frozen=True)
class Parameters:
    """Every constant of the ABHV model (MODEL.md), in the paper's US customary units.

    Construct with `Parameters.default()` and change values with `.replace(...)`;
    both validate. The fields' metadata hold unit, provenance and whether the value
    must be positive.
    """

    # aerodynamic coefficients (per rad)
    CLa: float = _p(4.6773, "1/rad", _T2, description="lift slope C_L^alpha")
    CLde: float = _p(0.76224, "1/rad", _T2, description="lift due to elevator C_L^de")
    CL0: float = _p(-1.8714e-2, "-", _T2, description="lift at zero alpha, de")
    CDa2: float = _p(5.8224, "1/rad^2", _T2, description="drag C_D^alpha^2")
    CDa: float = _p(-4.5315e-2, "1/rad", _T2, description="drag C_D^alpha")
    CDde2: float = _p(0.81993, "1/rad^2", _T2, description="drag C_D^de^2")
    CDde: float = _p(2.7699e-4, "1/rad", _T2, description="drag C_D^de")
    CD0: float = _p(1.0131e-2, "-", _T2, description="drag at zero alpha, de")
    CMa2: float = _p(6.2926, "1/rad^2", _T2, description="pitching moment C_M,alpha^alpha^2")
    CMa: float = _p(2.1335, "1/rad", _T2, description="pitching moment C_M,alpha^alpha")
    CM0: float = _p(0.18979, "-", _T2, description="pitching moment C_M,alpha^0")
    c_e: float = _p(-1.2897, "1/rad", _T2, description="elevator effectiveness c_e")
    # thrust polynomial T = (b1 phi + b2) a^3 + (b3 phi + b4) a^2 + (b5 phi + b6) a + b7 phi + b8
    b1: float = _p(-3.7693e5, "lbf/ft/rad^3", _T3, description="thrust, alpha^3, per unit phi")
    b2: float = _p(-3.7225e4, "lbf/ft/rad^3", _T3, description="thrust, alpha^3")
    b3: float = _p(2.6814e4, "lbf/ft/rad^2", _T3, description="thrust, alpha^2, per unit phi")
    b4: float = _p(-1.7277e4, "lbf/ft/rad^2", _T3, description="thrust, alpha^2")
    b5: float = _p(3.5542e4, "lbf/ft/rad", _T3, description="thrust, alpha, per unit phi")
    b6: float = _p(-2.4216e3, "lbf/ft/rad", _T3, description="thrust, alpha")
    b7: float = _p(6.3785e3, "lbf/ft", _T3, description="thrust, constant, per unit phi")
    b8: float = _p(-1.0090e2, "lbf/ft", _T3, description="thrust, constant")
    # vehicle and flight constants (not printed in the paper)
    m: float = _p(300.0, "slug/ft", _REC + "Bolender & Doman 2007 vehicle", True,
                  "mass per unit width")
    Iyy: float = _p(5.0e5, "slug ft^2/ft", _REC + "Bolender & Doman 2007 vehicle", True,
                    "pitch inertia per unit width")
    S: float = _p(17.0, "ft^2/ft", _REC + "Parker et al. 2007", True,
                  "reference area per unit width")
    cbar: float = _p(17.0, "ft", _REC + "Parker et al. 2007", True, "mean aerodynamic chord")
    z_T: float = _p(8.36, "ft", _REC + "Parker et al. 2007",
                    description="thrust moment arm (M = z_T T + ...)")
    rho: float = _p(6.7429e-5, "slug/ft^3", _REC + "Parker et al. 2007, at h0 = 85,000 ft", True,
                    "air density")
    g: float = _p(32.17, "ft/s^2", _REC + "standard gravity", True, "gravity")
    v: float = _p(1125.33, "ft/s", _REC + "343 m/s; makes the nominal trim Mach 6.84", True,
                  "speed of sound (V = v Ma)")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                 np.integer)):
                raise ParameterError(f"parameter {f.name!r} must be a real number, "
                                     f"got {value!r} ({type(value).__name__})")
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(f"parameter {f.name!r} must be finite, got {value!r}")
            if f.metadata["positive"] and value <= 0.0:
                raise ParameterError(f"parameter {f.name!r} ({f.metadata['description']}, "
                                     f"{f.metadata['unit']}) must be positive, got {value!r}")
            object.__setattr__(self, f.name, value)

    @classmethod
    def names(cls) -> Tuple[str, ...]:
        """All parameter names, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def default(cls) -> "Parameters":
        """The MODEL.md default set (paper's coefficients + reconstructed vehicle constants)."""
        return cls()

    @classmethod
    def from_dict(cls, values: Mapping[str, float]) -> "Parameters":
        """The default set with `values` applied (same validation as `replace`)."""
        return cls.default().replace(**dict(values))

    def replace(self, **changes: float) -> "Parameters":
        """A copy with some values changed; unknown names and bad values raise ParameterError."""
        valid = self.names()
        unknown = sorted(set(changes) - set(valid))
        if unknown:
            raise ParameterError(f"unknown ABHV parameter name(s) {unknown}; "
                                 f"valid names: {', '.join(valid)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> Dict[str, float]:
        """{name: value} in declaration order."""
        return {name: getattr(self, name) for name in self.names()}

    def content_hash(self) -> str:
        """SHA-256 (hex) of the values: stable across runs, platforms and field order."""
        payload = json.dumps({"schema": "abhv-parameters-1",
                              "values": {k: repr(v) for k, v in sorted(self.to_dict().items())}},
                             sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()

    def describe(self) -> list:
        """Table rows (name, value, unit, provenance, description), one per parameter."""
        return [ParameterRow(f.name, getattr(self, f.name), f.metadata["unit"],
                             f.metadata["provenance"], f.metadata["description"])
                for f in dataclasses.fields(self)]


class ParameterRow(NamedTuple):
    name: str
    value: float
    unit: str
    provenance: str
    description: str


# ---------------------------------------------------------------------------
# operating points and limits

@dataclass(frozen=True)
class TrimPoint:
    """An equilibrium in AUTO's terms.

    PAR(1) = delta_e [deg], PAR(2) = phi, PAR(3) = gamma_c [deg]; u = U(1..4).
    """

    de_deg: float
    phi: float
    gamma_c_deg: float
    u: Tuple[float, float, float, float]  # Ma, alpha [rad], theta [rad], Q [rad/s]

    def state(self, ndim: int = 4) -> np.ndarray:
        """U(1..ndim): the four states, plus phi as U(5) when ndim = 5."""
        _check_ndim(ndim)
        return np.array(self.u + ((self.phi,) if ndim == 5 else ()), dtype=float)

    def par(self, npar: int = NPARX) -> np.ndarray:
        """PAR(1..npar) as stpnt sets it: PAR(1..3), the rest zero."""
        par = np.zeros(npar)
        par[:3] = (self.de_deg, self.phi, self.gamma_c_deg)
        return par


#: The level-flight trim at phi = 0.268 that the paper analyses (MODEL.md; NOT the paper's Table 4).
NOMINAL_TRIM = TrimPoint(de_deg=12.546604844712, phi=0.268, gamma_c_deg=0.0,
                         u=(6.839997313668657, 0.0287519188, 0.0287519188, 0.0))


#: A value within this fraction of a range's width outside one of its bounds counts as on
#: the bound (inside): a point put on a bound (a UZ at phi = 0.1) arrives there only to
#: rounding or to the continuation's location error (vehicle/envelope.py says more).
BOUND_TOLERANCE = 1e-7


class Range(NamedTuple):
    lo: float
    hi: float
    unit: str

    def contains(self, x: Union[float, np.ndarray],
                 tol: float = BOUND_TOLERANCE) -> Union[bool, np.ndarray]:
        """lo <= x <= hi, the closed bounds widened by tol * (hi - lo) (the one rule that
        every envelope test in the package uses, envelope.within included)."""
        slack = tol * (self.hi - self.lo)
        x = np.asarray(x, float)
        return (x >= self.lo - slack) & (x <= self.hi + slack)


#: Operational limits of the model (paper, Table 1 'tab:curvefitting', from Parker et al. 2007).
VALIDITY: Dict[str, Range] = {
    "h_km": Range(25.0, 40.0, "km"),
    "phi": Range(0.1, 1.2, "-"),
    "de_deg": Range(-15.0, 15.0, "deg"),
    "alpha_deg": Range(-10.0, 10.0, "deg"),
    "qbar": Range(500.0, 2000.0, "lbf/ft^2"),
}


def _check_ndim(ndim: int) -> None:
    if ndim not in (4, 5):
        raise ValueError(f"ndim must be 4 (states Ma, alpha, theta, Q) or 5 (EBA: phi as U(5)), "
                         f"got {ndim!r}")


# ---------------------------------------------------------------------------
# the phi(delta_e) schedule of EBA step 2

@dataclass(frozen=True)
class PhiSchedule:
    """phi = p1(delta_e): a cubic spline through (delta_e [deg], phi) nodes.

    Outside the node range the end polynomials are extended (scipy's default), so
    a continuation may step slightly past the ends without a kink.
    """

    de_nodes_deg: Tuple[float, ...]
    phi_nodes: Tuple[float, ...]
    bc_type: str = "not-a-knot"

    def __post_init__(self) -> None:
        x = np.asarray(self.de_nodes_deg, dtype=float)
        y = np.asarray(self.phi_nodes, dtype=float)
        if x.ndim != 1 or x.shape != y.shape or x.size < 2:
            raise ValueError("a phi schedule needs two equal-length 1-D node sequences of at "
                             f"least 2 nodes, got shapes {x.shape} and {y.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("phi schedule nodes must be finite")
        order = np.argsort(x, kind="stable")
        x, y = x[order], y[order]
        if np.any(np.diff(x) <= 0):
            raise ValueError("phi schedule: delta_e nodes must be distinct (phi must be a "
                             "function of delta_e)")
        if self.bc_type not in ("not-a-knot", "natural"):
            raise ValueError(f"phi schedule bc_type must be 'not-a-knot' or 'natural', "
                             f"got {self.bc_type!r}")
        object.__setattr__(self, "de_nodes_deg", tuple(float(a) for a in x))
        object.__setattr__(self, "phi_nodes", tuple(float(a) for a in y))

    def spline(self):
        """The scipy CubicSpline (x in degrees); its coefficients are what the C code evaluates."""
        from scipy.interpolate import CubicSpline
        return CubicSpline(np.array(self.de_nodes_deg), np.array(self.phi_nodes),
                           bc_type=self.bc_type)

    def __call__(self, de_deg):
        return self.spline()(de_deg)

    def content_hash(self) -> str:
        payload = json.dumps([self.bc_type, [repr(a) for a in self.de_nodes_deg],
                              [repr(a) for a in self.phi_nodes]])
        return hashlib.sha256(payload.encode()).hexdigest()


ScheduleLike = Union[PhiSchedule, Tuple[Sequence[float], Sequence[float]], None]


def as_schedule(schedule: ScheduleLike) -> Optional[PhiSchedule]:
    """Normalise None, a PhiSchedule or a (delta_e_nodes_deg, phi_nodes[, bc_type]) tuple."""
    if schedule is None or isinstance(schedule, PhiSchedule):
        return schedule
    return PhiSchedule(*schedule)


# ---------------------------------------------------------------------------
# the symbolic model

@dataclass(frozen=True)
class SymbolicRHS:
    """F(U, PAR) as sympy expressions.

    u: the state symbols U(1..ndim); par: {AUTO index: symbol} for the parameters
    the equations read (PAR(1), and PAR(2) or PAR(3)); f: F(1..ndim);
    constants: {symbol: value} when the vehicle constants were kept symbolic
    (empty when their values are substituted).
    """

    ndim: int
    u: Tuple[sympy.Symbol, ...]
    par: Dict[int, sympy.Symbol]
    f: Tuple[sympy.Expr, ...]
    constants: Dict[sympy.Symbol, float]
    schedule: Optional[PhiSchedule]

    def dfdu(self) -> sympy.Matrix:
        """Exact Jacobian dF_i/dU_j."""
        return sympy.Matrix(self.f).jacobian(list(self.u))

    def dfdp(self) -> sympy.Matrix:
        """Exact dF_i/dPAR(j), columns PAR(1..max index read), zero for unread ones."""
        ncol = max(self.par)
        cols = [self.par.get(j) for j in range(1, ncol + 1)]
        return sympy.Matrix([[sympy.diff(fi, c) if c is not None else sympy.Integer(0)
                              for c in cols] for fi in self.f])


def _schedule_functions(schedule: PhiSchedule):
    """sympy functions phi_sched(de_deg), dphi_sched(de_deg) that lambdify can evaluate."""
    spline = schedule.spline()
    dspline = spline.derivative()

    class dphi_sched(sympy.Function):  # noqa: N801 - the name printed into C
        nargs = 1
        _imp_ = staticmethod(lambda x: dspline(x))

    class phi_sched(sympy.Function):  # noqa: N801
        nargs = 1
        _imp_ = staticmethod(lambda x: spline(x))

        def fdiff(self, argindex=1):
            return dphi_sched(self.args[0])

    return phi_sched, dphi_sched


def symbolic_rhs(params: Optional[Parameters] = None, ndim: int = 4,
                 schedule: ScheduleLike = None, substitute: bool = True) -> SymbolicRHS:
    """The ABHV equations per the AUTO contract of MODEL.md.

    ndim 4: U = (Ma, alpha, theta, Q), PAR(1) = delta_e [deg], PAR(2) = phi.
    ndim 5: U(5) = phi, F(5) = (theta - alpha) - PAR(3)*pi/180 (PAR(2) unused).
    schedule (ndim 4 only): phi = schedule(PAR(1)) and PAR(2) is not read.
    substitute: put the parameter values into the expressions; with False they stay
    symbols named ``P_<name>`` and `constants` maps them to their values (the code
    generator uses this to print each constant once, at full precision).
    """
    params = Parameters.default() if params is None else params
    _check_ndim(ndim)
    schedule = as_schedule(schedule)
    if schedule is not None and ndim != 4:
        raise ValueError("a phi(delta_e) schedule applies to the 4-state system only "
                         "(for ndim 5 phi is the state U(5))")

    consts = {name: sympy.Symbol("P_" + name, real=True) for name in params.names()}
    c = {name: (sympy.Float(repr(value), 17) if substitute else consts[name])
         for name, value in params.to_dict().items()}

    Ma, alpha, theta, Q = sympy.symbols("Ma alpha theta Q", real=True)
    de_deg = sympy.Symbol("de_deg", real=True)
    par = {1: de_deg}
    deg = sympy.pi / 180
    de = de_deg * deg
    u: Tuple[sympy.Symbol, ...] = (Ma, alpha, theta, Q)
    if ndim == 5:
        phi = sympy.Symbol("phi", real=True)
        u = u + (phi,)
        par[3] = sympy.Symbol("gamma_c_deg", real=True)
    elif schedule is not None:
        phi = _schedule_functions(schedule)[0](de_deg)
    else:
        phi = sympy.Symbol("phi", real=True)
        par[2] = phi

    qbar = c["rho"] * (Ma * c["v"]) ** 2 / 2
    CL = c["CLa"] * alpha + c["CLde"] * de + c["CL0"]
    CD = (c["CDa2"] * alpha ** 2 + c["CDa"] * alpha + c["CDde2"] * de ** 2 + c["CDde"] * de
          + c["CD0"])
    CMalpha = c["CMa2"] * alpha ** 2 + c["CMa"] * alpha + c["CM0"]
    T = ((c["b1"] * phi + c["b2"]) * alpha ** 3 + (c["b3"] * phi + c["b4"]) * alpha ** 2
         + (c["b5"] * phi + c["b6"]) * alpha + (c["b7"] * phi + c["b8"]))
    L = qbar * c["S"] * CL
    D = qbar * c["S"] * CD
    M = c["z_T"] * T + qbar * c["S"] * c["cbar"] * (CMalpha + c["c_e"] * de)
    gamma = theta - alpha
    f = [
        ((T * sympy.cos(alpha) - D) / c["m"] - c["g"] * sympy.sin(gamma)) / c["v"],
        (-T * sympy.sin(alpha) - L) / (c["m"] * Ma * c["v"]) + Q
        + c["g"] * sympy.cos(gamma) / (Ma * c["v"]),
        Q,
        M / c["Iyy"],
    ]
    if ndim == 5:
        f.append(gamma - par[3] * deg)
    constants = {} if substitute else {consts[k]: v for k, v in params.to_dict().items()}
    return SymbolicRHS(ndim=ndim, u=u, par=par, f=tuple(f), constants=constants,
                       schedule=schedule)


# ---------------------------------------------------------------------------
# numpy helpers (radians throughout)

def _default(params: Optional[Parameters]) -> Parameters:
    return Parameters.default() if params is None else params


def aero_coefficients(alpha, de, params: Optional[Parameters] = None):
    """(C_L, C_D, C_M,alpha) at angle of attack `alpha` and elevator `de` [rad].

    C_M,alpha is the aerodynamic moment coefficient without the elevator term
    (C_M,de = c_e de is added in `pitching_moment_coefficients`).
    """
    p = _default(params)
    alpha = np.asarray(alpha, dtype=float)
    de = np.asarray(de, dtype=float)
    CL = p.CLa * alpha + p.CLde * de + p.CL0
    CD = p.CDa2 * alpha ** 2 + p.CDa * alpha + p.CDde2 * de ** 2 + p.CDde * de + p.CD0
    CM = p.CMa2 * alpha ** 2 + p.CMa * alpha + p.CM0
    return CL, CD, CM


def thrust(alpha, phi, params: Optional[Parameters] = None):
    """Scramjet thrust T [lbf/ft] (a polynomial in alpha [rad], linear in phi; not times qbar)."""
    p = _default(params)
    a = np.asarray(alpha, dtype=float)
    phi = np.asarray(phi, dtype=float)
    return ((p.b1 * phi + p.b2) * a ** 3 + (p.b3 * phi + p.b4) * a ** 2
            + (p.b5 * phi + p.b6) * a + (p.b7 * phi + p.b8))


def dynamic_pressure(Ma, params: Optional[Parameters] = None):
    """qbar = rho (v Ma)^2 / 2 [lbf/ft^2] at the fixed altitude."""
    p = _default(params)
    return 0.5 * p.rho * (np.asarray(Ma, dtype=float) * p.v) ** 2


def pitching_moment_coefficients(alpha, de, phi, params: Optional[Parameters] = None,
                                 Ma: float = NOMINAL_TRIM.u[0]):
    """(C_M,total, C_M,aero) as in the paper's total-vs-aero figure.

    C_M,aero = C_M,alpha + c_e de;  C_M,total = (z_T T + qbar S cbar C_M,aero) / (qbar S cbar),
    with qbar held at Mach `Ma` (default: the nominal trim, as in the paper).
    """
    p = _default(params)
    CM_aero = aero_coefficients(alpha, de, p)[2] + p.c_e * np.asarray(de, dtype=float)
    qSc = dynamic_pressure(Ma, p) * p.S * p.cbar
    CM_total = (p.z_T * thrust(alpha, phi, p) + qSc * CM_aero) / qSc
    return CM_total, CM_aero


def flight_path_angle(u):
    """gamma = theta - alpha [rad] from states U (last axis: Ma, alpha, theta, Q[, phi])."""
    u = np.asarray(u, dtype=float)
    return u[..., 2] - u[..., 1]
