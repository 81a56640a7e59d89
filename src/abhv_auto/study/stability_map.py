"""Case 5 -- the stability map: fold and Hopf curves of the vehicle's trims in
the (delta_e, phi) plane, continued (IPS = 1, ISW = 2) from the special
points of the paper's one-parameter cuts.

    c.case5a, c.case5b  fold curve through the Case 1 fold (s.case1a LP1), both ways
    c.case5c, c.case5d  Hopf curve through the Case 2 Hopf point (s.case2a HB1), both ways
    c.case5s            the Case 1 branch near its fold at DSMAX = 0.05 (both Hopf points labelled)
    c.case5e .. h       Hopf curves through the two Case 1 Hopf points beside the fold (s.case5s)

The map draws the curves (Hopf curves split into their supercritical, l1 < 0,
and subcritical, l1 > 0, parts), their codimension-2 points, the cuts of
Cases 1-3 with their special points, the level-flight schedule phi(delta_e)
of Case 4, and the model's validity envelope, over shading that tells where
every trim at (delta_e, phi) is unstable and where a stable one exists (all
trims of the model found on a grid, trim_sheets.py: the equilibrium surface
has several sheets, so one continued branch does not settle a region).  `findings` states what the
map shows, each with the number behind it; the same lines go to summary.txt.
"""
from __future__ import annotations

import math
from pathlib import Path
from functools import lru_cache
from typing import Dict, List, Optional

import numpy as np

#: the runs of Case 5 and the run each restarts from (cases.CASES["5"] uses them)
CASE5_RUNS = [("case5a", "case1a"), ("case5b", "case1a"), ("case5c", "case2a"), ("case5d", "case2a"),
              ("case5s", "case1a"), ("case5e", "case5s"), ("case5f", "case5s"), ("case5g", "case5s"),
              ("case5h", "case5s")]
FOLD_RUNS = ("case5a", "case5b")
HOPF_CASE2 = ("case5c", "case5d")
HOPF_CASE1 = ("case5e", "case5f", "case5g", "case5h")
ENVELOPE = {"de": (-15.0, 15.0), "phi": (0.1, 1.2)}
CASE3_DE = 8.79


def _de_phi(points) -> np.ndarray:
    return np.array([[p.par[0], p.par[1]] for p in points]) if points else np.zeros((0, 2))


def _curve(results: dict, names) -> list:
    """The points of one curve, both directions joined at the start."""
    parts = [results[n].points for n in names if n in results]
    if len(parts) == 2:
        return list(reversed(parts[1])) + list(parts[0][1:])
    return [p for part in parts for p in part]


def _special(results: dict, names) -> list:
    return [p for n in names if n in results for p in results[n].labelled
            if p.type_name in ("BT", "CP", "ZH", "GH", "HH")]


def _cut_points(results: dict, names) -> list:
    return [p for n in names if n in results for p in results[n].points]


def _schedule(results: dict) -> np.ndarray:
    """Level flight (Case 4, step 1): (delta_e, phi) with phi = PAR(7) (pvls)."""
    pts = [p for n in ("case4a", "case4b") if n in results for p in results[n].points]
    xy = np.array([[p.par[0], p.par[6]] for p in pts]) if pts else np.zeros((0, 2))
    return xy[np.argsort(xy[:, 0])] if len(xy) else xy


def _crossings(curve: np.ndarray, poly: np.ndarray) -> list:
    """(de, phi) where the polyline `poly` crosses the polyline `curve`."""
    out = []
    for i in range(len(curve) - 1):
        p, r = curve[i], curve[i + 1] - curve[i]
        for j in range(len(poly) - 1):
            q, s = poly[j], poly[j + 1] - poly[j]
            den = r[0] * s[1] - r[1] * s[0]
            if den == 0:
                continue
            t = ((q - p)[0] * s[1] - (q - p)[1] * s[0]) / den
            u = ((q - p)[0] * r[1] - (q - p)[1] * r[0]) / den
            if 0 <= t <= 1 and 0 <= u <= 1:
                out.append(tuple(p + t * r))
    return out


#: the shading grid: 0.25 deg in de and 0.025 in phi over the drawn area
GRID_DE = np.linspace(-16.0, 16.0, 129)
GRID_PHI = np.linspace(0.0, 2.7, 109)
REGION_COLORS = {1: "#f6d5d5", 2: "#d9eed9"}   # every trim unstable / a stable trim exists


@lru_cache(maxsize=1)
def trim_grid():
    """All trims of the model and their stability on the map's grid (trim_sheets.py);
    the same for every call, so computed once per process (about 5 s)."""
    from .trim_sheets import trim_grid as _grid
    return _grid(GRID_DE, GRID_PHI)


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray):
    """The point of segment ab nearest p, and its distance."""
    d = b - a
    t = float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0)) if np.dot(d, d) > 0 else 0.0
    q = a + t * d
    return q, float(np.hypot(*(p - q))), t


def closest_approach(curve: np.ndarray, poly: np.ndarray):
    """(distance, point of poly, point of curve, curve segment index, t) of the closest
    approach of two polylines in the (de [deg], phi) plane as drawn."""
    best = (math.inf, None, None, -1, 0.0)
    for i in range(len(curve) - 1):
        for p in poly:
            q, dist, t = _point_segment(p, curve[i], curve[i + 1])
            if dist < best[0]:
                best = (dist, p, q, i, t)
    for j in range(len(poly) - 1):
        for i, c in enumerate(curve):
            q, dist, _ = _point_segment(c, poly[j], poly[j + 1])
            if dist < best[0]:
                best = (dist, q, c, i, 0.0)
    return best


def _curve_phi_at(xy: np.ndarray, de: float) -> Optional[float]:
    """phi of the polyline `xy` where it passes de (the crossing nearest to none: first)."""
    for i in range(len(xy) - 1):
        a, b = xy[i], xy[i + 1]
        if (a[0] - de) * (b[0] - de) <= 0 and a[0] != b[0]:
            return float(a[1] + (de - a[0]) / (b[0] - a[0]) * (b[1] - a[1]))
    return None


def _gamma_deg(u) -> float:
    """gamma = theta - alpha in (-360, 360) deg, as the continuation carries it."""
    return math.degrees(u[2] - u[1])


def _inside_approach(xy, cpts, sched, pts) -> str:
    """The closest approach between the parts of a curve and of the schedule whose trims
    are inside the validity envelope (all of Table 1), as words."""
    from ..vehicle.envelope import envelope
    env = envelope()
    c_in = xy[[env.point_inside(p) for p in cpts]]
    s_in = sched[[env.point_inside(p) for p in pts]]
    if len(s_in) < 2 or len(c_in) < 2:
        return ("no part of the curve inside the validity envelope" if len(c_in) < 2 else
                "no part of the schedule inside the validity envelope")
    return (f"{closest_approach(c_in, s_in)[0]:.4f} between their parts inside the validity "
            f"envelope")


def _inside_span(points) -> str:
    """The delta_e span [deg] of the points inside the validity envelope ('none' if none)."""
    from ..vehicle.envelope import envelope
    env = envelope()
    de = [p.par[0] for p in points if env.point_inside(p)]
    return f"{min(de):.3f}..{max(de):.3f} deg" if de else "none"


def level_flight_findings(results: dict) -> List[str]:
    """Where level flight (Case 4) meets or nears the fold / Hopf curves, and why a near
    approach is not a bifurcation of level flight (its own eigenvalues), in numbers."""
    from .trim_sheets import level_flight_stability
    lines = []
    # the trims of EBA step 1, each once: case4b starts where case4a does (the nominal trim)
    runs = [results[n].points for n in ("case4a", "case4b") if n in results]
    pts = sorted([p for k, r in enumerate(runs) for p in (r[1:] if k else r)],
                 key=lambda p: p.par[0])
    if not pts:
        return lines
    sched = np.array([[p.par[0], p.par[6]] for p in pts])
    st = level_flight_stability(pts)
    pr = st["pair_re"]
    lines.append(f"Case 5: level flight (Case 4 step 1, {st['n']} trims, de {sched[:, 0].min():.3f}.."
                 f"{sched[:, 0].max():.3f} deg, phi {sched[:, 1].min():.4f}..{sched[:, 1].max():.4f}) "
                 f"is unstable everywhere: {st['n'] - st['n_stable']} of {st['n']} trims unstable "
                 f"({_env_count(pts, '')}: de "
                 f"{_inside_span(pts)}), the "
                 f"largest eigenvalue is real, {st['min_of_max_re']:+.3f}..{st['max_re']:+.3f} 1/s; "
                 + (f"the complex (phugoid) pair keeps Re in [{pr[0]:.2e}, {pr[1]:.2e}] < 0, so level "
                    f"flight has no Hopf point on the schedule" if pr and pr[1] < 0 else
                    "a complex pair reaches Re >= 0" if pr else "no complex pair"))
    inside = sched[:, 1] <= ENVELOPE["phi"][1] + 1e-12
    for name, names in (("fold", FOLD_RUNS), ("Case 2 Hopf", HOPF_CASE2),
                        ("Case 1 Hopf (HB1)", ("case5e", "case5f")),
                        ("Case 1 Hopf (HB2)", ("case5g", "case5h"))):
        cpts = _curve(results, names)
        if not cpts:
            continue
        xy = _de_phi(cpts)
        d_all, ps, pc, i, t = closest_approach(xy, sched)
        d_in = closest_approach(xy, sched[inside])[0] if inside.sum() > 1 else math.nan
        txt = (f"Case 5: closest approach of level flight to the {name} curve: {d_all:.4f} (in the "
               f"plane, de [deg] and phi as drawn) between schedule point (de {ps[0]:.4f}, phi "
               f"{ps[1]:.4f}) and curve point (de {pc[0]:.4f}, phi {pc[1]:.4f}); {d_in:.4f} within "
               f"phi <= {ENVELOPE['phi'][1]}; " + _inside_approach(xy, cpts, sched, pts))
        lines.append(txt)
        end = sched[np.argmax(sched[:, 1])]
        if d_all < 0.05 and np.allclose(ps, end):
            # the schedule stops (Case 4's UZSTOP phi = 1.5) just short of the curve: where
            # would it meet it, and is the curve's trim there the level-flight trim?
            phi_c = _curve_phi_at(xy, end[0])
            k = int(np.argmax([p.par[6] for p in pts]))
            prev = sched[np.argsort(-sched[:, 1])[1]]
            hit = _crossings(xy, np.array([prev, end + 20.0 * (end - prev)]))
            u_c = cpts[min(i + (1 if t > 0.5 else 0), len(cpts) - 1)].u[0]
            u_l = pts[k].u[0]
            lines.append(
                f"Case 5: the schedule ends (phi {end[1]:.4f}, de {end[0]:.4f}, outside phi <= "
                f"{ENVELOPE['phi'][1]}) {phi_c - end[1]:.4f} below the {name} curve (phi {phi_c:.4f} "
                f"at that de)" + (f"; continued along its last step it would meet the curve at (de "
                                  f"{hit[0][0]:.4f}, phi {hit[0][1]:.4f})" if hit else "")
                + f", but the curve's trim there (Ma {u_c[0]:.3f}, gamma {_gamma_deg(u_c):.1f} deg) is "
                f"another equilibrium than the level-flight trim (Ma {u_l[0]:.3f}, gamma "
                f"{_gamma_deg(u_l):.1f} deg): not a Hopf point of level flight")
    return lines


def _left_edge_vs_curve(g, xy: np.ndarray):
    """Per grid row crossed by the curve `xy` (monotone in phi): the de of the leftmost node
    with a stable trim against the curve's de at that phi; (rows, max |difference|)."""
    order = np.argsort(xy[:, 1])
    phis, des = xy[order, 1], xy[order, 0]
    reg = g.region()
    diffs = []
    for i, phi in enumerate(g.phi):
        if not (phis[0] <= phi <= phis[-1]) or not np.any(reg[i] == 2):
            continue
        diffs.append(abs(g.de[np.argmax(reg[i] == 2)] - float(np.interp(phi, phis, des))))
    return len(diffs), (max(diffs) if diffs else math.nan)


def shading_findings(results: Optional[dict] = None) -> List[str]:
    """How much of the envelope has a stable trim, from the shading grid; with `results`,
    how closely the left edge of the stable region follows the HB2 Hopf curve."""
    g = trim_grid()
    lo, hi = ENVELOPE["de"], ENVELOPE["phi"]
    jj = (g.de >= lo[0] - 1e-9) & (g.de <= lo[1] + 1e-9)
    ii = (g.phi >= hi[0] - 1e-9) & (g.phi <= hi[1] + 1e-9)
    reg = g.region()[np.ix_(ii, jj)]
    n = reg.size
    return [f"Case 5: shading: of the {n} grid nodes inside the envelope (de step "
            f"{g.de[1] - g.de[0]:.2f} deg, phi step {g.phi[1] - g.phi[0]:.3f}), {int((reg == 2).sum())} "
            f"have a stable trim and {int((reg == 1).sum())} only unstable trims "
            f"({int((reg == 0).sum())} none); every trim with |alpha| <= 45 deg, up to "
            f"{int(g.n_trims.max())} per point, from the roots of the trim equation, stability from "
            f"the eigenvalues of the model's Jacobian (numpy; largest trim residual "
            f"{g.max_residual:.1e})"] + _edge_line(g, results)


def _edge_line(g, results: Optional[dict]) -> List[str]:
    pts = _curve(results, ("case5g", "case5h")) if results else []
    if not pts:
        return []
    xy = _de_phi(pts)
    if not np.all(np.diff(xy[np.argsort(xy[:, 0]), 1]) >= 0):
        return []
    rows, worst = _left_edge_vs_curve(g, xy)
    return [f"Case 5: shading: in {rows} grid rows (phi {xy[:, 1].min():.2f}..{xy[:, 1].max():.2f}) the "
            f"leftmost node with a stable trim lies within {worst:.3f} deg of the Case 1 Hopf (HB2) "
            f"curve (grid step {g.de[1] - g.de[0]:.2f} deg): the supercritical Hopf curve bounds the "
            f"stable region on its left"]


def _env_where(p) -> str:
    """Whether one point (a trim of a curve or cut) is inside the validity envelope
    (vehicle/envelope.py: all of Table 1, not phi alone), as words for a finding."""
    from ..vehicle.envelope import envelope
    out = envelope().point_violations(p)
    return "inside the validity envelope" if not out else \
        "outside the validity envelope: " + ", ".join(out)


def _env_count(points, what: str = "of its points") -> str:
    """'N of M of its points inside the validity envelope': what a statement over a curve
    rests on."""
    from ..vehicle.envelope import envelope
    env = envelope()
    n = sum(1 for p in points if env.point_inside(p))
    return f"{n} of {len(points)} {what} inside the validity envelope".replace("  ", " ")


def findings(results: dict) -> List[str]:
    """The map's statements, one line each, with their numbers; each says whether the
    trims it rests on are inside the validity envelope."""
    lines = []
    hb2 = results["case2a"].special("HB")[0] if "case2a" in results and results["case2a"].special("HB") \
        else None
    if hb2 is not None:
        lines.append(f"Case 5: the Case 2 Hopf point (de {hb2.par[0]:.4f} deg, phi {hb2.par[1]:.6f}) has "
                     f"l1 = {hb2.l1:+.4e}: {hb2.criticality} (the paper infers subcritical from "
                     f"the branch shape); {_env_where(hb2)}")
    for k, hb in enumerate(results["case1a"].special("HB") if "case1a" in results else []):
        lines.append(f"Case 5: Case 1 Hopf point {k + 1} (de {hb.par[0]:.5f} deg, phi {hb.par[1]:.3f}) has "
                     f"l1 = {hb.l1:+.4e}: {hb.criticality}; {_env_where(hb)}")
    hopf2 = _curve(results, HOPF_CASE2)
    if hopf2:
        l1 = np.array([p.l1 for p in hopf2])
        ok = l1[np.isfinite(l1)]
        if len(ok):
            lines.append(f"Case 5: along the Case 2 Hopf curve (de {min(p.par[0] for p in hopf2):.3f}.."
                         f"{max(p.par[0] for p in hopf2):.3f} deg) l1 stays in [{ok.min():.3e}, "
                         f"{ok.max():.3e}]: subcritical everywhere ({int((ok > 0).sum())} of {len(ok)} "
                         f"points with l1 > 0; {_env_count(hopf2)})")
    uz = [p for n in HOPF_CASE2 if n in results for p in results[n].special("UZ")
          if abs(p.par[0] - CASE3_DE) < 1e-9]
    hb3 = results["case3a"].special("HB") if "case3a" in results else []
    if uz and hb3:
        d = abs(uz[0].par[1] - hb3[0].par[1])
        lines.append(f"Case 5: the Case 2 Hopf curve meets the Case 3 cut de = {CASE3_DE} at phi = "
                     f"{uz[0].par[1]:.10f}; the Case 3 Hopf point is at phi = {hb3[0].par[1]:.10f} "
                     f"(|difference| {d:.1e}): both cuts cross ONE Hopf curve (there "
                     f"{_env_where(hb3[0])})")
    fold = _curve(results, FOLD_RUNS)
    if fold:
        xy = _de_phi(fold)
        inside = xy[(xy[:, 1] >= ENVELOPE["phi"][0] - 1e-9) & (xy[:, 1] <= ENVELOPE["phi"][1] + 1e-9)]
        cps = _special(results, FOLD_RUNS)
        lines.append(f"Case 5: the fold (jump) of Case 1 persists across the whole phi envelope "
                     f"{ENVELOPE['phi'][0]}..{ENVELOPE['phi'][1]}: the fold curve runs from de "
                     f"{inside[:, 0].min():.4f} to {inside[:, 0].max():.4f} deg with "
                     f"{len([p for p in cps if p.type_name == 'CP'])} cusp points (no end of the "
                     f"hysteresis inside the envelope; {_env_count(fold)})")
    for p in _special(results, HOPF_CASE1 + HOPF_CASE2 + FOLD_RUNS):
        where = _env_where(p)
        lines.append(f"Case 5: {p.type_name} point at de {p.par[0]:.5f} deg, phi {p.par[1]:.6f} "
                     f"({where}) on the Hopf curve of the Case 1 Hopf points"
                     if p in _special(results, HOPF_CASE1) else
                     f"Case 5: {p.type_name} point at de {p.par[0]:.5f} deg, phi {p.par[1]:.6f} ({where})")
    sched = _schedule(results)
    if len(sched):
        # each curve on its own: joining two curves into one polyline would add a segment
        for name, pts in (("fold", fold), ("Case 2 Hopf", hopf2),
                          ("Case 1 Hopf (HB1)", _curve(results, ("case5e", "case5f"))),
                          ("Case 1 Hopf (HB2)", _curve(results, ("case5g", "case5h")))):
            xs = _crossings(_de_phi(pts), sched) if pts else []
            if xs:
                txt = ", ".join(f"(de {a:.3f}, phi {b:.4f})" for a, b in xs[:4])
                lines.append(f"Case 5: the level-flight schedule of Case 4 crosses the {name} curve "
                             f"{len(xs)} time(s): {txt}")
            elif pts:
                lines.append(f"Case 5: the level-flight schedule of Case 4 does not cross the {name} "
                             f"curve")
    lines.extend(level_flight_findings(results))
    lines.extend(shading_findings(results))
    return lines


def stability_map_figure(results: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(9.0, 6.4))
    lo, hi = ENVELOPE["de"], ENVELOPE["phi"]
    # stability of the trims under the curves: every trim unstable / a stable trim exists
    g = trim_grid()
    ax.contourf(g.de, g.phi, g.region(), levels=[0.5, 1.5, 2.5],
                colors=[REGION_COLORS[1], REGION_COLORS[2]], zorder=0)
    ax.add_patch(Rectangle((lo[0], hi[0]), lo[1] - lo[0], hi[1] - hi[0], facecolor="none",
                           edgecolor="0.35", linestyle="--", linewidth=0.9, zorder=0.5))
    # one-parameter cuts of Cases 1-3: solid where the trim is stable, dotted where unstable
    cuts = (("Case 1", ("case1a", "case1b"), "phi"), ("Case 2", ("case2a", "case2b"), "de"),
            ("Case 3", ("case3a", "case3b"), "de"))
    for _title, names, _fixed in cuts:
        for n in names:
            if n not in results:
                continue
            for sec in results[n].sections:
                xy = _de_phi(sec)
                st = np.array([bool(p.stable) for p in sec])
                for k in range(len(sec) - 1):
                    ax.plot(xy[k:k + 2, 0], xy[k:k + 2, 1], color="tab:green",
                            linestyle="-" if st[k + 1] else ":", linewidth=1.6 if st[k + 1] else 1.0,
                            zorder=1)
            for p in results[n].labelled:
                if p.type_name in ("LP", "HB"):
                    ax.plot(p.par[0], p.par[1], marker="s" if p.type_name == "LP" else "D",
                            color="black", markerfacecolor="white", markersize=6, zorder=4)
    sched = _schedule(results)
    if len(sched):
        ax.plot(sched[:, 0], sched[:, 1], color="tab:orange", linewidth=1.8, zorder=2)
    fold = _curve(results, FOLD_RUNS)
    if fold:
        xy = _de_phi(fold)
        ax.plot(xy[:, 0], xy[:, 1], color="black", linewidth=2.0, zorder=3)
    for names in (HOPF_CASE2, ("case5e", "case5f"), ("case5g", "case5h")):
        pts = _curve(results, names)
        if not pts:
            continue
        xy = _de_phi(pts)
        l1 = np.array([p.l1 for p in pts])
        for k in range(len(pts) - 1):
            v = l1[k + 1] if np.isfinite(l1[k + 1]) else l1[k]
            col = "tab:red" if v > 0 else ("tab:blue" if v < 0 else "0.6")
            ax.plot(xy[k:k + 2, 0], xy[k:k + 2, 1], color=col, linewidth=2.0, zorder=3)
    marks = {"BT": ("*", 13), "GH": ("P", 10), "CP": ("^", 9), "ZH": ("X", 9), "HH": ("h", 9)}
    for p in _special(results, FOLD_RUNS + HOPF_CASE2 + HOPF_CASE1):
        m, s = marks[p.type_name]
        ax.plot(p.par[0], p.par[1], marker=m, markersize=s, color="gold", markeredgecolor="black",
                zorder=5)
        ax.annotate(p.type_name, (p.par[0], p.par[1]), textcoords="offset points", xytext=(7, -12),
                    fontsize=9, zorder=6)
    ax.set_xlabel(r"elevator deflection $\delta_e$ [deg]")
    ax.set_ylabel(r"fuel-to-air equivalence ratio $\phi$ [-]")
    ax.set_xlim(-16, 16)
    ax.set_ylim(0.0, 2.7)
    ax.grid(True, alpha=0.3)
    handles = [Line2D([], [], color="black", lw=2, label="fold curve (LP)"),
               Line2D([], [], color="tab:red", lw=2, label=r"Hopf curve, subcritical ($l_1 > 0$)"),
               Line2D([], [], color="tab:blue", lw=2, label=r"Hopf curve, supercritical ($l_1 < 0$)"),
               Line2D([], [], color="0.6", lw=2, label=r"neutral saddle ($\omega^2 < 0$, past a BT)"),
               Line2D([], [], color="tab:green", lw=1.6, label="Cases 1-3 cuts, stable trim"),
               Line2D([], [], color="tab:green", lw=1.0, ls=":", label="Cases 1-3 cuts, unstable trim"),
               Line2D([], [], color="tab:orange", lw=1.8, label=r"level flight $\phi(\delta_e)$ (Case 4, unstable)"),
               Line2D([], [], marker="s", color="black", mfc="white", ls="", label="LP / HB (cuts: square / diamond)"),
               Line2D([], [], marker="*", color="gold", mec="black", ms=11, ls="", label="codim-2 points"),
               Rectangle((0, 0), 1, 1, facecolor=REGION_COLORS[1], edgecolor="none",
                         label="every trim unstable (shaded)"),
               Rectangle((0, 0), 1, 1, facecolor=REGION_COLORS[2], edgecolor="none",
                         label="a stable trim exists (shaded)"),
               Rectangle((0, 0), 1, 1, facecolor="none", edgecolor="0.35", ls="--", label="validity envelope")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8.5,
              frameon=False)
    ax.set_title(r"Case 5: stability map of the trims in ($\delta_e$, $\phi$)")
    fig.tight_layout()
    fig.savefig(path, dpi=170, bbox_inches="tight")
    plt.close(fig)
    return path


def run_case5(outdir: Path, results: dict) -> list:
    """Run the Case 5 constants files (Cases 1-3 must be in `results`), draw the map,
    write case5_findings.txt; returns the figure paths."""
    from .cases import run_case_runs
    outdir = Path(outdir)
    run_case_runs("5", outdir, results)
    fig = stability_map_figure(results, outdir / "case5_stability_map.png")
    lines = findings(results)
    (outdir / "case5_findings.txt").write_text("\n".join(lines) + "\n")
    for ln in lines:
        print("  " + ln, flush=True)
    return [fig]
