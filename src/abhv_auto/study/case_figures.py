"""The figures of Cases 1-3 (paper Figs. 6, 7a, 8, 10, 11) and of the Case 2 periodic
branch, from the Results of study/cases.py."""
from __future__ import annotations

import math
from pathlib import Path
from typing import List

import numpy as np

from ..vehicle.envelope import ENVELOPE_NOTE, envelope
from .figures import figure_legend, mark, new_figure, save_figure
from .figures.style import break_jumps, spans_decade, wrap_deg
from .plotting import LEGEND_ORDER, LPC, SPECIAL, diagram_figure, plot_branch, values

DEG = 180.0 / math.pi
STATES = ["alpha", "Ma", "theta", "Q"]


def _sections(results: dict, names) -> list:
    secs = []
    for n in names:
        if n in results:
            secs.extend(results[n].sections)
    return secs


def _level_flight_marks(res) -> list:
    """The labelled point of a run where gamma = 0 (a UZ of the constants file)."""
    out = []
    for p in res.labelled:
        if p.type_name == "UZ" and abs(p.par[3]) < 1e-6:
            out.append((p, r"$\gamma$ = 0",
                        rf"level flight ($\gamma$ = 0, $\phi$ = {p.par[1]:.4f})", "*", "k"))
    return out


def case_figures(case: str, results: dict, outdir: Path) -> List[Path]:
    outdir = Path(outdir)
    start = results["case1a"].points[0] if "case1a" in results else None
    made = []
    if case == "1":
        secs = _sections(results, ["case1a", "case1b"])
        fold = [p for s in secs for p in s if p.type_name == "LP"]
        zoom = None
        if fold:   # magnify the fold and the Hopf points beside it
            x0 = fold[0].par[0]
            zoom = {"alpha": (x0 - 0.05, x0 + 0.25), "Ma": (x0 - 0.05, x0 + 0.25)}
        made.append(diagram_figure(secs, "de", STATES, outdir / "case1_states.png",
                                   start=start, zoom=zoom,
                                   title=r"Case 1: equilibria in $\delta_e$ at $\phi$ = 0.268"))
        made.append(diagram_figure(secs, "de", ["gamma"], outdir / "case1_gamma.png",
                                   start=start, zoom={"gamma": zoom["alpha"]} if zoom else None,
                                   title=r"Case 1: flight-path angle, $\phi$ = 0.268"))
    elif case == "3":
        secs = _sections(results, ["case3a", "case3b", "case3c", "case3d"])
        st3 = results["case3a"].points[0] if "case3a" in results else None
        marks = _level_flight_marks(results["case3a"]) if "case3a" in results else []
        if "case3c" in results:   # the second branch of the pair (paper Fig 11): its start
            p2 = results["case3c"].points[0]
            marks.append((p2, None, rf"start of the second branch: Case 1 trim at $\delta_e$ = "
                                    rf"{p2.par[0]:.2f} deg, $\alpha$ = {p2.u[0][1] * DEG:.1f} deg",
                          "o", "0.3"))
        lab = (rf"start: Case 1 trim at $\delta_e$ = {st3.par[0]:.2f} deg" if st3 is not None
               else "start")
        made.append(diagram_figure(secs, "phi", STATES, outdir / "case3_states.png", start=st3,
                                   start_label=lab, marks=marks,
                                   title=r"Case 3: equilibria in $\phi$ at $\delta_e$ = 8.79 deg"))
        made.append(diagram_figure(secs, "phi", ["gamma"], outdir / "case3_gamma.png",
                                   start=st3, start_label=lab, marks=marks,
                                   title=r"Case 3: flight-path angle, $\delta_e$ = 8.79 deg"))
    elif case == "2":
        secs = _sections(results, ["case2a", "case2b", "case2po"])
        st2 = results["case2a"].points[0] if "case2a" in results else None
        made.append(diagram_figure(secs, "phi", STATES, outdir / "case2_states.png", start=st2,
                                   title=r"Case 2: equilibria and periodic orbits in $\phi$ at "
                                         r"$\delta_e$ = 12.5 deg"))
        made.append(diagram_figure(secs, "phi", ["gamma"], outdir / "case2_gamma.png",
                                   start=st2,
                                   title=r"Case 2: flight-path angle, $\delta_e$ = 12.5 deg"))
        if "case2po" in results:
            hopf = [p for p in results.get("case2a").labelled if p.type_name == "HB"] \
                if "case2a" in results else []
            made.extend(periodic_figures(results["case2po"], outdir, hopf[:1]))
    return made


# ---------------------------------------------------------------------------
# the periodic branch of Case 2

def periodic_figures(res, outdir: Path, hopf=()) -> List[Path]:
    """Period along the branch (with the Hopf point it starts from); phase plots and time
    histories of a few orbits of clearly different size."""
    made: List[Path] = []
    pts = [p for p in res.points if p.ips == 2]
    if not pts:
        return made
    outdir = Path(outdir)
    fig, (ax,) = new_figure(figsize=(7.0, 4.8))
    for sec in res.sections:
        plot_branch(ax, sec, "phi", "period")
    for p in hopf:
        m, c, text, leg = SPECIAL["HB"]
        mark(ax, p.par[1], p.par[10], text, color=c, marker=m, label=leg + r" (2$\pi/\omega$)")
    if spans_decade([p.par[10] for p in pts]):
        ax.set_yscale("log")
    ax.set_xlabel(r"$\phi$ [-]")
    ax.set_ylabel("period [s]")
    ax.set_title(r"Case 2: period of the periodic orbits from the Hopf point, $\delta_e$ = 12.5 deg")
    figure_legend(fig, order=LEGEND_ORDER)
    made.append(save_figure(fig, outdir / "case2_period.png"))

    chosen = pick_orbits(pts)
    env = envelope()
    styles = ["-", "--", "-.", ":", (0, (5, 1, 1, 1))]
    labels = []
    for p in chosen:
        lab = rf"$\phi$ = {p.par[1]:.4f}, T = {p.par[10]:.1f} s"
        if not env.point_inside(p):
            lab += " (leaves the envelope)"
        labels.append(lab)

    fig, axes = new_figure(1, 2, figsize=(11.5, 5.0))
    m0, m1 = env.mach
    a = env.ranges["alpha_deg"]
    axes[0].fill_between([m0, m1], a.lo, a.hi, color="tab:green", alpha=0.10, lw=0,
                         label=ENVELOPE_NOTE, zorder=0)
    # the largest orbit first, the smaller ones drawn over it: each stays visible
    for k, (p, lab) in reversed(list(enumerate(zip(chosen, labels)))):
        kw = dict(color=f"C{k}", ls=styles[k % len(styles)], lw=1.5, label=lab,
                  zorder=10 - k)
        axes[0].plot(p.u[:, 0], p.u[:, 1] * DEG, **kw)
        axes[1].plot(*break_jumps(wrap_deg(p.u[:, 2] * DEG), p.u[:, 3] * DEG), **kw)
    axes[0].set_xlabel("Mach number [-]")
    axes[0].set_ylabel(r"$\alpha$ [deg]")
    axes[1].set_xlabel(r"$\theta$ [deg]")
    axes[1].set_ylabel(r"$Q$ [deg/s]")
    axes[0].set_title("(a) Mach number and angle of attack", loc="left")
    axes[1].set_title("(b) pitch angle and pitch rate", loc="left")
    fig.suptitle(r"Case 2: periodic orbits (unstable), $\delta_e$ = 12.5 deg")
    figure_legend(fig, order=[ENVELOPE_NOTE] + labels)
    made.append(save_figure(fig, outdir / "case2_phase.png"))

    fig, axes = new_figure(4, 1, figsize=(8.5, 10.0), sharex=True)
    names = [("Mach number [-]", 0, 1.0), (r"$\alpha$ [deg]", 1, DEG), (r"$\theta$ [deg]", 2, DEG),
             (r"$Q$ [deg/s]", 3, DEG)]
    for k, (p, lab) in reversed(list(enumerate(zip(chosen, labels)))):
        tt = p.t * p.par[10]
        for ax, (nm, i, sc) in zip(axes, names):
            y = p.u[:, i] * sc
            if i == 2:
                tt_, y = break_jumps(tt, wrap_deg(y))
            else:
                tt_ = tt
            ax.plot(tt_, y, color=f"C{k}", ls=styles[k % len(styles)], lw=1.4, label=lab,
                    zorder=10 - k)
    for lo, hi, ax in ((m0, m1, axes[0]), (a.lo, a.hi, axes[1])):
        for b in (lo, hi):
            ax.axhline(b, color="tab:green", ls=(0, (1, 2)), lw=1.0,
                       label="bounds of the " + ENVELOPE_NOTE)
    for ax, (nm, _, _) in zip(axes, names):
        ax.set_ylabel(nm)
    axes[-1].set_xlabel("time over one period t [s]")
    fig.suptitle(r"Case 2: time histories of the periodic orbits over one period, "
                 r"$\delta_e$ = 12.5 deg")
    figure_legend(fig, order=labels)
    made.append(save_figure(fig, outdir / "case2_orbits_time.png"))
    return made


def pick_orbits(pts, fractions=(0.04, 0.2, 0.55, 1.0)) -> list:
    """Orbits whose Mach-number amplitude is the given fractions of the largest on the
    branch (the first point reaching each), so every one of them is visible and no two
    coincide."""
    amp = np.array([p.umax[0] - p.umin[0] for p in pts])
    out = []
    for f in fractions:
        k = int(np.argmax(amp >= f * amp.max() * (1 - 1e-9)))
        if pts[k] not in out:
            out.append(pts[k])
    return out
