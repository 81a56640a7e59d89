"""The model figures are written, are real PNGs at publication resolution, and show what
their captions claim (checked through the data they are drawn from)."""

import matplotlib.image
import numpy as np
import pytest

from abhv_auto.study.model_figures import (case1_stable_equilibrium, case2_hopf_equilibrium,
                                     make_model_figures)
from abhv_auto.vehicle.modal import modal
from abhv_auto.vehicle.simulate import simulate

EXPECTED = {"aero_data.png", "cm_total_vs_aero.png", "pole_zero_map.png",
            "open_loop_nominal.png", "settling_case1_stable.png", "hopf_case2_response.png"}


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    return out, make_model_figures(out)


def test_every_figure_is_written_as_png(figures):
    out, paths = figures
    assert {p.name for p in paths} == EXPECTED
    for p in paths:
        assert p.parent == out and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = matplotlib.image.imread(p)
        assert min(img.shape[:2]) >= 900  # >= 150 dpi at the figure sizes used
        assert img[..., :3].std() > 0.05  # not blank


def test_case1_settling_equilibrium_is_stable_near_mach_3():
    eq = case1_stable_equilibrium()
    assert modal(eq).stable
    assert 2.9 < eq.Ma < 3.3 and abs(eq.theta_deg) > 150


def test_case2_equilibrium_is_near_the_hopf_point():
    eq = case2_hopf_equilibrium()
    assert eq.de_deg == 12.5 and eq.phi == 0.8
    phugoid = [md for md in modal(eq).modes if md.name == "phugoid"]
    assert len(phugoid) == 2
    assert abs(phugoid[0].eigenvalue.real) < 1e-4 < abs(phugoid[0].eigenvalue.imag)
    # the response is aperiodic with theta drifting away (the paper's fig:3)
    sim = simulate(eq.state * 1.001, eq.de_deg, eq.phi, 300.0, limits=None,
                   t_eval=np.linspace(0, 300, 301))
    assert sim.status == "completed"
    assert abs(sim.theta_deg[-1] - eq.theta_deg) > 90.0
    assert np.max(np.abs(sim.alpha_deg - eq.alpha_deg)) > 10.0


def _sim_lines(ax):
    return [ln for ln in ax.lines if ln.get_label().startswith("simulation")]


@pytest.mark.parametrize("which, t_end", [("hopf", 500.0), ("open_loop", 15.0)])
def test_responses_are_drawn_whole_with_the_invalid_part_grey(tmp_path, which, t_end):
    """Issue 21 item 8: Figs 5b and 9 draw the whole response (the paper's Fig 9 is about the
    long aperiodic oscillation), grey where the state is outside the validity envelope; every
    sample drawn in colour is inside the envelope's alpha and Mach ranges (checked on the
    drawn data against the bounds of paper Table 1)."""
    import matplotlib.pyplot as plt
    from abhv_auto.study.figures import capture
    from abhv_auto.study.figures.style import OUTSIDE_COLOR
    from abhv_auto.study.model_figures import fig_hopf_response, fig_open_loop
    from abhv_auto.vehicle.envelope import envelope
    env = envelope()
    with capture() as figs:
        (fig_hopf_response if which == "hopf" else fig_open_loop)(tmp_path)
    (_, fig), = figs
    try:
        ma_ax, alpha_ax = fig.axes[0], fig.axes[1]
        t_max = max(np.nanmax(ln.get_xdata()) for ln in _sim_lines(alpha_ax))
        assert t_max == pytest.approx(t_end)
        grey = [ln for ln in _sim_lines(alpha_ax) if "outside" in ln.get_label()]
        assert grey and all(matplotlib.colors.same_color(ln.get_color(), OUTSIDE_COLOR) for ln in grey)
        alpha_all = np.concatenate([ln.get_ydata() for ln in _sim_lines(alpha_ax)])
        assert np.ptp(alpha_all) > 100.0      # the large excursions are drawn, not cut
        for ax, (lo, hi) in ((alpha_ax, (-10.0, 10.0)), (ma_ax, env.mach)):
            for ln in _sim_lines(ax):
                if "outside" not in ln.get_label():
                    y = np.asarray(ln.get_ydata())
                    assert np.all((y >= lo - 1e-9) & (y <= hi + 1e-9)), ln.get_label()
    finally:
        plt.close(fig)
