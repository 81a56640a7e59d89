"""The Case 4 (EBA) figures -- paper Figs. 12-14 -- for one EBAResult of study/eba.py."""
from __future__ import annotations

import math
from pathlib import Path
from typing import List

import numpy as np

from ..vehicle.envelope import ENVELOPE_NOTE, envelope
from .figures import figure_legend, mark, new_figure, save_figure
from .figures.style import OUTSIDE_COLOR, use_style, wrap_deg
from .plotting import LEGEND_ORDER, SPECIAL, draw_styled

DEG = 180.0 / math.pi


def _step2_arrays(res):
    pts = res.step2_points
    env = envelope()
    de = np.array([p.par[0] for p in pts])
    return pts, de, {"phi": np.array([p.par[6] for p in pts]),
                     "alpha": np.array([p.u[0, 1] * DEG for p in pts]),
                     "Ma": np.array([p.u[0, 0] for p in pts]),
                     "theta": wrap_deg(np.array([p.u[0, 2] * DEG for p in pts])),
                     "gamma": np.array([(p.u[0, 2] - p.u[0, 1]) * DEG for p in pts]),
                     "stable": [bool(p.stable) for p in pts],
                     "inside": [env.point_inside(p) for p in pts]}


def _special(ax, pts, xs, ys, texts=True):
    for p, x, y in zip(pts, xs, ys):
        if p.lab and p.type_name in SPECIAL:
            m, col, text, leg = SPECIAL[p.type_name]
            mark(ax, x, y, text if texts else None, color=col, marker=m, label=leg)


def _optimum_label(what: str, o, env) -> str:
    """Legend entry of an optimum: where it is, and whether it is inside the envelope."""
    txt = f"{what}: $\\delta_e$ = {o.de_deg:.2f} deg, $\\phi$ = {o.phi:.3f}, Ma = {o.Ma:.2f}"
    if not o.inside:
        return txt + ",\n  OUTSIDE the validity envelope (" + ", ".join(
            {"qbar": f"qbar {'>' if o.Ma > env.mach[1] else '<'} "
                     f"{2000 if o.Ma > env.mach[1] else 500} psf",
             "alpha": "|alpha| > 10 deg", "de": "|delta_e| > 15 deg",
             "phi": "phi outside 0.1..1.2"}.get(v, v) for v in o.violations) + ")"
    if o.on_bound:
        from .eba_optimum import bound_text
        return txt + ",\n  on the envelope's bound " + bound_text(o, env)
    return txt


def _gamma_text(gamma_c: float) -> str:
    if gamma_c == 0:
        return "level flight"
    kind = "climb" if gamma_c > 0 else "descent"
    return f"{kind}, $\\gamma_c$ = {gamma_c:g} deg"


def make_figures(res, outdir) -> List[Path]:
    """The four Case 4 figures for one EBA result (current format); returns their paths."""
    use_style()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    pre = res.prefix
    gtxt = _gamma_text(res.gamma_c)
    env = envelope()
    s1 = res.step1
    de1, phi1, ma1 = s1.values("de"), s1.values("phi"), s1.values("Ma")
    in1 = [env.point_inside(p) for p in s1._points(None)]
    nde = np.array(res.schedule.de_nodes_deg)
    nphi = np.array(res.schedule.phi_nodes)
    o = res.optimal
    p0 = s1.results["a"].points[0]
    de0, phi0 = p0.par[0], float(p0.u[0, 4])
    start_label = ("nominal trim" if res.gamma_c == 0 else "start") + \
        f" ($\\delta_e$ = {de0:.2f} deg, $\\phi$ = {phi0:.3f})"
    made = []
    pts, de2, v2 = _step2_arrays(res)

    # 1. the schedule with the optimal combination.  The axes are drawn to the scale the
    # distance is measured in (OPTIMAL_SCALE), so the least distance is seen as drawn:
    # the circle about the origin through the optimum touches the schedule there.
    fig, (ax,) = new_figure(figsize=(8.0, 6.2))
    ok = np.array(in1)
    ax.plot(de1, np.where(ok, phi1, np.nan), "-", color="C0", lw=1.9,
            label=r"schedule $\phi = p_1(\delta_e)$ (step 1), inside the " + ENVELOPE_NOTE)
    ax.plot(de1, np.where(ok, np.nan, phi1), "-", color=OUTSIDE_COLOR, lw=1.9,
            label=r"schedule $\phi = p_1(\delta_e)$, outside the envelope")
    th = np.linspace(0.0, math.pi / 2, 200)
    ax.plot(o.distance * o.scale[0] * np.cos(th), o.distance * o.scale[1] * np.sin(th), ":",
            color="tab:red", lw=1,
            label=f"least distance from the origin ({o.scale[0]:g} deg and {o.scale[1]:g} "
                  "of equal length)")
    ax.plot([0, o.de_deg], [0, o.phi], "-", color="tab:red", lw=0.8, label="_nolegend_")
    ax.plot([o.de_deg], [o.phi], "*", color="tab:red", ms=13, zorder=6, ls="",
            label=_optimum_label("optimal combination", o, env))
    oi = res.optimal_inside
    if oi is not None and not o.inside:
        # a hollow square: it may sit on the nominal trim (the qbar = 2000 psf edge is
        # 0.007 deg from it in level flight), which stays visible inside
        ax.plot([oi.de_deg], [oi.phi], "s", color="tab:green", mfc="none", mew=2.0, ms=15,
                zorder=7, ls="",
                label=_optimum_label("best combination inside the envelope\n  (least distance "
                                     "over its part of the schedule)", oi, env))
    ax.plot([de0], [phi0], "o", color="k", mfc="white", ms=7, zorder=6, ls="", label=start_label)
    rde, rphi = env.ranges["de_deg"], env.ranges["phi"]
    ax.axhline(rphi.hi, color="0.45", lw=0.8, ls="-.",
               label=rf"input limits of the envelope: $\delta_e \leq$ {rde.hi:g} deg, "
                     rf"{rphi.lo:g} $\leq \phi \leq$ {rphi.hi:g}")
    ax.axhline(rphi.lo, color="0.45", lw=0.8, ls="-.")
    ax.axvline(rde.hi, color="0.45", lw=0.8, ls="-.")
    ax.set_xlim(0, max(de1.max(), 15) * 1.03)
    ax.set_ylim(0, max(phi1.max(), 1.2) * 1.06)
    ax.set_aspect(o.scale[0] / o.scale[1])
    ax.set_xlabel(r"elevator deflection $\delta_e$ [deg]")
    ax.set_ylabel(r"fuel-equivalence ratio $\phi$ [-]")
    ax.set_title(f"EBA step 1: $\\delta_e$-$\\phi$ schedule for {gtxt}\n"
                 "grey: outside the validity envelope (there Ma > "
                 f"{env.mach[1]:.2f}, i.e. qbar > 2000 psf, or $\\delta_e$ > 15 deg)")
    figure_legend(fig)
    made.append(save_figure(fig, outdir / f"{pre}_schedule.png"))

    # 2. gamma and Mach along the schedule.  gamma is held at gamma_c by construction
    # (step 1, to ~1e-10 deg): a flat line carries no information, its deviation does.
    fig, axes = new_figure(1, 2, figsize=(12.0, 5.0))
    ax = axes[0]
    dev1 = s1.values("gamma") - res.gamma_c
    dev2 = (v2["gamma"] - res.gamma_c) * 1e6
    ax.plot(de2, dev2, "-", color="C1", lw=1.0,
            label=r"step 2 (spline schedule): $\gamma - \gamma_c$")
    ax.plot(nde, np.interp(nde, de2, dev2), "o", color="C1", ms=2.4,
            ls="", label="step 2 at the spline nodes (step-1 trims)")
    ax.set_xlabel(r"$\delta_e$ [deg]")
    ax.set_ylabel(r"$\gamma - \gamma_c$ [$10^{-6}$ deg]")
    err1 = float(np.max(np.abs(dev1)))
    ax.set_title(f"(a) flight-path angle: $\\gamma$ = $\\gamma_c$ = {res.gamma_c:g} deg along "
                 "the schedule;\nshown: the deviation of step 2 (step 1: "
                 + (f"|$\\gamma - \\gamma_c$| $\\leq$ {err1:.0e} deg)" if err1 > 0 else
                    "exactly $\\gamma_c$)"), loc="left")
    ax = axes[1]
    ax.axhspan(env.mach[0], env.mach[1], color="tab:green", alpha=0.10, lw=0,
               label=f"Mach range of the envelope ({env.mach[0]:.2f}-{env.mach[1]:.2f})")
    ax.axvline(rde.hi, color="0.45", lw=0.8, ls="-.", label=r"$\delta_e$ = 15 deg (envelope)")
    sc = ax.scatter(de1, ma1, c=phi1, cmap="viridis", s=9, zorder=2,
                    label=r"step 1 (colour: $\phi$)")
    draw_styled(ax, de2, v2["Ma"], v2["stable"], v2["inside"], color="k", lw=1.0,
                what="trims (step 2)")
    cb = fig.colorbar(sc, ax=ax)
    cb.set_label(r"$\phi$ on the schedule [-]")
    ax.set_xlabel(r"$\delta_e$ [deg]")
    ax.set_ylabel("Mach number [-]")
    ax.set_title(r"(b) Mach number as $\delta_e$ and $\phi$ vary along the schedule", loc="left")
    fig.suptitle(f"EBA: {gtxt}")
    figure_legend(fig)
    made.append(save_figure(fig, outdir / f"{pre}_gamma_mach.png"))

    # 3. loci of the trims with stability (step 2); theta = alpha + gamma_c on the
    # schedule, so it gets no panel of its own.
    fig, axes = new_figure(2, 2, figsize=(11.5, 8.6))
    panels = [("phi", r"$\phi = p_1(\delta_e)$ [-]", phi1), ("alpha", r"$\alpha$ [deg]",
                                                               s1.values("alpha")),
              ("Ma", "Mach number [-]", ma1)]
    for k, (ax, (key, lab, step1_vals)) in enumerate(zip(axes, panels)):
        ax.plot(de1, step1_vals, "-", color="tab:green", lw=5, alpha=0.3, zorder=1,
                label="step 1 (constrained continuation)")
        draw_styled(ax, de2, v2[key], v2["stable"], v2["inside"], what="trims (step 2)")
        _special(ax, pts, de2, v2[key])
        ax.set_xlabel(r"$\delta_e$ [deg]")
        ax.set_ylabel(lab)
        ax.set_title(f"({'abc'[k]})", loc="left")
    figure_legend(fig, axes=axes[:3], slot=axes[3], order=LEGEND_ORDER)
    fig.suptitle(f"EBA step 2: the trims on the schedule ({gtxt}), with their stability\n"
                 r"($\theta = \alpha + \gamma_c$ on the schedule: no separate panel)")
    made.append(save_figure(fig, outdir / f"{pre}_loci.png"))

    # 4. 3-D locus, with its shadows on the floor (delta_e-phi) and the back wall (delta_e-Ma)
    use_style()
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(8.0, 7.4), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    draw_styled(ax, de2, v2["phi"], v2["stable"], v2["inside"], zs=v2["Ma"], lw=2,
                what="trims (step 2)")
    phi_top = max(1.2, float(v2["phi"].max())) * 1.05
    ax.plot(de2, v2["phi"], np.zeros_like(de2), color="0.55", lw=0.9,
            label=r"shadow on the $\delta_e$-$\phi$ plane")
    ax.plot(de2, np.full_like(de2, phi_top), v2["Ma"], color="0.75", lw=0.9,
            label=r"shadow on the $\delta_e$-Ma plane")
    ax.plot([o.de_deg], [o.phi], [o.Ma], "*", color="tab:red", ms=11, ls="",
            label="optimal combination" + ("" if o.inside else " (outside the envelope)"))
    if oi is not None and not o.inside:
        ax.plot([oi.de_deg], [oi.phi], [oi.Ma], "s", color="tab:green", mfc="none", mew=1.8,
                ms=12, ls="", label="best combination inside the envelope")
    ax.plot([de0], [phi0], [p0.u[0, 0]], "o", color="k", mfc="white", ms=6, ls="",
            label="nominal trim" if res.gamma_c == 0 else "start")
    ax.set_xlabel(r"$\delta_e$ [deg]", labelpad=10)
    ax.set_ylabel(r"$\phi$ [-]", labelpad=14)
    ax.set_zlabel("Mach number [-]", labelpad=10)
    ax.set_ylim(0, phi_top)
    ax.set_zlim(0, None)
    ax.view_init(elev=24, azim=-125)
    ax.set_title(f"Locus of the trims for {gtxt} (EBA step 2)")
    figure_legend(fig)
    made.append(save_figure(fig, outdir / f"{pre}_locus3d.png"))
    return made
