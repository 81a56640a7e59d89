"""The model figures of the paper's Section III (and the simulations of Section V).

Each ``fig_*`` function computes what it shows (trim, modal analysis, simulation of the
generated model), writes one PNG into ``outdir`` and returns its path;
`make_model_figures` writes them all.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import List, Optional, Sequence, Tuple, Union

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from ..vehicle.modal import Modal, modal  # noqa: E402
from ..vehicle.model import VALIDITY, Parameters, aero_coefficients, pitching_moment_coefficients  # noqa: E402
from ..vehicle.model import thrust as thrust_fn  # noqa: E402
from ..vehicle.simulate import Simulation, simulate  # noqa: E402
from ..vehicle.trim import Trim, trim  # noqa: E402
from ..vehicle.envelope import ENVELOPE_NOTE, envelope  # noqa: E402
from .figures import figure_legend, mark, new_figure, place_inset, save_figure  # noqa: E402
from .figures.style import OUTSIDE_COLOR  # noqa: E402

__all__ = ["make_model_figures", "fig_aero_data", "fig_cm_total_vs_aero", "fig_pole_zero",
           "fig_open_loop", "fig_settling", "fig_hopf_response", "case1_stable_equilibrium",
           "case2_hopf_equilibrium"]

DPI = 200
_DEG = math.pi / 180.0
PathLike = Union[str, Path]

#: Guess for the stable Case 1 branch near Mach 3 (inverted, large |theta|) at phi = 0.268.
CASE1_STABLE_GUESS = (3.1, math.radians(-17.0), math.radians(174.0), 0.0)


def _save(fig, outdir: PathLike, name: str) -> Path:
    """Save in the current figure format (figures/style.py) under `name` (suffix replaced)."""
    return save_figure(fig, Path(outdir) / name)


def case1_stable_equilibrium(params: Optional[Parameters] = None) -> Trim:
    """The stable equilibrium of the Case 1 diagram at the nominal elevator and phi = 0.268."""
    nominal = trim(phi=0.268, gamma=0.0, params=params)
    return trim(de=nominal.de_deg, phi=nominal.phi, guess=CASE1_STABLE_GUESS,
                check_validity=False, params=params, equations=nominal.equations)


def case2_hopf_equilibrium(params: Optional[Parameters] = None, phi: float = 0.8,
                           de_deg: float = 12.5) -> Trim:
    """The Case 2 equilibrium (delta_e = 12.5 deg) near the Hopf point at phi ~ 0.8."""
    return trim(de=de_deg, phi=phi, params=params, check_validity=False)


# ---------------------------------------------------------------------------
# aerodynamic data

def fig_aero_data(outdir: PathLike, params: Optional[Parameters] = None,
                  de_settings_deg: Sequence[float] = (-15.0, 0.0, 15.0),
                  thrust_alphas_deg: Sequence[float] = (-5.0, 0.0, 5.0)) -> Path:
    """C_L, C_D, C_M vs alpha at three elevator settings; thrust vs phi (paper Fig. aerodata)."""
    p = Parameters.default() if params is None else params
    a_rng = VALIDITY["alpha_deg"]
    alpha_deg = np.linspace(a_rng.lo, a_rng.hi, 201)
    alpha = alpha_deg * _DEG
    fig, axes = new_figure(2, 2, figsize=(10, 8.6), flat=False)
    titles = [r"(a) lift coefficient $C_L$", r"(b) drag coefficient $C_D$ ($\pm\delta_e$ coincide)",
              r"(c) pitching-moment coefficient $C_M = C_{M,\alpha} + c_e\,\delta_e$"]
    ylabels = [r"$C_L$ [-]", r"$C_D$ [-]", r"$C_M$ [-]"]
    styles = ("-", "--", "-.", ":")
    # markers at staggered samples: C_D is nearly even in delta_e, so the -15 and +15 deg
    # curves coincide; the markers of both stay visible on the one line
    markers = ("o", "s", "^", "v")
    for k, de_deg in enumerate(de_settings_deg):
        cl, cd, cm = aero_coefficients(alpha, de_deg * _DEG, p)
        cm = cm + p.c_e * de_deg * _DEG
        # distinct dashes: C_D is nearly even in delta_e, so +-de curves overlap
        for ax, y in zip(axes.flat[:3], (cl, cd, cm)):
            ax.plot(alpha_deg, y, lw=1.8, ls=styles[k % len(styles)], zorder=3 + k,
                    marker=markers[k % len(markers)], ms=6, mfc="none", mew=1.3,
                    markevery=(10 + 10 * k, 30), label=rf"$\delta_e$ = {de_deg:g} deg")
    for ax, title, yl in zip(axes.flat[:3], titles, ylabels):
        ax.set_xlabel(r"angle of attack $\alpha$ [deg]")
        ax.set_ylabel(yl)
        ax.set_title(title, fontsize=10)
    ax = axes[1, 1]
    ph = VALIDITY["phi"]
    phi = np.linspace(ph.lo, ph.hi, 201)
    for k, a_deg in enumerate(thrust_alphas_deg):   # colours of their own: not delta_e's
        ax.plot(phi, thrust_fn(a_deg * _DEG, phi, p), lw=1.8, color=f"C{3 + k}",
                label=rf"$\alpha$ = {a_deg:g} deg")
    ax.set_xlabel(r"fuel-equivalence ratio $\phi$ [-]")
    ax.set_ylabel("thrust T [lbf/ft]")
    ax.set_title(r"(d) scramjet thrust (per unit width)", fontsize=10)
    fig.suptitle("ABHV aerodynamic and propulsive data (Parker et al. 2007 curve fits)\nover "
                 "the ranges of the " + ENVELOPE_NOTE)
    figure_legend(fig)
    return _save(fig, outdir, "aero_data.png")


def fig_cm_total_vs_aero(outdir: PathLike, params: Optional[Parameters] = None,
                         phis: Sequence[float] = (0.1, 0.268, 0.5, 0.8, 1.2),
                         tr: Optional[Trim] = None) -> Path:
    """C_M,total (thrust moment included) vs C_M,aero over alpha at several phi, qbar at trim."""
    tr = trim(phi=0.268, gamma=0.0, params=params) if tr is None else tr
    p = tr.params
    a_rng = VALIDITY["alpha_deg"]
    alpha_deg = np.linspace(a_rng.lo, a_rng.hi, 201)
    alpha = alpha_deg * _DEG
    fig, (ax,) = new_figure(figsize=(7.5, 6.2))
    cm_aero = None
    cmap = plt.get_cmap("viridis")
    for i, phi in enumerate(phis):
        cm_total, cm_aero = pitching_moment_coefficients(alpha, tr.de_rad, phi, p, Ma=tr.Ma)
        ax.plot(alpha_deg, cm_total, lw=1.8, color=cmap(0.85 * i / max(len(phis) - 1, 1)),
                marker="o", ms=4.5, markevery=(8 * i, 40), zorder=3,
                label=rf"$C_{{M,total}}$, $\phi$ = {phi:g}")
    # thin and dashed over the C_M,total curves (the smallest phi lies close to it): both show
    ax.plot(alpha_deg, cm_aero, "k--", lw=1.0, zorder=4, label=r"$C_{M,aero}$ (no thrust moment)")
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.plot([tr.alpha_deg], [0.0], "ro", ms=6, zorder=5, label=rf"level trim ($\phi$ = {tr.phi:g}): $C_{{M,total}}$ = 0")
    ax.set_xlabel(r"angle of attack $\alpha$ [deg]")
    ax.set_ylabel(r"pitching-moment coefficient [-]")
    ax.set_title(rf"Total vs aerodynamic pitching moment ($\delta_e$ = {tr.de_deg:.3f} deg, "
                 rf"$\bar q$ = {tr.qbar:.0f} lbf/ft$^2$ at Ma {tr.Ma:.2f})", fontsize=10)
    figure_legend(fig)
    return _save(fig, outdir, "cm_total_vs_aero.png")


# ---------------------------------------------------------------------------
# modal analysis

def fig_pole_zero(outdir: PathLike, m: Optional[Modal] = None,
                  params: Optional[Parameters] = None) -> Path:
    """Poles and transmission zeros (inputs phi, delta_e; outputs V, gamma) at the level trim."""
    m = modal(trim(phi=0.268, gamma=0.0, params=params)) if m is None else m
    poles = m.eigenvalues
    zeros = np.asarray(m.zeros, dtype=complex)
    fig, (ax,) = new_figure(figsize=(7.8, 6.4))

    def draw(a, legend: bool) -> None:
        a.plot(poles.real, poles.imag, "x", color="tab:red", ms=10, mew=2, ls="",
               label="poles" if legend else "_nolegend_")
        a.plot(zeros.real, zeros.imag, "o", mfc="none", color="tab:blue", ms=10, mew=2, ls="",
               label="transmission zeros" if legend else "_nolegend_")
        a.axhline(0, color="0.3", lw=0.8)
        a.axvline(0, color="0.3", lw=0.8)

    draw(ax, True)
    for md in m.modes:
        lam = md.eigenvalue
        if lam.imag >= 0 and abs(lam) > 0.05:
            mark(ax, lam.real, lam.imag, f"{lam.real:+.4f} 1/s\n({md.name})", color="k",
                 marker="", ms=0)
    for z in zeros:
        mark(ax, z.real, z.imag, f"zero {z.real:+.3f} 1/s", color="tab:blue", marker="", ms=0)
    span = max(np.max(np.abs(poles.real)), np.max(np.abs(zeros.real)) if zeros.size else 0)
    ax.set_xlim(-1.25 * span, 1.25 * span)
    ax.set_ylim(-0.6, 0.6)
    ax.set_xlabel(r"real part [1/s]")
    ax.set_ylabel(r"imaginary part [rad/s]")
    ax.set_title(f"Pole / transmission-zero map at the level trim (Ma {m.trim.Ma:.2f}, "
                 f"$\\phi$ = {m.trim.phi:g})\ninputs ($\\phi$, $\\delta_e$), outputs (V, $\\gamma$)",
                 fontsize=10)
    phugoid = [md for md in m.modes if md.name == "phugoid"]
    if phugoid:  # the phugoid pair sits at |lambda| ~ 0.006: zoom on it
        ins = place_inset(ax, 0.34, 0.30)
        draw(ins, False)
        r = 1.6 * max(abs(md.eigenvalue) for md in phugoid)
        ins.set_xlim(-r, r)
        ins.set_ylim(-r, r)
        ins.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))
        ins.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))
        lam = phugoid[0].eigenvalue
        mark(ins, lam.real, abs(lam.imag), f"phugoid {lam.real:.4f} $\\pm$ {abs(lam.imag):.5f}i",
             color="k", marker="", ms=0, fontsize=7)
    figure_legend(fig)
    return _save(fig, outdir, "pole_zero_map.png")


# ---------------------------------------------------------------------------
# time simulations

def _exit_text(sim: Simulation) -> str:
    """Where the run left the validity envelope, in words (for titles)."""
    ex = sim.envelope_exit
    if ex is None:
        return "stays inside the " + ENVELOPE_NOTE
    what = ", ".join({"alpha": "alpha", "qbar": "qbar (Mach)", "de": "delta_e",
                      "phi": "phi"}.get(v, v) for v in ex["violations"])
    if ex["at_start"]:
        return f"starts outside the {ENVELOPE_NOTE} ({what})"
    return f"leaves the {ENVELOPE_NOTE} at t = {ex['t']:.3g} s ({what})"


def draw_by_envelope(ax, x, y, inside, *, color="tab:blue", label="simulation", **kw):
    """y(x) in `color` where `inside` (per sample: inside the validity envelope), grey where
    not; a grey part takes in the samples on either side of it, so the curve has no gaps
    and every sample drawn in colour is inside."""
    inside = np.asarray(inside, bool)
    n = len(x)
    a = 0
    for k in range(1, n + 1):
        if k == n or inside[k] != inside[a]:
            ok = bool(inside[a])
            seg = slice(a, k) if ok else slice(max(a - 1, 0), min(k + 1, n))
            ax.plot(x[seg], y[seg], color=color if ok else OUTSIDE_COLOR,
                    label=label + ("" if ok else ", outside the validity envelope"),
                    zorder=3 if ok else 2, **kw)
            a = k


def _time_histories(sim: Simulation, title: str, reference: Optional[Trim] = None,
                    axes=None, fig=None):
    """Ma, alpha, theta, Q against time on a 2 x 2 grid, grey where the state is outside the
    validity envelope, with the envelope bounds of Ma and alpha; returns (fig, axes).
    theta is drawn as integrated (continuous: a tumbling vehicle's theta keeps growing)."""
    if axes is None:
        fig, axes = new_figure(2, 2, figsize=(10, 7.6), sharex=True)
    env = envelope(sim.params)
    inside = sim.inside
    series = [(sim.Ma, "Mach number Ma [-]", None if reference is None else reference.Ma),
              (sim.alpha_deg, r"angle of attack $\alpha$ [deg]",
               None if reference is None else reference.alpha_deg),
              (sim.theta_deg, r"pitch angle $\theta$ [deg]",
               None if reference is None else reference.theta_deg),
              (sim.Q_deg, r"pitch rate $Q$ [deg/s]", None if reference is None else 0.0)]
    for k, (ax, (y, lab, ref)) in enumerate(zip(axes, series)):
        draw_by_envelope(ax, sim.t, y, inside, lw=1.3)
        if ref is not None:
            ax.axhline(ref, color="tab:green", ls="--", lw=1.0, label="equilibrium", zorder=1)
        ax.set_ylabel(lab)
    a = env.ranges["alpha_deg"]
    for ax, (lo, hi) in ((axes[0], env.mach), (axes[1], (a.lo, a.hi))):
        y0, y1 = ax.get_ylim()
        for b in (lo, hi):
            if y0 - 0.05 * (y1 - y0) <= b <= y1 + 0.05 * (y1 - y0):
                ax.axhline(b, color="tab:red", ls=":", lw=1.2, zorder=1,
                           label="bound of the " + ENVELOPE_NOTE)
    ex = sim.envelope_exit
    if ex is not None and not ex["at_start"]:
        for ax in axes:
            ax.axvline(ex["t"], color="tab:red", lw=0.9, ls="--", zorder=1,
                       label="the state first leaves the envelope")
    for ax in axes[-2:]:
        ax.set_xlabel("time t [s]")
    if title:
        fig.suptitle(title, fontsize=11)
    return fig, axes


def fig_open_loop(outdir: PathLike, params: Optional[Parameters] = None,
                  dalpha_deg: float = 0.1, t_end: float = 15.0) -> Path:
    """Open loop from the nominal level trim with alpha nudged: divergent.  The whole run is
    drawn, grey from where it leaves the validity envelope (there the curve fits are
    extrapolated: the shape of the departure, not its numbers)."""
    tr = trim(phi=0.268, gamma=0.0, params=params)
    x0 = tr.state + np.array([0.0, dalpha_deg * _DEG, 0.0, 0.0])
    sim = simulate(x0, tr.de_deg, tr.phi, t_end, t_eval=np.linspace(0.0, t_end, 1501),
                   limits=None, equations=tr.equations)
    fig, axes = _time_histories(
        sim, f"Open loop from the nominal level trim, $\\Delta\\alpha_0$ = {dalpha_deg:g} deg: "
             f"{_exit_text(sim)}", tr)
    figure_legend(fig)
    return _save(fig, outdir, "open_loop_nominal.png")


def fig_settling(outdir: PathLike, params: Optional[Parameters] = None,
                 perturbation: float = 0.01, t_end: float = 1000.0) -> Path:
    """From a 1 % perturbation the state settles onto the stable Case 1 equilibrium (which
    lies outside the validity envelope: simulated without limits, and the title says so)."""
    eq = case1_stable_equilibrium(params)
    m = modal(eq)
    sim = simulate(eq.state * (1.0 + perturbation), eq.de_deg, eq.phi, t_end,
                   t_eval=np.linspace(0.0, t_end, 4001), limits=None, equations=eq.equations)
    lam = ", ".join(f"{e.real:.4f}{e.imag:+.4f}i" for e in m.eigenvalues if e.imag >= 0)
    fig, axes = _time_histories(
        sim, f"Settling onto the stable Case 1 equilibrium (Ma {eq.Ma:.3f}, $\\alpha$ = "
             f"{eq.alpha_deg:.2f} deg: outside the validity envelope, grey)\nfrom a "
             f"{100 * perturbation:g} % perturbation; eigenvalues {lam}", eq)
    figure_legend(fig)
    return _save(fig, outdir, "settling_case1_stable.png")


def fig_hopf_response(outdir: PathLike, params: Optional[Parameters] = None,
                      perturbation: float = 1e-3, t_end: float = 500.0) -> Path:
    """Near the Case 2 Hopf point (phi ~ 0.8, delta_e = 12.5 deg): the whole aperiodic
    response the paper's figure is about (erratic oscillations, theta diverging), grey
    where the state is outside the validity envelope -- the equilibrium itself lies above
    its Mach range (qbar > 2000 psf), and alpha leaves -10..10 deg after ~4.9 s, so the
    curve fits are extrapolated over most of the run: its shape, not its numbers."""
    eq = case2_hopf_equilibrium(params)
    m = modal(eq)
    x0 = eq.state * (1.0 + perturbation)
    sim = simulate(x0, eq.de_deg, eq.phi, t_end, t_eval=np.linspace(0.0, t_end, 50001),
                   limits=None, equations=eq.equations)
    fig = matplotlib.pyplot.figure(figsize=(13, 7.4), layout="constrained")
    grid = fig.add_gridspec(2, 3)
    axes = [fig.add_subplot(grid[i, j]) for i in range(2) for j in range(2)]
    for ax in axes[:2]:
        ax.sharex(axes[2])
        ax.tick_params(labelbottom=False)
    _time_histories(sim, "", eq, axes=axes, fig=fig)
    ph = fig.add_subplot(grid[:, 2])
    draw_by_envelope(ph, sim.alpha_deg, sim.Q_deg, sim.inside, color="tab:purple",
                     label="trajectory", lw=0.6)
    ph.plot([eq.alpha_deg], [0.0], "go", ms=6, ls="", label="equilibrium (start)", zorder=5)
    ph.plot([sim.alpha_deg[-1]], [sim.Q_deg[-1]], "x", color="tab:red", ms=8, mew=2, ls="",
            label=f"end of the run (t = {sim.t[-1]:.0f} s)", zorder=5)
    ph.set_xlabel(r"angle of attack $\alpha$ [deg]")
    ph.set_ylabel(r"pitch rate $Q$ [deg/s]")
    ph.set_title(r"phase portrait ($\alpha$, Q)", fontsize=10)
    phug = [md for md in m.modes if md.name == "phugoid"]
    lam = f"{phug[0].eigenvalue.real:+.2e}{phug[0].eigenvalue.imag:+.5f}i" if phug else ""
    fig.suptitle(f"Response near the Case 2 Hopf point ($\\delta_e$ = {eq.de_deg:g} deg, "
                 f"$\\phi$ = {eq.phi:g}, Ma {eq.Ma:.2f}), {perturbation:g} relative perturbation, "
                 f"phugoid {lam}\ngrey: outside the {ENVELOPE_NOTE}, the equilibrium too "
                 f"(Ma > {envelope(eq.params).mach[1]:.2f}, qbar > 2000 psf)",
                 fontsize=10)
    figure_legend(fig)
    return _save(fig, outdir, "hopf_case2_response.png")


def make_model_figures(outdir: PathLike, params: Optional[Parameters] = None) -> List[Path]:
    """Write every model figure (current format, figures/style.py) into ``outdir``; return
    their paths."""
    tr = trim(phi=0.268, gamma=0.0, params=params)
    return [
        fig_aero_data(outdir, tr.params),
        fig_cm_total_vs_aero(outdir, tr=tr),
        fig_pole_zero(outdir, modal(tr)),
        fig_open_loop(outdir, tr.params),
        fig_settling(outdir, tr.params),
        fig_hopf_response(outdir, tr.params),
    ]
