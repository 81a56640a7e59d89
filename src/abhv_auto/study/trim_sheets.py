"""Every trim of the 4-state vehicle model at given (delta_e, phi) and its stability: the
data behind the shaded regions of the Case 5 stability map.

Why not the continued branches alone: the equilibrium surface over the (delta_e, phi)
plane has several sheets (the nominal level trim with gamma = 0 and Ma 6.84 at
(12.55, 0.268) lies above the same point as a stable trim with gamma = -169 deg and
Ma 3.1 that the Case 1 branch reaches after its turns), so a point of the plane has
one, three or more trims, and Newton from a few seeds finds only the sheets it starts
near.  Here the trims are found exhaustively instead.

Trims have Q = 0 (theta' = Q).  With qbar = rho (v Ma)^2 / 2:

* the moment equation  z_T T(alpha, phi) + qbar S cbar (C_M,alpha(alpha) + c_e de) = 0
  gives qbar as a function of alpha: qbar(alpha) = -z_T T / (S cbar C_M), a trim needs
  qbar > 0, and then Ma = sqrt(2 qbar / rho) / v;
* the Ma equation gives  g sin(gamma) = (T cos(alpha) - qbar S C_D) / m,
  the alpha equation (Q = 0)  g cos(gamma) = (T sin(alpha) + qbar S C_L) / m;
* so alpha must solve the one scalar equation
      h(alpha) = [(T cos a - D)^2 + (T sin a + L)^2] / (m g)^2 - 1 = 0,
  and gamma = atan2(sin, cos), theta = alpha + gamma.

Every trim with |alpha| <= ALPHA_MAX is a sign change of h on a fine alpha grid (a
double root -- a point exactly on a fold -- can be missed, which only matters on the fold
curve itself).  Each root is refined by the secant method on h, then polished by Newton on
the full model F(U, PAR) (the sympy equations of vehicle.model, lambdified), and its
stability is the eigenvalues of the model's exact Jacobian dF/dU (numpy): stable when
every eigenvalue has a negative real part.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import List, Optional, Sequence

import numpy as np

ALPHA_MAX = np.radians(45.0)
ALPHA_STEP = np.radians(0.05)


@lru_cache(maxsize=1)
def _model():
    """(params, F(Ma, alpha, theta, Q, de_deg, phi), dF/dU(...)) as numpy functions."""
    import sympy
    from ..vehicle.model import Parameters, symbolic_rhs
    params = Parameters.default()
    rhs = symbolic_rhs(params, ndim=4)
    args = list(rhs.u) + [rhs.par[1], rhs.par[2]]
    f = sympy.lambdify(args, list(rhs.f), "numpy")
    j = sympy.lambdify(args, rhs.dfdu().tolist(), "numpy")
    return params, f, j


def _stack(values, shape) -> np.ndarray:
    """lambdify returns scalars for constant entries: broadcast each to `shape`."""
    return np.stack([np.broadcast_to(np.asarray(v, dtype=float), shape) for v in values], axis=-1)


def model_f(u: np.ndarray, de_deg, phi) -> np.ndarray:
    """F(U) of the vehicle model, U[..., 4] = (Ma, alpha, theta, Q), vectorised."""
    _, f, _ = _model()
    u = np.asarray(u, dtype=float)
    shape = np.broadcast_shapes(u.shape[:-1], np.shape(de_deg), np.shape(phi))
    return _stack(f(u[..., 0], u[..., 1], u[..., 2], u[..., 3], de_deg, phi), shape)


def model_jacobian(u: np.ndarray, de_deg, phi) -> np.ndarray:
    """dF/dU [..., 4, 4] (exact, from the sympy equations)."""
    _, _, j = _model()
    u = np.asarray(u, dtype=float)
    shape = np.broadcast_shapes(u.shape[:-1], np.shape(de_deg), np.shape(phi))
    rows = [_stack(row, shape) for row in j(u[..., 0], u[..., 1], u[..., 2], u[..., 3], de_deg, phi)]
    return np.stack(rows, axis=-2)


def _h(alpha, de, phi, p):
    """h(alpha) (see the module docstring) and qbar(alpha); de in rad.  Broadcasting."""
    from ..vehicle.model import aero_coefficients, thrust
    cl, cd, cma = aero_coefficients(alpha, de, p)
    t = thrust(alpha, phi, p)
    cm = cma + p.c_e * de
    with np.errstate(divide="ignore", invalid="ignore"):
        qbar = -p.z_T * t / (p.S * p.cbar * cm)
        mg = p.m * p.g
        s = (t * np.cos(alpha) - qbar * p.S * cd) / mg
        c = (t * np.sin(alpha) + qbar * p.S * cl) / mg
        h = s * s + c * c - 1.0
    return h, qbar, s, c


@dataclass
class Trims:
    """The trims at one (de, phi): states [k, 4] (Ma, alpha, theta, Q), eigenvalues
    [k, 4] (complex, decreasing real part), stable [k] (all Re < 0)."""

    de: float
    phi: float
    states: np.ndarray
    eigenvalues: np.ndarray
    stable: np.ndarray

    @property
    def gamma_deg(self) -> np.ndarray:
        return np.degrees(self.states[:, 2] - self.states[:, 1])


def _roots(de_deg: np.ndarray, phi: float, p):
    """Trims of one phi row at every de of `de_deg`: (node index, state) arrays."""
    alpha = np.arange(-ALPHA_MAX, ALPHA_MAX + 0.5 * ALPHA_STEP, ALPHA_STEP)
    de = np.radians(np.asarray(de_deg, dtype=float))[:, None]
    h, qbar, _, _ = _h(alpha[None, :], de, phi, p)
    ok = np.isfinite(h) & (qbar > 0)
    change = ok[:, :-1] & ok[:, 1:] & ((h[:, :-1] > 0) != (h[:, 1:] > 0))
    node, k = np.nonzero(change)
    if not len(node):
        return node, np.zeros((0, 4))
    a0, a1 = alpha[k], alpha[k + 1]
    h0, h1 = h[node, k], h[node, k + 1]
    ded = de[node, 0]
    # bisection on the bracket (h is continuous between two valid grid nodes); 45 halvings
    # take the 8.7e-4 rad bracket below 1e-16 rad, the model Newton polishes the rest
    for _ in range(45):
        am = 0.5 * (a0 + a1)
        hm = _h(am, ded, phi, p)[0]
        left = (hm > 0) == (h0 > 0)
        a0, h0 = np.where(left, am, a0), np.where(left, hm, h0)
        a1, h1 = np.where(left, a1, am), np.where(left, h1, hm)
    am = np.where(np.abs(h0) < np.abs(h1), a0, a1)
    _, qbar, s, c = _h(am, ded, phi, p)
    ma = np.sqrt(2.0 * qbar / p.rho) / p.v
    gamma = np.arctan2(s, c)
    states = np.column_stack([ma, am, am + gamma, np.zeros_like(am)])
    return node, states


def _polish(states: np.ndarray, de_deg: np.ndarray, phi, iters: int = 4) -> np.ndarray:
    """Newton on the full model in (Ma, alpha, theta) with Q = 0 (F(3) = Q holds)."""
    u = states.copy()
    for _ in range(iters):
        f = model_f(u, de_deg, phi)[:, [0, 1, 3]]
        jac = model_jacobian(u, de_deg, phi)[:, [0, 1, 3]][:, :, [0, 1, 2]]
        try:
            du = np.linalg.solve(jac, -f[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        u[:, :3] += du
    return u


def _eigs(states: np.ndarray, de_deg, phi):
    lam = np.linalg.eigvals(model_jacobian(states, de_deg, phi))
    order = np.argsort(-lam.real, axis=-1, kind="stable")
    lam = np.take_along_axis(lam, order, axis=-1)
    return lam, np.all(lam.real < 0, axis=-1)


def trims_at(de_deg: float, phi: float) -> Trims:
    """All trims (|alpha| <= 45 deg) at one point of the plane, with their stability."""
    p = _model()[0]
    _, states = _roots(np.array([de_deg]), phi, p)
    if len(states):
        states = _polish(states, np.full(len(states), de_deg), phi)
    lam, st = _eigs(states, de_deg, phi) if len(states) else (np.zeros((0, 4), complex),
                                                               np.zeros(0, bool))
    return Trims(float(de_deg), float(phi), states, lam, st)


#: valid_region() codes: no trim / every trim unstable / a stable trim inside the validity
#: envelope / stable trims, but none of them inside the envelope
NO_TRIM, ALL_UNSTABLE, STABLE_INSIDE, STABLE_OUTSIDE_ONLY = 0, 1, 2, 3


@dataclass
class TrimGrid:
    """Counts of trims on a grid, at (de[j], phi[i]): n_trims[i, j], n_stable[i, j] (stable
    ones), n_stable_inside[i, j] (stable ones inside the validity envelope,
    vehicle/envelope.py: state alpha and Mach and the inputs de, phi); max_residual: the
    largest |F| of a polished trim (a check)."""

    de: np.ndarray
    phi: np.ndarray
    n_trims: np.ndarray
    n_stable: np.ndarray
    max_residual: float
    n_stable_inside: Optional[np.ndarray] = None

    def region(self) -> np.ndarray:
        """0 no trim, 1 every trim unstable, 2 at least one stable trim (anywhere: the
        dynamics, whether or not the curve fits hold there)."""
        return np.where(self.n_trims == 0, 0, np.where(self.n_stable > 0, 2, 1))

    def valid_region(self) -> np.ndarray:
        """NO_TRIM, ALL_UNSTABLE, STABLE_INSIDE (a stable trim inside the envelope) or
        STABLE_OUTSIDE_ONLY (stable trims, every one outside the envelope)."""
        reg = self.region()
        return np.where(reg == 2, np.where(self.n_stable_inside > 0, STABLE_INSIDE,
                                           STABLE_OUTSIDE_ONLY), reg)

    def at(self, de_deg: float, phi: float) -> int:
        """region() at the grid node nearest (de, phi)."""
        i = int(np.argmin(np.abs(self.phi - phi)))
        j = int(np.argmin(np.abs(self.de - de_deg)))
        return int(self.region()[i, j])


def trim_grid(de_values: Sequence[float], phi_values: Sequence[float]) -> TrimGrid:
    """Trims and their stability at every node of the grid de_values x phi_values, and
    which stable ones lie inside the validity envelope."""
    from ..vehicle.envelope import envelope
    env = envelope(_model()[0])
    p = _model()[0]
    de = np.asarray(de_values, dtype=float)
    phis = np.asarray(phi_values, dtype=float)
    n_trims = np.zeros((len(phis), len(de)), dtype=int)
    n_stable = np.zeros_like(n_trims)
    n_inside = np.zeros_like(n_trims)
    worst = 0.0
    for i, phi in enumerate(phis):
        node, states = _roots(de, float(phi), p)
        if not len(node):
            continue
        states = _polish(states, de[node], float(phi))
        res = np.abs(model_f(states, de[node], float(phi)))
        good = np.all(np.isfinite(res), axis=1)
        if good.any():
            worst = max(worst, float(res[good].max()))
        node, states = node[good], states[good]
        _, st = _eigs(states, de[node], float(phi))
        np.add.at(n_trims[i], node, 1)
        np.add.at(n_stable[i], node, st.astype(int))
        for j in np.unique(node[st]):   # the envelope asks per node: its inputs differ
            sel = (node == j) & st
            n_inside[i, j] = int(env.state_inside(states[sel], float(de[j]), float(phi)).sum())
    return TrimGrid(de, phis, n_trims, n_stable, worst, n_inside)


def level_flight_stability(points) -> Optional[dict]:
    """Eigenvalues along the Case 4 level-flight trims (points with u = (Ma, alpha, theta,
    Q[, phi]), PAR(1) = de, PAR(7) = phi): the largest real eigenvalue, the real parts of
    the complex pair(s), and the number of stable trims."""
    if not points:
        return None
    u = np.array([p.u[0][:4] for p in points])
    de = np.array([p.par[0] for p in points])
    phi = np.array([p.par[6] for p in points])
    lam = np.linalg.eigvals(model_jacobian(u, de, phi))
    cpx = np.abs(lam.imag) > 0
    re_c = lam.real[cpx]
    return {"n": len(points), "n_stable": int(np.sum(np.all(lam.real < 0, axis=1))),
            "max_re": float(lam.real.max()), "min_of_max_re": float(lam.real.max(axis=1).min()),
            "pair_re": (float(re_c.min()), float(re_c.max())) if len(re_c) else None}


def envelope_nodes(grid: TrimGrid) -> np.ndarray:
    """[i, j]: is the grid node (de[j], phi[i]) inside the envelope's input box (delta_e,
    phi)?  The same envelope (vehicle/envelope.py) that judges the trims."""
    from ..vehicle.envelope import envelope
    env = envelope(_model()[0])
    return np.array([[env.inside(de_deg=float(d), phi=float(f)) for d in grid.de]
                     for f in grid.phi])
