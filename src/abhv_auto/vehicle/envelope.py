"""The model's validity envelope (paper Table 1, from Parker et al. 2007) as data.

The curve fits of the aerodynamics and the thrust hold for

    altitude h      25 .. 40 km        (the model flies at a fixed h0 = 85,000 ft = 25.9 km)
    phi             0.1 .. 1.2
    delta_e         -15 .. 15 deg
    alpha           -10 .. 10 deg
    qbar            500 .. 2000 lbf/ft^2

At the fixed altitude the dynamic-pressure range is a Mach range (qbar = rho (v Ma)^2 / 2),
Ma 3.42 .. 6.85 with the default parameters: the nominal trim (Ma 6.84, qbar = 1998) sits
just inside its upper end.  Everything that draws, tabulates or simulates asks this module
whether a state is inside, so the one table decides everywhere.

The bounds are closed and tested with a tolerance, BOUND_TOLERANCE = 1e-7 of each range's
width (phi: 1.1e-7; delta_e: 3e-6 deg; alpha: 2e-6 deg; Mach: 3.4e-7): a value that far
outside a bound is on it.  A point placed on a bound (a UZ at phi = 0.1, a run ending at
delta_e = 15) arrives there only to rounding (phi = 0.09999999999999988) or to the
continuation's location error (our ~1e-12, the stock AUTO-07p's up to ~1e-8 relative);
without the tolerance such a point would be "inside" in one run and "outside" in the next.
The curve fits behind the ranges mean nothing at that scale, so nothing real is admitted.

    env = envelope()                       # default parameters
    env.violations(de_deg=12.5, phi=0.8, alpha_deg=0.77, Ma=7.68)   # -> ['qbar']
    env.point_violations(p)                # a continuation Point (equilibrium or orbit)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

from .model import BOUND_TOLERANCE, VALIDITY, Parameters, Range

__all__ = ["Envelope", "envelope", "within", "ALTITUDE_KM", "ENVELOPE_NOTE", "BOUND_TOLERANCE"]

#: The model's fixed altitude h0 = 85,000 ft (MODEL.md: rho is taken there).
ALTITUDE_KM = 85000.0 * 0.3048 / 1000.0

#: One line for captions and legends.
ENVELOPE_NOTE = "validity envelope (paper Table 1)"

def within(x, lo: float, hi: float, tol: float = BOUND_TOLERANCE):
    """lo <= x <= hi with the bounds widened by tol * (hi - lo); x a scalar or an array
    (model.Range.contains: one rule; BOUND_TOLERANCE is defined beside it)."""
    return Range(lo, hi, "").contains(x, tol)


@dataclass(frozen=True)
class Envelope:
    """The validity ranges, with qbar turned into the Mach range at the model's altitude.

    ranges: {'phi', 'de_deg', 'alpha_deg', 'qbar', 'h_km'} -> Range (paper Table 1);
    mach: (lo, hi) Mach numbers giving qbar = 500 and 2000 lbf/ft^2.
    """

    ranges: Dict[str, Range]
    mach: Tuple[float, float]
    altitude_km: float = ALTITUDE_KM
    tolerance: float = BOUND_TOLERANCE

    def contains(self, key: str, x):
        """x inside range `key` ('phi', 'de_deg', 'alpha_deg', 'h_km', 'qbar', or 'Ma' for
        the Mach range), bounds included to the tolerance; elementwise for an array."""
        lo, hi = self.mach if key == "Ma" else self.ranges[key][:2]
        return within(x, lo, hi, self.tolerance)

    def violations(self, *, de_deg=None, phi=None, alpha_deg=None, Ma=None) -> List[str]:
        """Names of the ranges a state leaves ('de', 'phi', 'alpha', 'qbar', 'h'), empty when
        inside.  Each argument may be a scalar or an array (then: leaves it anywhere)."""
        out = []
        if not self.contains("h_km", self.altitude_km):
            out.append("h")
        for name, key, x in (("de", "de_deg", de_deg), ("phi", "phi", phi),
                             ("alpha", "alpha_deg", alpha_deg), ("qbar", "Ma", Ma)):
            if x is not None and not np.all(self.contains(key, x)):
                out.append(name)
        return out

    def inside(self, **state) -> bool:
        return not self.violations(**state)

    def state_inside(self, states: np.ndarray, de_deg: float, phi: float) -> np.ndarray:
        """Per row of `states` (Ma, alpha [rad], theta, Q): inside the envelope?"""
        s = np.atleast_2d(np.asarray(states, float))
        ok = self.contains("Ma", s[:, 0]) & self.contains("alpha_deg", np.degrees(s[:, 1]))
        inputs_ok = not self.violations(de_deg=de_deg, phi=phi)
        return ok & inputs_ok

    def point_violations(self, p) -> List[str]:
        """The ranges a continuation Point leaves: its inputs (PAR(1) = delta_e, phi from
        U(5) for the EBA problem, NDIM 5, else PAR(7) = phi as pvls reports it) and, over
        the whole orbit for a periodic solution, its Mach number and angle of attack.
        A point of a fold or Hopf locus (ISW = 2) carries the extended system's U, whose
        columns beyond the states are null vectors, never phi: U(1..4) and PAR(7) are read."""
        u = np.atleast_2d(np.asarray(p.u, float))
        if u.shape[1] == 5 and getattr(p, "ndim", 5) == 5:
            phi = u[:, 4]
        else:
            phi = p.par[6] if p.par[6] != 0.0 else p.par[1]
        return self.violations(de_deg=p.par[0], phi=phi, alpha_deg=np.degrees(u[:, 1]),
                               Ma=u[:, 0])

    def point_inside(self, p) -> bool:
        return not self.point_violations(p)

    def describe(self) -> str:
        r = self.ranges
        return (f"phi {r['phi'].lo:g}..{r['phi'].hi:g}, delta_e {r['de_deg'].lo:g}..{r['de_deg'].hi:g}"
                f" deg, alpha {r['alpha_deg'].lo:g}..{r['alpha_deg'].hi:g} deg, qbar "
                f"{r['qbar'].lo:g}..{r['qbar'].hi:g} lbf/ft^2 (Ma {self.mach[0]:.2f}.."
                f"{self.mach[1]:.2f} at h = {self.altitude_km:.1f} km)")


def envelope(params: Optional[Parameters] = None) -> Envelope:
    """The envelope for `params` (default parameters if None)."""
    p = Parameters.default() if params is None else params
    q = VALIDITY["qbar"]
    mach = tuple(math.sqrt(2.0 * x / p.rho) / p.v for x in (q.lo, q.hi))
    return Envelope(dict(VALIDITY), (mach[0], mach[1]))
