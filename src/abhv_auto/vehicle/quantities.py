"""The vehicle's named quantities for diagrams and Result.column: states and
parameters as a flight-dynamics reader names them, angles in degrees."""
from __future__ import annotations

import math

from ..engine.branches import Quantity, register_quantity

DEG = 180.0 / math.pi


def _gamma(p, which: str) -> float:
    """gamma = theta - alpha [rad]; over a periodic orbit its max or min."""
    if p.ips == 2:
        g = p.u[:, 2] - p.u[:, 1]
        return g.max() if which == "max" else g.min()
    return p.u[0, 2] - p.u[0, 1]


def _inside(p, which: str) -> float:
    """1.0 when the point (over its whole orbit, if periodic) lies inside the model's
    validity envelope (paper Table 1, envelope.py), else 0.0."""
    from .envelope import envelope
    return 1.0 if envelope().point_inside(p) else 0.0


VEHICLE_QUANTITIES = {
    "de": Quantity("par", 0, 1.0, r"$\delta_e$ [deg]"),
    "phi": Quantity("par", 1, 1.0, r"$\phi$ [-]"),
    "gamma_c": Quantity("par", 2, 1.0, r"$\gamma_c$ [deg]"),
    "gamma": Quantity("fn", None, DEG, r"$\gamma$ [deg]", _gamma),
    "Ma": Quantity("u", 0, 1.0, "Mach number [-]"),
    "alpha": Quantity("u", 1, DEG, r"$\alpha$ [deg]"),
    "theta": Quantity("u", 2, DEG, r"$\theta$ [deg]"),
    "Q": Quantity("u", 3, DEG, r"$Q$ [deg/s]"),
    "phi_state": Quantity("u", 4, 1.0, r"$\phi$ [-]"),
    "period": Quantity("par", 10, 1.0, "period [s]"),
    "L2-NORM": Quantity("measure", None, 1.0, "L2-norm"),
    "inside": Quantity("fn", None, 1.0, "inside the validity envelope [1/0]", _inside),
}

for _name, _q in VEHICLE_QUANTITIES.items():
    register_quantity(_name, _q)
