"""Open-loop time simulation of the generated C model.

Every right-hand-side evaluation is one call of the generated ``func`` (and, for the
implicit methods, every Jacobian one call with ijac = 1).  The stepping is scipy's
(``scipy.integrate.RK45``, ``Radau``, ``LSODA``, ...) driven one step at a time here, so
that whatever stops a run -- leaving the model's validity range, NaN or overflow, a
failing step-size control -- stops it with a message while keeping every accepted step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ..engine.errors import AbhvAutoError
from .model import VALIDITY, Parameters
from .trim import Trim, default_equations

__all__ = ["Simulation", "SimulationError", "simulate", "validity_limits", "envelope_exit", "METHODS",
           "STATE_KEYS"]

#: scipy's one-step solvers; the implicit ones receive the generated Jacobian.
METHODS = ("RK23", "RK45", "DOP853", "Radau", "BDF", "LSODA")   # names in scipy.integrate
_IMPLICIT = {"Radau", "BDF", "LSODA"}

#: Quantities a limit may bound, and how to read each from the state (Ma, alpha, theta, Q).
STATE_KEYS: Dict[str, Callable[[np.ndarray], float]] = {
    "Ma": lambda y: y[0],
    "alpha_deg": lambda y: math.degrees(y[1]),
    "theta_deg": lambda y: math.degrees(y[2]),
    "Q_deg_s": lambda y: math.degrees(y[3]),
    "gamma_deg": lambda y: math.degrees(y[2] - y[1]),
}

#: |state| beyond this is called an overflow (the model has no meaning there).
OVERFLOW = 1e8

LimitsLike = Union[str, None, Mapping[str, Tuple[float, float]]]


class SimulationError(AbhvAutoError):
    """A simulation request that cannot start (bad method, initial state outside limits)."""


def validity_limits(params: Optional[Parameters] = None) -> Dict[str, Tuple[float, float]]:
    """The run-time limits from the model's VALIDITY (paper Table 1).

    alpha within its range; Mach within the range the dynamic-pressure bounds give at
    the model's fixed altitude (qbar = rho (v Ma)^2 / 2, so Ma = sqrt(2 qbar / rho) / v).
    """
    from .envelope import envelope
    env = envelope(params)
    a = env.ranges["alpha_deg"]
    return {"alpha_deg": (a.lo, a.hi), "Ma": env.mach}


def _resolve_limits(limits: LimitsLike, p: Parameters) -> Dict[str, Tuple[float, float]]:
    if limits is None:
        return {}
    if isinstance(limits, str):
        if limits != "validity":
            raise SimulationError(f"limits must be 'validity', None or a mapping "
                                  f"{{name: (lo, hi)}}, got {limits!r}")
        return validity_limits(p)
    out = {}
    for key, (lo, hi) in limits.items():
        if key not in STATE_KEYS:
            raise SimulationError(f"unknown limit {key!r}; known: {', '.join(STATE_KEYS)}")
        if not lo < hi:
            raise SimulationError(f"limit {key!r} needs lo < hi, got ({lo!r}, {hi!r})")
        out[key] = (float(lo), float(hi))
    return out


@dataclass
class Simulation:
    """A time history.

    t (n,); states (n, 4) = (Ma, alpha [rad], theta [rad], Q [rad/s]); de_deg, phi: the
    constant inputs; status: 'completed' (reached t_end), 'limit' (left a limit: see
    `event`), 'nonfinite' (NaN/Inf or overflow), 'failed' (the step-size control gave
    up); message: what happened, in words; event: for 'limit', {'limit', 'side',
    'bound', 't'}; nfev / njev: model calls.
    """

    t: np.ndarray
    states: np.ndarray
    de_deg: float
    phi: float
    status: str
    message: str
    method: str
    limits: Dict[str, Tuple[float, float]]
    event: Optional[Dict[str, Any]] = None
    nfev: int = 0
    njev: int = 0
    params: Parameters = field(default_factory=Parameters.default, repr=False)
    #: Where the state first leaves the validity envelope (envelope.py), whatever the
    #: limits: {'t', 'violations', 'at_start'}; None when it stays inside throughout.
    envelope_exit: Optional[Dict[str, Any]] = None

    @property
    def inside(self) -> np.ndarray:
        """Per sample: inside the validity envelope (states and the constant inputs)?"""
        from .envelope import envelope
        return envelope(self.params).state_inside(self.states, self.de_deg, self.phi)

    @property
    def success(self) -> bool:
        """True when the integration reached t_end (status 'completed')."""
        return self.status == "completed"

    @property
    def Ma(self) -> np.ndarray:
        """Mach number along the time history."""
        return self.states[:, 0]

    @property
    def alpha_deg(self) -> np.ndarray:
        """Angle of attack [deg]."""
        return np.degrees(self.states[:, 1])

    @property
    def theta_deg(self) -> np.ndarray:
        """Pitch angle [deg]."""
        return np.degrees(self.states[:, 2])

    @property
    def Q_deg(self) -> np.ndarray:
        """Pitch rate [deg/s]."""
        return np.degrees(self.states[:, 3])

    @property
    def gamma_deg(self) -> np.ndarray:
        """Flight-path angle theta - alpha [deg]."""
        return np.degrees(self.states[:, 2] - self.states[:, 1])

    @property
    def V(self) -> np.ndarray:
        """True airspeed [ft/s]."""
        return self.states[:, 0] * self.params.v

    def to_dict(self) -> Dict[str, Any]:
        """Every number, JSON-serialisable; angles in degrees (the raw state in radians too)."""
        return {
            "de_deg": self.de_deg, "phi": self.phi, "status": self.status,
            "message": self.message, "method": self.method,
            "limits": {k: list(v) for k, v in self.limits.items()},
            "event": self.event, "nfev": self.nfev, "njev": self.njev,
            "envelope_exit": self.envelope_exit,
            "t": self.t.tolist(), "Ma": self.Ma.tolist(), "alpha_deg": self.alpha_deg.tolist(),
            "theta_deg": self.theta_deg.tolist(), "Q_deg_s": self.Q_deg.tolist(),
            "gamma_deg": self.gamma_deg.tolist(),
            "state_names": ["Ma", "alpha_rad", "theta_rad", "Q_rad_s"],
            "states": self.states.tolist(),
        }


class _NonFinite(Exception):
    def __init__(self, t: float, y: np.ndarray, what: str):
        super().__init__(what)
        self.t, self.y, self.what = t, np.array(y), what


def _state_text(y: np.ndarray) -> str:
    return (f"Ma = {y[0]:.6g}, alpha = {math.degrees(y[1]):.6g} deg, "
            f"theta = {math.degrees(y[2]):.6g} deg, Q = {math.degrees(y[3]):.6g} deg/s")


class _Limit:
    """One side of one limit as an event function g(y) >= 0 inside."""

    def __init__(self, key: str, bound: float, side: str):
        self.key, self.bound, self.side = key, bound, side
        self.read = STATE_KEYS[key]

    def __call__(self, y: np.ndarray) -> float:
        v = self.read(y)
        return v - self.bound if self.side == "lower" else self.bound - v


def simulate(x0: Union[Sequence[float], Trim], de: Optional[float] = None,
             phi: Optional[float] = None, t_end: float = 100.0, *, t0: float = 0.0,
             method: str = "LSODA", rtol: float = 1e-9, atol: float = 1e-12,
             max_step: float = math.inf, t_eval: Optional[Sequence[float]] = None,
             limits: LimitsLike = "validity", params: Optional[Parameters] = None,
             equations: Any = None) -> Simulation:
    """Integrate the model from ``x0`` with constant inputs ``de`` [deg] and ``phi``.

    x0: the state (Ma, alpha [rad], theta [rad], Q [rad/s]) or a Trim (its state; de and
    phi then default to the trim's).  method: a key of METHODS; the default LSODA switches
    between Adams and BDF by itself and, like Radau and BDF, gets the generated Jacobian.
    t_eval: output times (default: every accepted step).  limits: 'validity' (|alpha| and
    the Mach range of VALIDITY, see `validity_limits`), None (no limits) or
    {key: (lo, hi)} with keys from STATE_KEYS; leaving one stops the run (status 'limit').
    NaN/Inf or |state| > OVERFLOW stops it too (status 'nonfinite'); either way the
    computed part is kept.  Raises SimulationError when the run cannot start.
    """
    if isinstance(x0, Trim):
        de = x0.de_deg if de is None else de
        phi = x0.phi if phi is None else phi
        params = x0.params if params is None else params
        equations = x0.equations if equations is None else equations
        x0 = x0.state
    if de is None or phi is None:
        raise SimulationError("simulate needs the inputs de [deg] and phi (or a Trim as x0)")
    if method not in METHODS:
        raise SimulationError(f"unknown integration method {method!r}; "
                              f"known: {', '.join(METHODS)}")
    y0 = np.array(x0, dtype=float).ravel()
    if y0.size != 4 or not np.all(np.isfinite(y0)):
        raise SimulationError(f"x0 must be 4 finite states (Ma, alpha, theta, Q), got {x0!r}")
    if not t_end > t0:
        raise SimulationError(f"t_end ({t_end!r}) must be after t0 ({t0!r})")
    equations = default_equations(params) if equations is None else equations
    p = params or getattr(equations, "params", None) or Parameters.default()
    bounds = _resolve_limits(limits, p)
    events = [_Limit(k, lo, "lower") for k, (lo, _) in bounds.items()]
    events += [_Limit(k, hi, "upper") for k, (_, hi) in bounds.items()]
    outside = [f"{e.key} = {e.read(y0):.6g} {'below' if e.side == 'lower' else 'above'} "
               f"{e.bound:.6g}" for e in events if e(y0) < 0]
    if outside:
        raise SimulationError(f"the initial state lies outside the limits: {'; '.join(outside)}"
                              " (pass limits=None to simulate there anyway)")

    par = np.zeros(36)
    par[0], par[1] = float(de), float(phi)
    counts = {"nfev": 0, "njev": 0}

    def fun(t: float, y: np.ndarray) -> np.ndarray:
        counts["nfev"] += 1
        f = equations.func(y, par, 0)[0]
        if not np.all(np.isfinite(f)):
            raise _NonFinite(t, y, "the model returned NaN/Inf")
        return f

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        counts["njev"] += 1
        return equations.func(y, par, 1)[1]

    kwargs: Dict[str, Any] = dict(rtol=rtol, atol=atol, max_step=max_step)
    if method in _IMPLICIT:
        kwargs["jac"] = jac
    try:
        import scipy.integrate   # imported here: a slow import most runs of the package never need
        solver = getattr(scipy.integrate, method)(fun, t0, y0, t_end, **kwargs)
    except _NonFinite as exc:
        raise SimulationError(f"the model is not finite at the initial state "
                              f"({_state_text(y0)})") from exc

    outcome, states = _run(solver, y0, t0, t_end, t_eval, events)
    t = np.array(outcome.times)
    states = np.array(states).reshape(-1, 4)
    return Simulation(t=t, states=states, de_deg=float(de), phi=float(phi),
                      status=outcome.status, message=outcome.message, method=method,
                      limits=bounds, event=outcome.event, nfev=counts["nfev"],
                      njev=counts["njev"], params=p,
                      envelope_exit=envelope_exit(t, states, float(de), float(phi), p))


def envelope_exit(t: np.ndarray, states: np.ndarray, de_deg: float, phi: float,
                  params: Optional[Parameters] = None) -> Optional[Dict[str, Any]]:
    """The first moment a time history is outside the validity envelope: {'t' (linearly
    interpolated between the last sample inside and the first outside), 'violations'
    (the ranges left there, e.g. ['alpha']), 'at_start' (outside from the first sample:
    the inputs, or the initial state)}; None if every sample is inside."""
    from .envelope import envelope
    env = envelope(params)
    inside = env.state_inside(states, de_deg, phi)
    if inside.all():
        return None
    k = int(np.argmin(inside))
    y = states[k]
    why = env.violations(de_deg=de_deg, phi=phi, alpha_deg=math.degrees(y[1]), Ma=y[0])
    if k == 0:
        return {"t": float(t[0]), "violations": why, "at_start": True}

    def margin(s: np.ndarray) -> float:
        a = math.degrees(s[1])
        r = env.ranges["alpha_deg"]
        return min((a - r.lo) / 20.0, (r.hi - a) / 20.0, (s[0] - env.mach[0]) / env.mach[0],
                   (env.mach[1] - s[0]) / env.mach[1])

    g0, g1 = margin(states[k - 1]), margin(y)
    frac = g0 / (g0 - g1) if g0 != g1 else 1.0
    return {"t": float(t[k - 1] + min(max(frac, 0.0), 1.0) * (t[k] - t[k - 1])),
            "violations": why, "at_start": False}


@dataclass
class _Outcome:
    times: List[float]
    status: str = "completed"
    message: str = ""
    event: Optional[Dict[str, Any]] = None


def _run(solver, y0: np.ndarray, t0: float, t_end: float, t_eval: Optional[Sequence[float]],
         events: List[_Limit]) -> Tuple[_Outcome, List[np.ndarray]]:
    """Step the solver, sample the output, watch the limits; never lose accepted steps."""
    grid = None if t_eval is None else np.asarray(sorted(t_eval), dtype=float)
    if grid is not None and (grid[0] < t0 or grid[-1] > t_end):
        raise SimulationError(f"t_eval must lie within [{t0}, {t_end}]")
    res = _Outcome(times=[])
    ys: List[np.ndarray] = []
    k = 0  # next t_eval index

    def emit_until(t_hi: float, sol, inclusive: bool = True) -> None:
        nonlocal k
        while k < grid.size and (grid[k] < t_hi or (inclusive and grid[k] == t_hi)):
            res.times.append(float(grid[k]))
            ys.append(np.array(sol(grid[k]) if sol is not None else y0))
            k += 1

    if grid is None:
        res.times.append(t0)
        ys.append(y0.copy())
    else:
        emit_until(t0, None)
    g_old = [e(y0) for e in events]
    while solver.status == "running":
        t_old, y_old = solver.t, solver.y.copy()
        try:
            message = solver.step()
        except _NonFinite as exc:
            res.status = "nonfinite"
            res.message = (f"stopped at t = {t_old:.6g} s: {exc.what} at t = {exc.t:.6g} s "
                           f"({_state_text(exc.y)}); the part up to t = {t_old:.6g} s is kept")
            break
        if solver.status == "failed":
            res.status = "failed"
            res.message = (f"stopped at t = {t_old:.6g} s: the integrator failed ({message}); "
                           f"last state {_state_text(y_old)}")
            break
        y_new = solver.y
        if not np.all(np.isfinite(y_new)) or np.max(np.abs(y_new)) > OVERFLOW:
            what = "NaN/Inf in the state" if not np.all(np.isfinite(y_new)) else \
                f"overflow (|state| > {OVERFLOW:g})"
            res.status = "nonfinite"
            res.message = (f"stopped at t = {t_old:.6g} s: {what} in the step to "
                           f"t = {solver.t:.8g} s; the part up to t = {t_old:.8g} s is kept "
                           f"(last state {_state_text(y_old)})")
            break
        sol = solver.dense_output() if (events or grid is not None) else None
        hit = _first_crossing(events, g_old, y_new, t_old, solver.t, sol)
        if hit is not None:
            t_hit, ev = hit
            y_hit = sol(t_hit)
            if grid is not None:
                emit_until(t_hit, sol, inclusive=False)
            res.times.append(t_hit)
            ys.append(np.array(y_hit))
            res.status = "limit"
            res.event = {"limit": ev.key, "side": ev.side, "bound": ev.bound, "t": t_hit}
            res.message = (f"left the model's range at t = {t_hit:.6g} s: {ev.key} reached its "
                           f"{ev.side} bound {ev.bound:.6g} ({_state_text(y_hit)})")
            break
        g_old = [e(y_new) for e in events]
        if grid is None:
            res.times.append(float(solver.t))
            ys.append(y_new.copy())
        else:
            emit_until(solver.t, sol)
    if res.status == "completed":
        res.message = f"reached t_end = {t_end:g} s"
    return res, ys


def _first_crossing(events: List[_Limit], g_old: List[float], y_new: np.ndarray, t_old: float,
                    t_new: float, sol) -> Optional[Tuple[float, _Limit]]:
    """The earliest limit left during the step (t_old, t_new], located by brentq."""
    from scipy.optimize import brentq
    best: Optional[Tuple[float, _Limit]] = None
    for e, g0 in zip(events, g_old):
        if g0 >= 0 > e(y_new):
            g = lambda s: e(sol(s))  # noqa: E731
            # the interpolant may start a hair outside where the step began exactly on it
            t_hit = t_old if g(t_old) <= 0 else brentq(g, t_old, t_new, xtol=1e-12,
                                                       rtol=1e-14)
            if best is None or t_hit < best[0]:
                best = (t_hit, e)
    return best
