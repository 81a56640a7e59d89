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
