"""Case 4's "optimal combination" of delta_e and phi on the level-flight schedule, and
the best combination inside the model's validity envelope.

The paper picks the point of the delta_e-phi schedule nearest the origin of its plot.
Distances are measured with delta_e / 15 deg and phi / 1.2 (OPTIMAL_SCALE: the envelope's
input limits, so both axes are unit-free and of equal weight).  For level flight that
point (delta_e 9.44 deg, phi 0.412) flies at Ma 10.46, far above the envelope's Mach range
(qbar > 2000 psf): the curve fits do not hold there.  So besides it we give

    the best combination inside the envelope: the same least distance, taken only over
    the part of the schedule whose trims are inside the validity envelope
    (vehicle/envelope.py: delta_e, phi, alpha and qbar, i.e. Mach, all within their
    bounds), with the ends of that part located to 1e-12 deg in delta_e.

Mach and alpha between the step-1 points come from cubic splines through them (the
schedule's own spline gives phi).  Nothing is in-envelope by assumption: a schedule with no
inside part has no such point (None), and every OptimalPoint says which ranges it leaves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

from ..vehicle.envelope import envelope as default_envelope
from ..vehicle.model import VALIDITY

__all__ = ["OPTIMAL_SCALE", "OptimalPoint", "optimal_combination", "best_inside_envelope",
           "bound_text"]

DEG = 180.0 / math.pi
#: Normalisation of the delta_e-phi plane for the "optimal combination": the model's
#: validity limits (paper Table 1, |delta_e| <= 15 deg, phi <= 1.2), so both axes are
#: unit-free and of equal weight, as on a plot framed by those limits.
OPTIMAL_SCALE = (VALIDITY["de_deg"].hi, VALIDITY["phi"].hi)
_GRID = 4001            # first look along the schedule, before the bounded refinement
_EDGE_XTOL = 1e-12      # delta_e [deg] to which an end of the inside part is located

_RANGE_TEXT = {"de": "delta_e", "phi": "phi", "alpha": "alpha"}


@dataclass
class OptimalPoint:
    """A point of the schedule and its distance from the origin of the scaled
    (delta_e/scale[0], phi/scale[1]) plane, with its trim's Mach number and alpha.

    violations: the validity ranges the trim leaves ('qbar', 'de', 'phi', 'alpha'; empty:
    inside the envelope).  on_bound: for the best point inside the envelope when it lies
    where the schedule leaves the envelope, the ranges it leaves just beyond (else empty).
    """

    de_deg: float
    phi: float
    distance: float
    scale: Tuple[float, float]
    Ma: float
    alpha_deg: float
    violations: List[str] = field(default_factory=list)
    on_bound: List[str] = field(default_factory=list)

    @property
    def inside(self) -> bool:
        return not self.violations

    def where(self, env=None) -> str:
        """'inside the validity envelope' or 'OUTSIDE ... (what it leaves)'."""
        if self.inside:
            edge = f", on its bound {bound_text(self, env)}" if self.on_bound else ""
            return "inside the validity envelope" + edge
        return f"OUTSIDE the validity envelope ({_leaves_text(self, env)})"


def bound_text(o: OptimalPoint, env=None) -> str:
    """The envelope bounds a point lies on (o.on_bound), e.g. 'qbar = 2000 psf (Ma 6.844)'."""
    env = env or default_envelope()
    out = []
    for n in o.on_bound:
        if n == "qbar":
            hi = abs(o.Ma - env.mach[1]) < abs(o.Ma - env.mach[0])
            out.append(f"qbar = {2000 if hi else 500} psf (Ma {env.mach[1 if hi else 0]:.3f})")
        else:
            key, x = {"de": ("de_deg", o.de_deg), "phi": ("phi", o.phi),
                      "alpha": ("alpha_deg", o.alpha_deg)}.get(n, (None, None))
            if key is None:
                out.append(n)
                continue
            r = env.ranges[key]
            b = r.lo if abs(x - r.lo) < abs(x - r.hi) else r.hi
            out.append(f"{_RANGE_TEXT[n]} = {b:g}")
    return ", ".join(out)


def _leaves_text(o: OptimalPoint, env=None) -> str:
    env = env or default_envelope()
    parts = []
    for n in o.violations:
        if n == "qbar":
            side = ">" if o.Ma > env.mach[1] else "<"
            q = 2000 if side == ">" else 500
            parts.append(f"qbar {side} {q} psf: Ma {o.Ma:.3f} {side} "
                         f"{env.mach[1] if side == '>' else env.mach[0]:.3f}")
        elif n == "alpha":
            parts.append(f"alpha {o.alpha_deg:.3f} deg")
        elif n == "de":
            parts.append(f"delta_e {o.de_deg:.3f} deg")
        elif n == "phi":
            parts.append(f"phi {o.phi:.4f}")
        else:
            parts.append(n)
    return "; ".join(parts)


class _Along:
    """phi, Mach and alpha along the schedule as functions of delta_e [deg]."""

    def __init__(self, run, schedule, scale, env):
        from scipy.interpolate import CubicSpline
        self.spline = schedule.spline()
        self.sd, self.sp = float(scale[0]), float(scale[1])
        self.env = env or default_envelope()
        pts = sorted(run._points(None), key=lambda p: p.par[0])
        de_all = np.array([p.par[0] for p in pts])
        keep = np.concatenate([[True], np.diff(de_all) > 1e-9])
        self.ma = CubicSpline(de_all[keep], [p.u[0, 0] for p, k in zip(pts, keep) if k])
        self.al = CubicSpline(de_all[keep], [p.u[0, 1] * DEG for p, k in zip(pts, keep) if k])
        x = np.array(schedule.de_nodes_deg)
        self.grid = np.linspace(x[0], x[-1], _GRID)

    def dist(self, de):
        return np.hypot(np.asarray(de) / self.sd, self.spline(de) / self.sp)

    def violations(self, de: float) -> List[str]:
        return self.env.violations(de_deg=de, phi=float(self.spline(de)),
                                   alpha_deg=float(self.al(de)), Ma=float(self.ma(de)))

    def inside(self, de) -> np.ndarray:
        de = np.asarray(de, float)
        e = self.env
        return (e.contains("de_deg", de) & e.contains("phi", self.spline(de))
                & e.contains("alpha_deg", self.al(de)) & e.contains("Ma", self.ma(de)))

    def point(self, de: float, on_bound=()) -> OptimalPoint:
        de = float(de)
        return OptimalPoint(de, float(self.spline(de)), float(self.dist(de)), (self.sd, self.sp),
                            float(self.ma(de)), float(self.al(de)), self.violations(de),
                            list(on_bound))

    def minimise(self, lo: float, hi: float) -> float:
        """The least distance on [lo, hi]: the grid's best, refined by a bounded search."""
        from scipy.optimize import minimize_scalar
        g = self.grid[(self.grid >= lo) & (self.grid <= hi)]
        g = np.concatenate([[lo], g, [hi]])
        d = self.dist(g)
        k = int(np.argmin(d))
        a, b = g[max(k - 1, 0)], g[min(k + 1, len(g) - 1)]
        if b <= a:
            return float(g[k])
        x = minimize_scalar(lambda t: float(self.dist(t)), bounds=(a, b), method="bounded",
                            options={"xatol": 1e-10}).x
        return float(x) if self.dist(x) <= d[k] else float(g[k])

    def edge(self, a: float, b: float) -> float:
        """The end of the inside part between a (inside) and b (outside), by bisection."""
        while abs(b - a) > _EDGE_XTOL:
            m = 0.5 * (a + b)
            if self.inside(m):
                a = m
            else:
                b = m
        return a


def optimal_combination(run, schedule, scale: Tuple[float, float] = OPTIMAL_SCALE,
                        env=None) -> OptimalPoint:
    """The paper's "optimal combination": the point of the delta_e-phi schedule at least
    distance from the origin of the plot.  Distances are measured with delta_e/scale[0]
    and phi/scale[1] (default: the validity limits 15 deg and 1.2, see OPTIMAL_SCALE;
    scale=(1, 1) gives the raw units deg and -), minimised on the spline.  Its
    `violations` say whether it is inside the envelope `env` (default parameters)."""
    along = _Along(run, schedule, scale, env)
    return along.point(along.minimise(along.grid[0], along.grid[-1]))


def best_inside_envelope(run, schedule, scale: Tuple[float, float] = OPTIMAL_SCALE,
                         env=None) -> Optional[OptimalPoint]:
    """The best combination inside the validity envelope (the rule in the module text):
    the least scaled distance from the origin over the schedule's inside part; None when
    no trim of the schedule is inside.  When it lies at an end of that part, `on_bound`
    names the ranges the schedule leaves just beyond it."""
    along = _Along(run, schedule, scale, env)
    g = along.grid
    ok = along.inside(g)
    if not ok.any():
        return None
    best = None
    k = 0
    while k < len(g):
        if not ok[k]:
            k += 1
            continue
        j = k
        while j + 1 < len(g) and ok[j + 1]:
            j += 1
        lo = g[k] if k == 0 else along.edge(g[k], g[k - 1])
        hi = g[j] if j == len(g) - 1 else along.edge(g[j], g[j + 1])
        x = along.minimise(lo, hi)
        bound = []
        for end, out in ((lo, g[k - 1] if k > 0 else None), (hi, g[j + 1] if j + 1 < len(g) else None)):
            if out is not None and abs(x - end) <= 1e-9:
                bound = along.violations(end + (out - end) * 1e-6)
        cand = along.point(x, bound)
        if best is None or cand.distance < best.distance:
            best = cand
        k = j + 1
    return best
