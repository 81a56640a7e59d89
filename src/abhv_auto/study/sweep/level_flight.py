"""Does level flight at a given phi exist for a vehicle variant?

A varied vehicle starts its sequence from its own level trim at phi = 0.268.
Along the level-trim branch (gamma = 0, delta_e free) phi is not monotonic: it
falls as delta_e grows, has a minimum (the nominal vehicle's: phi = 0.2619 near
delta_e = 14.2 deg) and rises again.  A 2 % change of the pitching-moment
coefficients moves that minimum above 0.268 for some samples: there is then no
level flight at phi = 0.268 at all, and the trim's Newton iteration can only
stall.  `no_level_trim_reason` tells that case (the study's statistics count
it as 'no level trim') from a trim that exists but was missed from the
nominal guess (then it hands back a guess near it).
"""
from __future__ import annotations

import functools
from typing import Any, List, Optional, Tuple

__all__ = ["level_branch", "phi_minimum", "no_level_trim_reason"]

#: delta_e [deg] scanned along the level-trim branch, from the nominal start outward;
#: past the elevator's validity range (15 deg) on purpose: the minimum may lie beyond
SCAN_DE = (6.0, 25.0)
SCAN_STEP = 0.25
_START_DE = 12.5


def level_branch(params=None) -> List[Any]:
    """Level trims (gamma = 0) at delta_e on a grid over SCAN_DE, each from its neighbour
    (the first from the generated stpnt), sorted by delta_e; where a trim fails the scan
    stops on that side."""
    from ...vehicle.trim import TrimError, trim
    out = []
    for sign in (+1, -1):
        guess = None
        k = 0 if sign > 0 else 1
        while True:
            de = _START_DE + sign * k * SCAN_STEP
            if not SCAN_DE[0] <= de <= SCAN_DE[1]:
                break
            try:
                guess = trim(de=de, gamma=0.0, params=params, guess=guess, check_validity=False)
            except TrimError:
                break
            out.append(guess)
            k += 1
    return sorted(out, key=lambda t: t.de_deg)


def phi_minimum(branch: List[Any]) -> Tuple[float, float]:
    """(phi_min, delta_e there [deg]) along a scanned branch: the grid minimum refined by
    the parabola through it and its neighbours."""
    phis = [t.phi for t in branch]
    i = min(range(len(phis)), key=phis.__getitem__)
    if 0 < i < len(phis) - 1:
        (x0, y0), (x1, y1), (x2, y2) = ((branch[j].de_deg, phis[j]) for j in (i - 1, i, i + 1))
        den = (x0 - x1) * (x0 - x2) * (x1 - x2)
        a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
        b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
        if a > 0:
            xv = -b / (2 * a)
            c = y1 - a * x1 * x1 - b * x1
            return float(a * xv * xv + b * xv + c), float(xv)
    return float(phis[i]), float(branch[i].de_deg)


@functools.lru_cache(maxsize=1)
def _nominal_minimum() -> Tuple[float, float]:
    return phi_minimum(level_branch(None))


def no_level_trim_reason(params, phi: float) -> Tuple[Optional[str], Optional[Any]]:
    """(why there is no level trim at `phi`, None) when the scanned level-trim branch of
    the vehicle never comes down to `phi`; (None, a trim near the solution on the branch
    side of the nominal trim, delta_e below the minimum) when it does; (None, None) when
    the branch could not be scanned."""
    branch = level_branch(params)
    if len(branch) < 3:
        return None, None
    pmin, de_min = phi_minimum(branch)
    if pmin > phi:
        nom, nom_de = _nominal_minimum()
        lo, hi = branch[0].de_deg, branch[-1].de_deg
        return (f"no level flight at phi = {phi:g} for this vehicle: along its level-trim "
                f"branch (delta_e {lo:g} .. {hi:g} deg scanned) phi never falls below "
                f"{pmin:.4f} (its minimum, at delta_e = {de_min:.2f} deg; the nominal "
                f"vehicle's is {nom:.4f} at {nom_de:.2f} deg)"), None
    side = [t for t in branch if t.de_deg <= de_min]
    near = min(side or branch, key=lambda t: abs(t.phi - phi))
    return None, near
