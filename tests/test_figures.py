"""The layout of every figure `make run-cases` makes, checked on the rendered figures (Agg
window extents, study/figures/layout.py), a deliberately broken figure that the checks must
catch rule by rule, the validity envelope against its definition (paper Table 1), the
figure list and the vector output."""
from __future__ import annotations

import contextlib
import io
import math
import shutil
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from abhv_auto.study.figures import (capture, check_layout, figure_legend, mark,  # noqa: E402
                                     new_figure, output_format, place_inset, save_figure)
from abhv_auto.vehicle.envelope import envelope  # noqa: E402
from abhv_auto.vehicle.model import Parameters  # noqa: E402

EXPECTED = {"case1_states", "case1_gamma", "case3_states", "case3_gamma", "case2_states",
            "case2_gamma", "case2_period", "case2_phase", "case2_orbits_time", "case4_schedule",
            "case4_gamma_mach", "case4_loci", "case4_locus3d", "aero_data", "cm_total_vs_aero",
            "pole_zero_map", "open_loop_nominal", "settling_case1_stable",
            "hopf_case2_response"}


@pytest.fixture(scope="session")
def all_figures(tmp_path_factory):
    """Every figure of run_cases, built once, kept open (capture) for the layout checks."""
    from abhv_auto.study.cases import run_cases
    out = tmp_path_factory.mktemp("cases")
    with capture() as figs, contextlib.redirect_stdout(io.StringIO()):
        results = run_cases(out)
    yield out, results, figs
    for _, fig in figs:
        plt.close(fig)


def test_every_figure_is_made_and_listed(all_figures):
    out, _, figs = all_figures
    assert {p.stem for p, _ in figs} == EXPECTED
    listing = (out / "figures.md").read_text()
    for stem in EXPECTED:
        assert f"`{stem}.png`" in listing
    for num in range(1, 15):   # the paper's figures 1..14, each with a row
        assert f"\n| {num} " in listing or f"\n| {num} (" in listing


def test_layout_rules_hold_on_every_figure(all_figures):
    _, _, figs = all_figures
    problems = {p.name: check_layout(fig) for p, fig in figs}
    bad = {k: v for k, v in problems.items() if v}
    assert not bad, "\n".join(f"{k}: {'; '.join(v[:5])}" for k, v in bad.items())


def test_summary_flags_points_outside_the_envelope(all_figures):
    out, results, _ = all_figures
    rows = {}
    for line in (out / "summary.txt").read_text().splitlines()[3:]:
        if not line.strip():
            break          # the table ends; the Case 5 findings follow
        f = line.split()
        rows[(f[0], int(f[4]))] = f[-1]
    assert rows[("case1a", 1)] == "yes"                     # nominal trim, qbar = 1998 psf
    assert rows[("case1a", 8)] == "no:alpha,qbar"           # stable branch, alpha -17 deg
    assert rows[("case2a", 10)] == "no:qbar"                # the Hopf point at Ma 7.68
    assert rows[("case1b", 3)] == "no:de"                   # delta_e = 25 deg
    col = results["case1a"].column("inside")
    assert col[0] == 1.0 and col[-1] == 0.0


def test_envelope_is_paper_table_1():
    p = Parameters.default()
    env = envelope(p)
    # qbar = rho (v Ma)^2 / 2  ->  Ma = sqrt(2 qbar / rho) / v
    for q, m in zip((500.0, 2000.0), env.mach):
        assert 0.5 * p.rho * (m * p.v) ** 2 == pytest.approx(q, rel=1e-12)
    assert env.mach[0] == pytest.approx(3.42213, abs=1e-4)
    assert env.violations(de_deg=12.5, phi=0.268, alpha_deg=1.6, Ma=6.84) == []
    assert env.violations(de_deg=15.01, phi=0.268, alpha_deg=1.6, Ma=6.84) == ["de"]
    assert env.violations(de_deg=0, phi=0.05, alpha_deg=-10.5, Ma=3.0) == ["phi", "alpha",
                                                                            "qbar"]
    assert 25.0 <= env.altitude_km <= 40.0


def test_simulation_records_when_it_leaves_the_envelope():
    from abhv_auto.vehicle.simulate import simulate
    from abhv_auto.vehicle.trim import trim
    tr = trim(phi=0.268, gamma=0.0)
    x0 = tr.state + np.array([0.0, math.radians(0.1), 0.0, 0.0])
    free = simulate(x0, tr.de_deg, tr.phi, 6.0, t_eval=np.linspace(0, 6, 3001), limits=None,
                    equations=tr.equations)
    stopped = simulate(x0, tr.de_deg, tr.phi, 6.0, equations=tr.equations)
    ex = free.envelope_exit
    assert ex is not None and not ex["at_start"] and ex["violations"] == ["alpha"]
    # the unlimited run marks the moment the limited run stops at (alpha = 10 deg)
    assert ex["t"] == pytest.approx(stopped.t[-1], abs=3e-3)
    assert free.inside[0] and not free.inside[-1]


# ---------------------------------------------------------------------------
# the checks fail on broken figures, one rule at a time

def _clean():
    fig, (ax,) = new_figure(figsize=(6, 4))
    x = np.linspace(0, 10, 200)
    ax.plot(x, np.sin(x), label="sine")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("amplitude [-]")
    return fig, ax, x


def _problems(fig):
    from abhv_auto.study.figures.placement import finalize
    finalize(fig)
    out = check_layout(fig)
    plt.close(fig)
    return out


def test_a_clean_figure_passes():
    fig, ax, x = _clean()
    for k in range(6):   # crowded labels: the placer keeps them apart
        mark(ax, 5.0 + 0.05 * k, math.sin(5.0), "LP", color="tab:red", marker="s")
    figure_legend(fig)
    assert _problems(fig) == []


@pytest.mark.parametrize("breakage, words", [
    ("overlap", "overlap"), ("outside", "beyond the figure"), ("proxy", "names nothing drawn"),
    ("unit", "no label with a unit"), ("constant", "is constant"), ("inset", "inset covers"),
    ("legend_over_text", "legend covers")])
def test_each_broken_rule_is_caught(breakage, words):
    fig, ax, x = _clean()
    if breakage == "overlap":
        ax.text(5, 0, "label one", fontsize=12)
        ax.text(5.1, 0.02, "label two", fontsize=12)
    elif breakage == "outside":
        fig.text(0.95, 0.5, "a long note that runs off the edge")
    elif breakage == "proxy":
        from matplotlib.lines import Line2D
        ax.legend(handles=[Line2D([], [], color="k", label="stable equilibria")])
    elif breakage == "unit":
        ax.set_ylabel("amplitude")
    elif breakage == "constant":
        ax.lines[0].set_ydata(np.zeros_like(x))
    elif breakage == "inset":
        ins = ax.inset_axes([0.3, 0.3, 0.4, 0.4])
        ins.set_label("inset")
    elif breakage == "legend_over_text":
        ax.text(0.3, -1.0, "note inside", fontsize=10)
        ax.legend(loc="lower left")
    problems = _problems(fig)
    assert any(words in p for p in problems), problems


def test_placed_inset_avoids_the_data():
    fig, ax, x = _clean()
    ins = place_inset(ax, 0.3, 0.25)
    ins.plot([0, 1], [0, 1])
    assert _problems(fig) == []


# ---------------------------------------------------------------------------
# vector output

@pytest.mark.parametrize("fmt", ["pdf", "svg"])
def test_vector_output(tmp_path, fmt):
    fig, ax, x = _clean()
    figure_legend(fig)
    with output_format(fmt):
        path = save_figure(fig, tmp_path / "f.png")
    assert path.suffix == "." + fmt
    head = path.read_bytes()[:200]
    assert head.startswith(b"%PDF") if fmt == "pdf" else b"<svg" in path.read_bytes()[:2000]
    if fmt == "pdf":
        # TrueType fonts (pdf.fonttype 42), every one embedded: each font descriptor
        # object carries its font program (/FontFile2), and no Type 3 font is left
        # (read from the file itself, so the check does not depend on pdffonts)
        data = path.read_bytes()
        descriptors = [obj for obj in data.split(b"endobj") if b"/FontDescriptor" in obj
                       and b"/Type /FontDescriptor" in obj]
        assert descriptors and all(b"/FontFile2" in obj for obj in descriptors), descriptors
        assert b"/Subtype /Type3" not in data
