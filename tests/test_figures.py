"""The layout of every figure `make run-cases` makes, checked on the rendered figures (Agg
window extents, study/figures/layout.py), a deliberately broken figure that the checks must
catch rule by rule, the validity envelope against its definition (paper Table 1), the
figure list and the vector output."""
from __future__ import annotations

import contextlib
import io
import math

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


# ----------------------------------------------------------------------------- issue 21 item 8

_POINT_TOKENS = {"LP", "H", "LPC", "BP", "PD", "TR"}


def _point_labels(ax):
    """The special-point labels the placer put on `ax` (Annotations of LP/H/LPC/... texts)."""
    import re
    from matplotlib.text import Annotation
    out = []
    for t in ax.texts:
        words = set(re.sub(r"\b\d+\b", " ", t.get_text()).replace(",", " ").split())
        if isinstance(t, Annotation) and words and words <= _POINT_TOKENS:
            out.append(t)
    return out


def test_point_labels_do_not_pile_up(all_figures):
    """No two special-point labels of one panel overlap (text boxes as rendered), and points
    whose markers crowd each other share one label ('3 LPC', '2 H, LP') instead of one label
    each piled around the spot (the Case 1 and Case 2 figures showed 'LPC LPC LPC')."""
    from abhv_auto.study.figures import placement
    _, _, figs = all_figures
    by_name = {p.stem: fig for p, fig in figs}
    seen = 0
    for name, fig in by_name.items():
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        for ax in [a for top in fig.axes for a in [top] + list(top.child_axes)]:
            labels = _point_labels(ax)
            seen += len(labels)
            boxes = [t.get_window_extent(r) for t in labels]
            radius = placement._CLUSTER * fig.dpi / 72.0 * (0.4 if ax.get_label() == "inset" else 1)
            for i in range(len(labels)):
                for j in range(i + 1, len(labels)):
                    assert not boxes[i].overlaps(boxes[j]), (name, labels[i].get_text(),
                                                             labels[j].get_text())
                    a = ax.transData.transform(labels[i].xy)
                    b = ax.transData.transform(labels[j].xy)
                    assert np.hypot(*(a - b)) >= radius, (name, labels[i].get_text(),
                                                          labels[j].get_text())
    assert seen >= 20
    # the Case 2 panel (a): the three folds of the periodic branch lie within a few pixels
    lpc = [t.get_text() for t in _point_labels(by_name["case2_states"].axes[0]) if "LPC" in t.get_text()]
    assert lpc == ["3 LPC"]


def test_theta_of_the_case1_branch_is_one_connected_curve(all_figures):
    """theta along Case 1 is continuous (unwrapped): the branch from the nominal trim through
    the fold to the stable inverted branch is one curve, no jump of ~360 deg."""
    from abhv_auto.study.plotting import quantity_values
    _, results, _ = all_figures
    th = quantity_values(results["case1a"].points, "theta")
    assert np.max(np.abs(np.diff(th))) < 30.0
    assert -180.0 < th[0] <= 180.0 and th.min() < -180.0   # passes -180 deg without a jump


def test_no_named_curve_is_hidden_under_another(all_figures):
    """No labelled curve lies under another of the same shape without markers or a wider line
    (delta_e -15 under +15 deg in C_D, phi 0.1 under C_M,aero, the periodic orbits on one
    another in the Mach-alpha plane, the step-2 line under the step-1 dots), and every
    labelled curve keeps a visible share of its pixels."""
    from abhv_auto.study.figures.layout import hidden_curves, visible_fractions
    _, _, figs = all_figures
    by_name = {p.stem: fig for p, fig in figs}
    bad = []
    for name in ("aero_data", "cm_total_vs_aero", "case2_phase", "case2_orbits_time",
                 "case4_gamma_mach", "case4_loci"):
        fig = by_name[name]
        for k, ax in enumerate(fig.axes):
            if ax.get_label() == "<colorbar>" or not ax.axison:
                continue
            bad += [f"{name} panel {k}: {t}" for t in hidden_curves(fig, ax)]
            bad += [f"{name} panel {k}: {lab!r} shows {frac:.2f} of its pixels"
                    for lab, frac in visible_fractions(fig, ax).items() if frac < 0.2]
    assert not bad, "\n".join(bad)


def test_hidden_curve_rule_catches_a_covered_curve():
    """The rule on a drawn figure: equal curves, the lower one plain -> named; with markers or
    drawn wider -> not."""
    from abhv_auto.study.figures.layout import hidden_curves
    x = np.linspace(0, 1, 50)
    for kw, expect in (({}, 1), ({"marker": "o", "markevery": 7}, 0), ({"lw": 4.0}, 0)):
        fig, (ax,) = new_figure()
        ax.plot(x, x ** 2, color="C0", label="under", **{"lw": 1.8, **kw})
        ax.plot(x, x ** 2, color="C1", lw=1.8, ls="-.", label="over")
        ax.plot(x, 1 - x, color="C2", label="elsewhere")
        got = hidden_curves(fig, ax)
        plt.close(fig)
        assert len(got) == expect and (not got or "'under' is hidden under 'over'" in got[0]), got


def test_period_legend_names_one_curve():
    """The period is one number per orbit: the period plot draws one curve and its legend
    does not say '(max/min)'."""
    from abhv_auto.study.plotting import MAXMIN, plot_branch

    class P:   # a periodic Point: period PAR(11), phi PAR(2)
        def __init__(self, k):
            self.ips, self.lab, self.type_name, self.stable = 2, 0, "", False
            self.par = np.zeros(12)
            self.par[1], self.par[10] = 0.7 + 0.01 * k, 1000.0 + k
            self.u = np.tile([7.0, 0.01, 0.3, 0.0], (5, 1))
            self.umax, self.umin = self.u.max(axis=0), self.u.min(axis=0)

    fig, (ax,) = new_figure()
    plot_branch(ax, [P(k) for k in range(5)], "phi", "period")
    labels = [ln.get_label() for ln in ax.lines]
    plt.close(fig)
    assert len(ax.lines) == 1 and MAXMIN not in labels[0]


def test_sweep_eba_schedule_validity_uses_mach():
    """The sweep's EBA figure judges a schedule node by the whole envelope: the nominal level
    trim (de 12.55, phi 0.268, Ma 6.84) is inside; a level trim at de = 8 deg (inputs inside,
    Ma above 6.84) is outside; a node whose phi is not a level trim is not shown as valid."""
    from abhv_auto.study.sweep.figures import _schedule_inside
    from abhv_auto.vehicle import reference
    from abhv_auto.vehicle.trim import trim
    t8 = trim(de=8.0, gamma=0.0)
    assert t8.Ma > envelope().mach[1]
    de = np.array([reference.REFERENCE_TRIM_DE_DEG, 8.0, 12.0])
    phi = np.array([reference.REFERENCE_TRIM_PHI, t8.phi, 0.9])
    assert list(_schedule_inside(0.0, de, phi, {})) == [True, False, False]
