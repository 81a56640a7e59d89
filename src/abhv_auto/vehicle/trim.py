"""Trim (equilibrium) solver on the generated C model with its exact Jacobian.

The unknowns are always the six numbers z = (Ma, alpha, theta, Q, delta_e [deg], phi);
the equations are the four state equations F(U, PAR) = 0 plus two user constraints,
each fixing one of delta_e, phi, the flight-path angle gamma = theta - alpha, Ma,
alpha or theta.  So "level flight at given phi" (unknowns Ma, alpha, delta_e), "climb
at gamma_c with given delta_e" (unknowns Ma, alpha, phi) and "plain equilibrium at
given (delta_e, phi)" are the same damped Newton iteration with different constraint
rows.  The Jacobian rows of F are exactly the generated dfdu and dfdp (ijac = 2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..engine.errors import AbhvAutoError
from .model import NOMINAL_TRIM, VALIDITY, Parameters, aero_coefficients, dynamic_pressure, thrust

__all__ = ["TrimError", "Trim", "trim", "trim_report", "validity_violations",
           "default_equations", "CONSTRAINT_NAMES"]


class TrimError(AbhvAutoError):
    """No trim could be computed; the message names the constraint or equation not met.

    Attributes: ``constraints`` ({name: value} requested), ``equation`` (the state
    equation that could not be balanced, or None), ``iterate`` (the last Newton iterate
    z = (Ma, alpha, theta, Q, de_deg, phi), or None).
    """

    def __init__(self, message: str, *, constraints: Optional[Dict[str, float]] = None,
                 equation: Optional[str] = None, iterate: Optional[np.ndarray] = None):
        super().__init__(message)
        self.constraints = dict(constraints or {})
        self.equation = equation
        self.iterate = None if iterate is None else np.array(iterate, dtype=float)


#: Names accepted as constraints, with their unit (angles in degrees at the interface).
CONSTRAINT_NAMES: Dict[str, str] = {"de": "deg", "phi": "-", "gamma": "deg", "Ma": "-",
                                    "alpha": "deg", "theta": "deg"}

_DESCRIBE = {"de": "elevator delta_e = {:g} deg", "phi": "fuel-equivalence ratio phi = {:g}",
             "gamma": "flight-path angle gamma = {:g} deg", "Ma": "Mach number Ma = {:g}",
             "alpha": "angle of attack alpha = {:g} deg", "theta": "pitch angle theta = {:g} deg"}

_EQUATIONS = (
    "dMa/dt = 0 (axial force balance: T cos(alpha) - D = m g sin(gamma))",
    "dalpha/dt = 0 (normal force balance: L + T sin(alpha) = m g cos(gamma))",
    "dtheta/dt = Q = 0",
    "dQ/dt = 0 (pitching-moment balance: z_T T + qbar S cbar C_M = 0)",
)

# Unknown vector layout and the typical size of each entry (floors of the scaled norm).
_Z_NAMES = ("Ma", "alpha", "theta", "Q", "de_deg", "phi")
_Z_TYPICAL = np.array([1.0, 0.01, 0.01, 1e-3, 0.1, 0.01])
# Largest change per Newton step (Ma as a fraction of itself): keeps a far guess from jumping.
_MAX_STEP = np.array([0.5, math.radians(20.0), math.radians(20.0), 0.5, 20.0, 0.5])
_DEG = math.pi / 180.0


def default_equations(params: Optional[Parameters] = None):
    """The generated ABHV model (NDIM 4) for ``params``, built or fetched from the cache."""
    from .equations import load_equations
    return load_equations(params=params, ndim=4, kernel=False)


def _params_of(equations: Any, params: Optional[Parameters]) -> Parameters:
    if params is not None:
        return params
    p = getattr(equations, "params", None)
    return p if isinstance(p, Parameters) else Parameters.default()


def validity_violations(state: Sequence[float], de_deg: float, phi: float,
                        params: Optional[Parameters] = None) -> List[str]:
    """Which of the model's VALIDITY ranges (paper Table 1) a point lies outside, as text."""
    p = Parameters.default() if params is None else params
    values = {"alpha_deg": math.degrees(state[1]), "de_deg": de_deg, "phi": phi,
              "qbar": float(dynamic_pressure(state[0], p))}
    out = []
    for key, value in values.items():
        rng = VALIDITY[key]
        if not rng.contains(value):
            side = "below" if value < rng.lo else "above"
            out.append(f"{key} = {value:.6g} {rng.unit} {side} the range "
                       f"[{rng.lo:g}, {rng.hi:g}]")
    return out


@dataclass
class Trim:
    """A converged equilibrium.

    state: U = (Ma, alpha [rad], theta [rad], Q [rad/s]); de_deg, phi: the inputs;
    gamma_deg: theta - alpha; residual: max |F(U, PAR)| at the solution; iterations:
    Newton iterations used; constraints: the fixed quantities ({name: value}, angles in
    degrees); unknowns: the quantities solved for; par: PAR(1..36) after pvls;
    outside_validity: the VALIDITY ranges the trim lies outside (empty when inside).
    """

    state: np.ndarray
    de_deg: float
    phi: float
    gamma_deg: float
    residual: float
    iterations: int
    constraints: Dict[str, float]
    unknowns: Tuple[str, ...]
    par: np.ndarray
    outside_validity: List[str]
    params: Parameters = field(repr=False)
    equations: Any = field(default=None, repr=False, compare=False)

    @property
    def Ma(self) -> float:
        """Mach number U(1)."""
        return float(self.state[0])

    @property
    def alpha_deg(self) -> float:
        """Angle of attack [deg] (U(2) is in rad)."""
        return math.degrees(self.state[1])

    @property
    def theta_deg(self) -> float:
        """Pitch angle [deg] (U(3) is in rad)."""
        return math.degrees(self.state[2])

    @property
    def Q_deg(self) -> float:
        """Pitch rate [deg/s] (0 at a trim)."""
        return math.degrees(self.state[3])

    @property
    def de_rad(self) -> float:
        """Elevator [rad] (PAR(1) is in deg)."""
        return self.de_deg * _DEG

    @property
    def V(self) -> float:
        """True airspeed v Ma [ft/s]."""
        return self.Ma * self.params.v

    @property
    def qbar(self) -> float:
        """Dynamic pressure [lbf/ft^2]."""
        return float(dynamic_pressure(self.Ma, self.params))

    @property
    def kind(self) -> str:
        """'level', 'climb', 'descent' (gamma constrained) or 'equilibrium'."""
        if "gamma" not in self.constraints:
            return "equilibrium"
        g = self.constraints["gamma"]
        return "level" if g == 0 else ("climb" if g > 0 else "descent")

    def to_dict(self) -> Dict[str, Any]:
        """Every number, JSON-serialisable (angles in degrees and, for the state, radians)."""
        return {
            "kind": self.kind,
            "constraints": dict(self.constraints),
            "unknowns": list(self.unknowns),
            "Ma": self.Ma, "alpha_deg": self.alpha_deg, "theta_deg": self.theta_deg,
            "Q_deg_s": self.Q_deg, "de_deg": self.de_deg, "phi": self.phi,
            "gamma_deg": self.gamma_deg, "V_ft_s": self.V, "qbar_lbf_ft2": self.qbar,
            "state": [float(s) for s in self.state],
            "state_names": ["Ma", "alpha_rad", "theta_rad", "Q_rad_s"],
            "residual": self.residual, "iterations": self.iterations,
            "outside_validity": list(self.outside_validity),
        }


def trim_report(tr: Trim) -> str:
    """The trim as a text table (like the paper's Table 4, with the level-flight values)."""
    cons = ", ".join(_DESCRIBE[k].format(v) for k, v in tr.constraints.items())
    rows = [
        f"Trim ({tr.kind}; fixed: {cons}; solved for {', '.join(tr.unknowns)})",
        f"  {'State':<16}{'Value':>16}      {'Input':<12}{'Value':>16}",
        f"  {'h':<16}{'25.9 km':>16}      {'phi':<12}{tr.phi:>16.4f}",
        f"  {'Ma':<16}{tr.Ma:>16.4f}      {'delta_e':<12}{tr.de_deg:>12.4f} deg",
        f"  {'alpha':<16}{tr.alpha_deg:>12.4f} deg",
        f"  {'theta':<16}{tr.theta_deg:>12.4f} deg",
        f"  {'Q':<16}{tr.Q_deg:>10.4f} deg/s",
        f"  {'gamma':<16}{tr.gamma_deg:>12.4f} deg",
        f"  {'V':<16}{tr.V:>11.2f} ft/s",
        f"  {'qbar':<16}{tr.qbar:>8.2f} lbf/ft^2",
        f"  residual max|F| = {tr.residual:.3e} after {tr.iterations} Newton iterations",
    ]
    if tr.outside_validity:
        rows.append("  outside the model's validity: " + "; ".join(tr.outside_validity))
    return "\n".join(rows)


# ---------------------------------------------------------------------------
# the Newton iteration

def _constraint_row(name: str, value: float) -> Tuple[np.ndarray, float]:
    """(gradient row over z, target) of one linear constraint g(z) = row . z = target."""
    row = np.zeros(6)
    if name == "de":
        row[4] = 1.0
        return row, float(value)
    if name == "phi":
        row[5] = 1.0
        return row, float(value)
    if name == "gamma":
        row[1], row[2] = -1.0, 1.0
        return row, value * _DEG
    if name == "Ma":
        row[0] = 1.0
        return row, float(value)
    if name == "alpha":
        row[1] = 1.0
        return row, value * _DEG
    if name == "theta":
        row[2] = 1.0
        return row, value * _DEG
    raise TrimError(f"unknown trim constraint {name!r}; known: {', '.join(CONSTRAINT_NAMES)}")


def _resolve_constraints(given: Dict[str, Optional[float]]) -> Dict[str, float]:
    fixed = {k: float(v) for k, v in given.items() if v is not None}
    for k, v in fixed.items():
        if not math.isfinite(v):
            raise TrimError(f"trim constraint {k} = {v!r} is not finite", constraints=fixed)
    if not fixed:
        fixed = {"phi": NOMINAL_TRIM.phi, "gamma": 0.0}
    elif len(fixed) == 1 and "gamma" not in fixed:
        fixed["gamma"] = 0.0
    if len(fixed) != 2:
        what = "over" if len(fixed) > 2 else "under"
        raise TrimError(f"trim is {what}-determined: fix exactly two of "
                        f"{', '.join(CONSTRAINT_NAMES)} (gamma defaults to 0 when one other is "
                        f"given); got {', '.join(sorted(fixed))}", constraints=fixed)
    return fixed


def _initial_z(guess: Any, equations: Any) -> np.ndarray:
    """z0 from None (the nominal level trim), a Trim, 4 states or 4 states + (de_deg, phi)."""
    if guess is None:
        u, par = equations.stpnt()
        return np.array([*u[:4], par[0], par[1]], dtype=float)
    if isinstance(guess, Trim):
        return np.array([*guess.state, guess.de_deg, guess.phi], dtype=float)
    g = np.asarray(guess, dtype=float).ravel()
    if g.size == 4:
        return np.array([*g, NOMINAL_TRIM.de_deg, NOMINAL_TRIM.phi])
    if g.size == 6:
        return g.copy()
    raise TrimError(f"trim guess must be None, a Trim, 4 states (Ma, alpha, theta, Q; rad) or "
                    f"those plus (de_deg, phi); got {g.size} numbers")


def _apply_constraints(z: np.ndarray, fixed: Dict[str, float]) -> None:
    """Put the fixed values into the guess (gamma through theta = alpha + gamma)."""
    index = {"de": 4, "phi": 5, "Ma": 0, "alpha": 1, "theta": 2}
    scale = {"de": 1.0, "phi": 1.0, "Ma": 1.0, "alpha": _DEG, "theta": _DEG}
    for k, v in fixed.items():
        if k in index:
            z[index[k]] = v * scale[k]
    if "gamma" in fixed and "theta" not in fixed:
        z[2] = z[1] + fixed["gamma"] * _DEG
    elif "gamma" in fixed:
        z[1] = z[2] - fixed["gamma"] * _DEG


def _relative_imbalance(z: np.ndarray, f: np.ndarray, p: Parameters) -> np.ndarray:
    """|F_i| over the size of the terms it balances: which equation is really unmet."""
    ma, alpha, theta, q, de_deg, phi = z
    de = de_deg * _DEG
    qs = float(dynamic_pressure(ma, p)) * p.S
    cl, cd, cm = aero_coefficients(alpha, de, p)
    t = float(thrust(alpha, phi, p))
    mv = p.m * max(abs(ma), 1e-6) * p.v
    scale = np.array([
        (abs(t * math.cos(alpha)) + abs(qs * cd)) / (p.m * p.v) + p.g / p.v,
        (abs(t * math.sin(alpha)) + abs(qs * cl)) / mv + abs(q) + p.g / mv,
        abs(q) + p.g / mv,  # Q = 0 on the rate scale of the alpha equation
        (abs(p.z_T * t) + abs(qs * p.cbar * (cm + p.c_e * de))) / p.Iyy,
    ])
    return np.abs(f) / np.maximum(scale, 1e-300)


class _Problem:
    """F(z) and its Jacobian for one set of constraints."""

    def __init__(self, equations: Any, fixed: Dict[str, float]):
        self.equations = equations
        rows = [_constraint_row(k, v) for k, v in fixed.items()]
        self.c_rows = np.array([r for r, _ in rows])
        self.c_targets = np.array([t for _, t in rows])
        self.par = np.zeros(36)

    def residual(self, z: np.ndarray, jac: bool) -> Tuple[np.ndarray, Optional[np.ndarray]]:
        self.par[0], self.par[1] = z[4], z[5]
        f, dfdu, dfdp = self.equations.func(z[:4], self.par, 2 if jac else 0)
        r = np.concatenate([f, self.c_rows @ z - self.c_targets])
        if not jac:
            return r, None
        J = np.zeros((6, 6))
        J[:4, :4] = dfdu
        J[:4, 4:] = dfdp[:, :2]
        J[4:] = self.c_rows
        return r, J


def _unknowns(fixed: Dict[str, float]) -> Tuple[str, ...]:
    """The solved-for quantities, for reports (theta follows alpha when gamma is fixed)."""
    names = ["Ma", "alpha", "theta", "de", "phi"]
    out = [n for n in names if n not in fixed]
    if "gamma" in fixed:  # gamma ties theta to alpha: one of them is not an extra unknown
        out.remove("theta" if "theta" in out else "alpha")
    return tuple(out)


def _describe(fixed: Dict[str, float]) -> str:
    return " with ".join(_DESCRIBE[k].format(v) for k, v in fixed.items())


def _fail(reason: str, fixed: Dict[str, float], z: np.ndarray, f: Optional[np.ndarray],
          p: Parameters) -> TrimError:
    where = (f"last iterate Ma = {z[0]:.5g}, alpha = {math.degrees(z[1]):.5g} deg, "
             f"theta = {math.degrees(z[2]):.5g} deg, de = {z[4]:.5g} deg, phi = {z[5]:.5g}")
    eq = None
    if f is not None and np.all(np.isfinite(f)):
        imb = _relative_imbalance(z, f[:4], p)
        i = int(np.argmax(imb))
        eq = _EQUATIONS[i]
        where += f"; the equation {eq} could not be met (relative imbalance {imb[i]:.2g})"
    return TrimError(f"no trim near the guess meets {_describe(fixed)}: {reason}; {where}",
                     constraints=fixed, equation=eq, iterate=z)


def _scaled_norm(dz: np.ndarray, z: np.ndarray) -> float:
    return float(np.max(np.abs(dz) / np.maximum(np.abs(z), _Z_TYPICAL)))


def _newton(prob: _Problem, z: np.ndarray, fixed: Dict[str, float], p: Parameters,
            maxiter: int, tol: float) -> Tuple[np.ndarray, int]:
    """Damped Newton with Deuflhard's natural monotonicity test (scale-invariant damping)."""
    lam = 1.0
    prev = math.inf
    for it in range(1, maxiter + 1):
        r, J = prob.residual(z, jac=True)
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
            raise _fail("the model returned NaN or Inf", fixed, z, None, p)
        try:
            dz = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            raise _fail("the Jacobian is singular (the constraints do not determine the "
                        "unknowns here)", fixed, z, r, p) from None
        if not np.all(np.isfinite(dz)) or np.linalg.cond(J) > 1e14:
            raise _fail("the Jacobian is singular (the constraints do not determine the "
                        "unknowns here)", fixed, z, r, p)
        norm = _scaled_norm(dz, z)
        # converged, or stuck at the rounding floor of an ill-conditioned J
        if norm < tol or (norm < 1e-9 and norm > 0.5 * prev):
            return z + dz, it
        prev = norm
        # a priori bound on the step, then halve until the simplified Newton correction shrinks
        limits = _MAX_STEP * np.array([max(abs(z[0]), 1.0), 1, 1, 1, 1, 1])
        lam = min(1.0, 2.0 * lam, float(np.min(limits / np.maximum(np.abs(dz), 1e-300))))
        while True:
            zt = z + lam * dz
            if zt[0] > 0:
                rt, _ = prob.residual(zt, jac=False)
                if np.all(np.isfinite(rt)):
                    dzbar = np.linalg.solve(J, -rt)
                    if _scaled_norm(dzbar, z) <= (1.0 - lam / 4.0) * norm:
                        break
            lam *= 0.5
            if lam < 1e-4:
                raise _fail(f"Newton stalled after {it} iterations (damping factor below 1e-4:"
                            " the residual cannot be reduced from here)", fixed, z, r, p)
        z = zt
    r, _ = prob.residual(z, jac=False)
    raise _fail(f"Newton did not converge in {maxiter} iterations", fixed, z, r, p)


def trim(*, phi: Optional[float] = None, de: Optional[float] = None,
         gamma: Optional[float] = None, Ma: Optional[float] = None,
         alpha: Optional[float] = None, theta: Optional[float] = None,
         guess: Any = None, params: Optional[Parameters] = None, equations: Any = None,
         check_validity: bool = True, maxiter: int = 50, tol: float = 1e-12) -> Trim:
    """Solve F(U, PAR) = 0 for an equilibrium with exactly two quantities fixed.

    Fix two of phi, de [deg], gamma [deg], Ma, alpha [deg], theta [deg]; the other four of
    (Ma, alpha, theta, Q, de, phi) are solved for (Q always comes out 0):
      trim(phi=0.268)                 level flight (gamma defaults to 0): Ma, alpha, de
      trim(phi=0.5, gamma=3)          climb at 3 deg: Ma, alpha, de
      trim(de=12.5, gamma=0)          level flight at a given elevator: Ma, alpha, phi
      trim(de=12.5, phi=0.8, guess=g) plain equilibrium from a guess: Ma, alpha, theta
    No argument gives the nominal level trim at phi = 0.268.
    guess: None (the generated stpnt: the nominal level trim), a Trim, the four states
    (Ma, alpha [rad], theta [rad], Q [rad/s]) or those plus (de_deg, phi).
    equations: an object with ``func(u, par, ijac)`` and ``stpnt()`` (default: the
    generated C model for ``params``, via build.load_equations).
    check_validity: refuse a guess or fixed inputs outside the model's VALIDITY ranges
    (the result itself may lie outside; see ``Trim.outside_validity``).
    Raises TrimError naming the constraint and the equation that could not be met.
    """
    fixed = _resolve_constraints({"phi": phi, "de": de, "gamma": gamma, "Ma": Ma,
                                  "alpha": alpha, "theta": theta})
    equations = default_equations(params) if equations is None else equations
    p = _params_of(equations, params)
    z = _initial_z(guess, equations)
    _apply_constraints(z, fixed)
    if check_validity:
        bad = validity_violations(z[:4], z[4], z[5], p)
        if bad:
            raise TrimError(f"the trim request for {_describe(fixed)} starts outside the "
                            f"model's validity ranges: {'; '.join(bad)} (pass "
                            "check_validity=False to solve there anyway)", constraints=fixed,
                            iterate=z)
    if not z[0] > 0:
        raise TrimError(f"trim guess has Ma = {z[0]!r}; the Mach number must be positive",
                        constraints=fixed, iterate=z)
    prob = _Problem(equations, fixed)
    z, iterations = _newton(prob, z, fixed, p, maxiter, tol)
    r, _ = prob.residual(z, jac=False)
    residual = float(np.max(np.abs(r[:4])))
    if not residual < 1e-8:
        raise _fail(f"Newton converged to a point with residual {residual:.3g}", fixed, z, r, p)
    z[3] = 0.0 if abs(z[3]) < 1e-15 else z[3]
    par = np.zeros(36)
    par[0], par[1] = z[4], z[5]
    par[2] = fixed.get("gamma", 0.0)
    if hasattr(equations, "pvls"):
        par = equations.pvls(z[:4], par)
    free = _unknowns(fixed)
    return Trim(state=z[:4].copy(), de_deg=float(z[4]), phi=float(z[5]),
                gamma_deg=math.degrees(z[2] - z[1]), residual=residual, iterations=iterations,
                constraints=fixed, unknowns=free, par=par,
                outside_validity=validity_violations(z[:4], z[4], z[5], p), params=p,
                equations=equations)
