"""Slow, plain-numpy reference implementation of the ABHV model (MODEL.md).

This module is the "independent truth" the tests compare the generated C
against: it is written directly from MODEL.md's equations, keeps its own copy
of the constants, and never imports the code generator or the build layer.
Its Jacobians are central differences, not symbolic derivatives, so an error
in the sympy -> C path cannot hide in both places at once.

Conventions: state x = (Ma, alpha [rad], theta [rad], Q [rad/s]); the elevator
``de`` is in RADIANS here (the AUTO problem's PAR(1) is in degrees; that
conversion belongs to the interface, not to the physics).
"""
from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

#: MODEL.md's constants (paper Tables 2-3 plus the reconstructed vehicle set).
REFERENCE_CONSTANTS: dict[str, float] = {
    # lift, drag, moment coefficients (per rad)
    "CLa": 4.6773, "CLde": 0.76224, "CL0": -1.8714e-2,
    "CDa2": 5.8224, "CDa": -4.5315e-2, "CDde2": 0.81993, "CDde": 2.7699e-4, "CD0": 1.0131e-2,
    "CMa2": 6.2926, "CMa": 2.1335, "CM0": 0.18979, "ce": -1.2897,
    # thrust polynomial coefficients (lbf/ft per rad^k)
    "b1": -3.7693e5, "b2": -3.7225e4, "b3": 2.6814e4, "b4": -1.7277e4,
    "b5": 3.5542e4, "b6": -2.4216e3, "b7": 6.3785e3, "b8": -1.0090e2,
    # vehicle and flight constants
    "m": 300.0, "Iyy": 5.0e5, "S": 17.0, "cbar": 17.0, "zT": 8.36,
    "rho": 6.7429e-5, "g": 32.17, "v": 1125.33,
}

#: MODEL.md's nominal level trim (phi = 0.268, gamma = 0): (Ma, alpha, theta, Q), de [deg], phi.
REFERENCE_TRIM_STATE = np.array([6.839997313668657, 0.0287519188, 0.0287519188, 0.0])
REFERENCE_TRIM_DE_DEG = 12.546604844712
REFERENCE_TRIM_PHI = 0.268


def constants(overrides: Optional[Mapping[str, float]] = None) -> dict[str, float]:
    """MODEL.md's constants with ``overrides`` applied (unknown names are an error)."""
    c = dict(REFERENCE_CONSTANTS)
    for key, value in (overrides or {}).items():
        if key not in c:
            raise KeyError(f"reference model has no constant {key!r}; known: {sorted(c)}")
        c[key] = float(value)
    return c


def aero(alpha: Any, de: Any, c: Mapping[str, float]) -> tuple[Any, Any, Any]:
    """(C_L, C_D, C_M,alpha + c_e de) at angle of attack and elevator [rad]."""
    cl = c["CLa"] * alpha + c["CLde"] * de + c["CL0"]
    cd = c["CDa2"] * alpha**2 + c["CDa"] * alpha + c["CDde2"] * de**2 + c["CDde"] * de + c["CD0"]
    cm = c["CMa2"] * alpha**2 + c["CMa"] * alpha + c["CM0"] + c["ce"] * de
    return cl, cd, cm


def thrust(alpha: Any, phi: Any, c: Mapping[str, float]) -> Any:
    """Scramjet thrust per unit width [lbf/ft] (a cubic in alpha, linear in phi)."""
    return ((c["b1"] * phi + c["b2"]) * alpha**3 + (c["b3"] * phi + c["b4"]) * alpha**2
            + (c["b5"] * phi + c["b6"]) * alpha + (c["b7"] * phi + c["b8"]))


def rhs(x: np.ndarray, de: float, phi: float, c: Optional[Mapping[str, float]] = None) -> np.ndarray:
    """dx/dt of MODEL.md's four equations; ``de`` in radians."""
    c = REFERENCE_CONSTANTS if c is None else c
    ma, alpha, theta, q = (float(s) for s in x)
    v, m, g = c["v"], c["m"], c["g"]
    qbar = 0.5 * c["rho"] * (ma * v) ** 2
    cl, cd, cm = aero(alpha, de, c)
    lift, drag = qbar * c["S"] * cl, qbar * c["S"] * cd
    t = thrust(alpha, phi, c)
    moment = c["zT"] * t + qbar * c["S"] * c["cbar"] * cm
    gamma = theta - alpha
    return np.array([
        ((t * np.cos(alpha) - drag) / m - g * np.sin(gamma)) / v,
        (-t * np.sin(alpha) - lift) / (m * ma * v) + q + g * np.cos(gamma) / (ma * v),
        q,
        moment / c["Iyy"],
    ])


def _steps(x: np.ndarray, rel: float) -> np.ndarray:
    # Central-difference step scaled to each variable's size (floor for values near 0).
    return rel * np.maximum(np.abs(x), 1e-2)


def jacobian(x: np.ndarray, de: float, phi: float, c: Optional[Mapping[str, float]] = None,
             rel: float = 1e-6) -> np.ndarray:
    """d rhs / d x by central differences (4 x 4)."""
    x = np.asarray(x, dtype=float)
    h = _steps(x, rel)
    jac = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h[j]
        jac[:, j] = (rhs(x + e, de, phi, c) - rhs(x - e, de, phi, c)) / (2 * h[j])
    return jac


def input_jacobian(x: np.ndarray, de: float, phi: float, c: Optional[Mapping[str, float]] = None,
                   rel: float = 1e-6) -> np.ndarray:
    """d rhs / d (de [rad], phi) by central differences (4 x 2)."""
    p = np.array([de, phi], dtype=float)
    h = _steps(p, rel)
    out = np.empty((4, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h[j]
        out[:, j] = (rhs(x, *(p + e), c) - rhs(x, *(p - e), c)) / (2 * h[j])
    return out


def level_trim_residual(z: np.ndarray, phi: float, gamma: float = 0.0,
                        c: Optional[Mapping[str, float]] = None) -> np.ndarray:
    """Residual of the level/climb trim at fixed phi; z = (Ma, alpha, de) [rad], theta = alpha + gamma."""
    ma, alpha, de = z
    f = rhs(np.array([ma, alpha, alpha + gamma, 0.0]), de, phi, c)
    return f[[0, 1, 3]]


def solve_level_trim(phi: float, gamma: float = 0.0, guess: Optional[np.ndarray] = None,
                     c: Optional[Mapping[str, float]] = None, tol: float = 1e-13,
                     maxit: int = 50) -> tuple[np.ndarray, float]:
    """Plain (undamped) Newton with a finite-difference Jacobian for the level/climb trim.

    Returns (state x, de [rad]).  Independent of the library's trim solver on purpose.
    """
    z = np.array([6.84, 0.0288, 0.219]) if guess is None else np.asarray(guess, dtype=float)
    for _ in range(maxit):
        r = level_trim_residual(z, phi, gamma, c)
        h = _steps(z, 1e-6)
        jac = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h[j]
            jac[:, j] = (level_trim_residual(z + e, phi, gamma, c)
                         - level_trim_residual(z - e, phi, gamma, c)) / (2 * h[j])
        dz = np.linalg.solve(jac, -r)
        z = z + dz
        if np.max(np.abs(dz)) < tol * max(1.0, np.max(np.abs(z))):
            break
    else:
        raise RuntimeError(f"reference level trim did not converge at phi={phi}, gamma={gamma}")
    return np.array([z[0], z[1], z[1] + gamma, 0.0]), float(z[2])


class ReferenceEquations:
    """The reference model behind the same call shape as ``build.Equations`` (NDIM = 4).

    ``func(u, par, ijac)`` returns (f, dfdu, dfdp) with PAR(1) = delta_e in DEGREES and
    PAR(2) = phi, par of length 36, derivatives by central differences.  It lets the
    trim/modal/simulation code be checked against a model that shares nothing with the
    generated C.
    """

    ndim = 4
    npar = 36

    def __init__(self, overrides: Optional[Mapping[str, float]] = None):
        self.constants = constants(overrides)

    def _rhs(self, u: np.ndarray, par: np.ndarray) -> np.ndarray:
        return rhs(u, np.radians(par[0]), par[1], self.constants)

    def func(self, u: Any, par: Any, ijac: int = 0):
        u = np.asarray(u, dtype=float)
        par = np.asarray(par, dtype=float)
        f = self._rhs(u, par)
        dfdu = dfdp = None
        if ijac >= 1:
            dfdu = jacobian(u, np.radians(par[0]), par[1], self.constants)
        if ijac >= 2:
            dfdp = np.zeros((4, self.npar))
            for j in (0, 1):
                h = 1e-6 * max(abs(par[j]), 1e-2)
                e = np.zeros_like(par)
                e[j] = h
                dfdp[:, j] = (self._rhs(u, par + e) - self._rhs(u, par - e)) / (2 * h)
        return f, dfdu, dfdp

    def stpnt(self):
        par = np.zeros(self.npar)
        par[0], par[1] = REFERENCE_TRIM_DE_DEG, REFERENCE_TRIM_PHI
        return REFERENCE_TRIM_STATE.copy(), par

    def pvls(self, u: Any, par: Any) -> np.ndarray:
        par = np.array(par, dtype=float)
        par[3] = np.degrees(u[2] - u[1])
        par[4] = np.degrees(u[1])
        par[5] = np.degrees(u[2])
        par[6] = par[1]
        return par
