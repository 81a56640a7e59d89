"""Case 4, Extended Bifurcation Analysis, on the bundled kernel: the level-flight schedule
against the plain-numpy reference model and the stock AUTO-07p, step 2 against step 1,
climb and descent, constraints that cannot be met, the CLI and cases.py entry points."""
import argparse
import math

import numpy as np
import pytest

from abhv_auto.oracle import auto07p
from abhv_auto.vehicle import reference
from abhv_auto.engine.build import load_equations
from abhv_auto.vehicle.constraints import ConstraintError, FixedAlpha, FixedMach, FlightPathAngle
from abhv_auto.study.eba import (ConstrainedRun, constants_dir, constrained_branches, eba_cli,
                           level_flight, optimal_combination, run_case4, schedule_from)
from abhv_auto.engine.io import read_s
from figcheck import assert_drawn_png  # noqa: E402

DEG = 180.0 / math.pi
# the nominal level trim (MODEL.md), typed in again
NOMINAL_DE, NOMINAL_PHI = 12.546604844712, 0.268


def _uz_at(res, de):
    hits = [p for p in res.labelled if p.type_name == "UZ" and abs(p.par[0] - de) < 1e-6]
    assert len(hits) == 1, f"no UZ at de = {de} in {res.name}"
    return hits[0]


@pytest.fixture(scope="module")
def case4(tmp_path_factory):
    out = tmp_path_factory.mktemp("case4")
    results = {}
    figures = run_case4(out, results)
    return out, results, figures


def test_run_case4_writes_runs_figures_and_files(case4):
    out, results, figures = case4
    assert set(results) == {"case4a", "case4b", "case4s2a", "case4s2b"}
    for name in results:
        for kind in "bsd":
            assert (out / f"{kind}.{name}").stat().st_size > 0
        assert len(read_s(out / f"s.{name}")) >= 1           # the s. file reads, with solutions
    assert [f.name for f in figures] == ["case4_schedule.png", "case4_gamma_mach.png",
                                         "case4_loci.png", "case4_locus3d.png"]
    for f in figures:
        assert_drawn_png(f, min_width=900, min_height=600)
    assert "all unstable" in (out / "case4_eba.txt").read_text()
    assert "phi_sched(par[0])" in (out / "abhv_case4s2.c").read_text()


def test_schedule_is_level_flight_by_the_reference_model(case4):
    _, results, _ = case4
    for name, de in (("case4b", 15.0), ("case4a", 10.0), ("case4a", 8.0)):
        p = _uz_at(results[name], de)
        x, phi = p.u[0, :4], p.u[0, 4]
        assert p.u[0, 2] - p.u[0, 1] == pytest.approx(0.0, abs=1e-12)   # gamma = 0
        f = reference.rhs(x, math.radians(p.par[0]), phi)
        assert np.max(np.abs(f)) < 1e-9
        # the inverse problem, solved independently: level trim at that phi -> the same de
        xr, de_r = reference.solve_level_trim(phi, guess=np.array([x[0], x[1], math.radians(de)]))
        assert math.degrees(de_r) == pytest.approx(p.par[0], abs=1e-8)
        assert xr[0] == pytest.approx(x[0], rel=1e-9)
    # the Pareto-like front: phi falls as delta_e grows from 8 to 14 deg, Mach falls throughout
    phis = [_uz_at(results["case4a" if d < NOMINAL_DE else "case4b"], d).u[0, 4]
            for d in (8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0)]
    assert np.all(np.diff(phis) < 0)
    assert _uz_at(results["case4a"], 8.0).u[0, 4] == pytest.approx(1.2819, abs=1e-4)
    # step 1 ends where phi reaches its limit, with a message saying so
    last = results["case4a"].points[-1]
    assert last.type_name == "UZ" and last.u[0, 4] == pytest.approx(1.5, abs=1e-9)


def test_step2_retraces_step1_at_the_nodes_and_every_trim_is_unstable(case4):
    _, results, _ = case4
    schedule = results["case4s2a"].equations.schedule
    nodes_de = np.array(schedule.de_nodes_deg)
    step1 = [p for n in ("case4a", "case4b") for p in results[n].points]
    step2 = [p for n in ("case4s2a", "case4s2b") for p in results[n].points]
    de1 = np.array([p.par[0] for p in step1])
    de2 = np.array([p.par[0] for p in step2])
    assert len(nodes_de) > 40
    for de in nodes_de:
        p = step1[int(np.argmin(np.abs(de1 - de)))]
        k = int(np.argmin(np.abs(de2 - de)))
        q = step2[k]
        assert abs(de2[k] - de) < 1e-7, f"step 2 has no point at the node de = {de}"
        assert abs(q.u[0, 0] - p.u[0, 0]) <= 1e-6 * abs(p.u[0, 0])
        assert abs(q.u[0, 1] - p.u[0, 1]) <= 1e-6 * max(abs(p.u[0, 1]), math.radians(1.0))
        assert q.par[6] == pytest.approx(p.u[0, 4], rel=1e-12)           # phi = p1(de) there
    # between the nodes the constraint holds to the spline's interpolation error only
    gamma2 = np.array([(p.u[0, 2] - p.u[0, 1]) * DEG for p in step2])
    assert np.max(np.abs(gamma2)) < 1e-3
    assert de2.min() == pytest.approx(nodes_de[0], abs=1e-7)
    assert de2.max() == pytest.approx(nodes_de[-1], abs=1e-7)
    # stability: every level trim is unstable, and the reference Jacobian agrees
    assert all(p.stable is False for p in step2)
    for p in step2[::25]:
        ev = np.linalg.eigvals(reference.jacobian(p.u[0], math.radians(p.par[0]), p.par[6]))
        assert ev.real.max() > 0.5
        assert np.max(np.asarray(p.ev).real) == pytest.approx(ev.real.max(), rel=1e-4)


def test_optimal_combination_is_the_least_distance_from_the_origin(case4):
    _, results, _ = case4
    run = ConstrainedRun((FlightPathAngle(0.0),), "de", {"phi": (0.0, 1.5)},
                         {"a": results["case4a"], "b": results["case4b"]})
    schedule, nodes = schedule_from(run)
    assert schedule == results["case4s2a"].equations.schedule
    opt = optimal_combination(run, schedule)
    # brute force over the step-1 points themselves (no spline), axes scaled by 15 deg, 1.2
    d = [math.hypot(p.par[0] / 15.0, p.u[0, 4] / 1.2) for n in ("case4a", "case4b")
         for p in results[n].points]
    assert opt.distance <= min(d) + 1e-12
    assert opt.distance == pytest.approx(min(d), abs=2e-4)
    assert 9.0 < opt.de_deg < 10.0 and 0.35 < opt.phi < 0.5
    # raw units (deg and -): the point moves toward the asymptote of the schedule
    raw = optimal_combination(run, schedule, scale=(1.0, 1.0))
    assert raw.de_deg < opt.de_deg and raw.phi > opt.phi


def test_optimal_combination_says_it_is_outside_and_the_best_inside_is_given(case4):
    """Issue 21 item 4.  Truth: the trim solver (vehicle/trim.py: Newton on the model, no
    continuation, no spline) for level flight at the optimum's delta_e, its qbar from the
    model, and Table 1 typed in (qbar 500..2000 psf, alpha and delta_e within 10 / 15 deg,
    phi 0.1..1.2), with a brute force over step 1's own trims for the inside optimum."""
    from abhv_auto.study.eba import best_inside_envelope
    from abhv_auto.vehicle.trim import trim
    out, results, _ = case4
    run = ConstrainedRun((FlightPathAngle(0.0),), "de", {"phi": (0.0, 1.5)},
                         {"a": results["case4a"], "b": results["case4b"]})
    schedule, _ = schedule_from(run)
    opt = optimal_combination(run, schedule)
    t = trim(de=opt.de_deg, gamma=0.0, check_validity=False)
    assert t.qbar > 2000.0 and t.Ma == pytest.approx(10.456, abs=1e-3)
    assert t.Ma == pytest.approx(opt.Ma, rel=1e-5) and t.phi == pytest.approx(opt.phi, abs=1e-6)
    assert not opt.inside and opt.violations == ["qbar"]
    assert "OUTSIDE the validity envelope (qbar > 2000 psf" in opt.where()

    inside = best_inside_envelope(run, schedule)
    assert inside is not None and inside.inside and inside.on_bound == ["qbar"]

    def table1(de, phi, alpha_deg, qbar):
        return -15 <= de <= 15 and 0.1 <= phi <= 1.2 and -10 <= alpha_deg <= 10 and \
            500 <= qbar <= 2000
    d_in = [math.hypot(p.par[0] / 15.0, p.u[0, 4] / 1.2) for n in ("case4a", "case4b")
            for p in results[n].points
            if table1(p.par[0], p.u[0, 4], p.u[0, 1] * DEG,
                      trim(de=p.par[0], gamma=0.0, guess=[*p.u[0, :4], p.par[0], p.u[0, 4]],
                           check_validity=False).qbar)]
    assert d_in and inside.distance <= min(d_in) + 1e-12
    assert inside.distance == pytest.approx(min(d_in), abs=2e-3)
    # where the schedule leaves the envelope at qbar = 2000 psf: the trim solver there
    # gives qbar 2000 to the spline's accuracy, just beyond it (smaller delta_e) more
    ti = trim(de=inside.de_deg, gamma=0.0, check_validity=False)
    assert ti.qbar == pytest.approx(2000.0, abs=1e-2)
    assert ti.phi == pytest.approx(inside.phi, abs=1e-6)
    assert trim(de=inside.de_deg - 2e-3, gamma=0.0, check_validity=False).qbar > 2000.0
    assert inside.de_deg == pytest.approx(12.539, abs=1e-3)
    assert inside.distance > opt.distance
    # the report says both
    text = (out / "case4_eba.txt").read_text()
    assert "OUTSIDE the validity envelope (qbar > 2000 psf: Ma 10.456 > 6.844)" in text
    assert f"best combination inside the validity envelope" in text
    assert f"delta_e = {inside.de_deg:.4f} deg" in text and "qbar = 2000 psf" in text


@pytest.mark.auto07p
def test_level_schedule_agrees_with_stock_auto07p(case4, tmp_path):
    if not auto07p.available():
        pytest.skip(auto07p.unavailable_reason())
    _, results, _ = case4
    c_file = load_equations(ndim=5).source_path   # the same generated C our kernel ran
    for name, des in (("case4a", (10.0, 8.0)), ("case4b", (15.0,))):
        run = auto07p.run(constants_dir() / f"c.{name}", c_file, workdir=tmp_path / name)
        theirs = {round(r["PAR(1)"], 6): r for r in read_s(run.s)}
        for de in des:
            ours = _uz_at(results[name], de)
            rec = theirs[round(de, 6)]
            assert rec.u[0, 4] == pytest.approx(ours.u[0, 4], rel=1e-6)      # phi
            assert rec.u[0, 0] == pytest.approx(ours.u[0, 0], rel=1e-6)      # Ma


def test_climb_steps_1_and_2():
    res = level_flight(3.0)
    assert res.step1.approach is not None           # gamma_c reached at the nominal delta_e
    start = res.step1.results["a"].points[0]
    assert start.par[0] == pytest.approx(NOMINAL_DE, abs=1e-12)
    assert (start.u[0, 2] - start.u[0, 1]) * DEG == pytest.approx(3.0, abs=1e-10)
    assert np.max(np.abs(reference.rhs(start.u[0, :4], math.radians(start.par[0]),
                                       start.u[0, 4]))) < 1e-9
    assert start.u[0, 4] > NOMINAL_PHI                # climbing takes more fuel
    assert res.retrace.ok() and res.retrace.gamma_dev_deg < 1e-3
    assert res.all_unstable()
    g1 = res.step1.values("gamma")
    assert np.max(np.abs(g1 - 3.0)) < 1e-9


def test_descent_from_the_cli(tmp_path, capsys):
    rc = eba_cli(argparse.Namespace(gamma=-2.0, out=str(tmp_path)))
    assert rc == 0
    text = capsys.readouterr().out
    assert "gamma = -2 deg" in text and "all unstable" in text
    for kind in ("schedule", "gamma_mach", "loci", "locus3d"):
        assert_drawn_png(tmp_path / f"eba_gamma-2_{kind}.png")
    step1 = read_s(tmp_path / "s.eba_gamma-2a")
    step2 = read_s(tmp_path / "s.eba_gamma-2s2a")
    uz1 = {round(r["PAR(1)"], 6): r for r in step1 if r.type_name == "UZ"}
    uz2 = {round(r["PAR(1)"], 6): r for r in step2 if r.type_name == "UZ"}
    assert {10.0, 9.0, 8.0} <= set(uz1) and set(uz1) <= set(uz2)
    for de, r in uz1.items():
        assert r["PAR(4)"] == pytest.approx(-2.0, abs=1e-9)                  # gamma, step 1
        assert uz2[de]["PAR(4)"] == pytest.approx(-2.0, abs=1e-6)            # step 2, at a node
        assert uz2[de].u[0, 0] == pytest.approx(r.u[0, 0], rel=1e-6)


@pytest.mark.parametrize("gamma, words", [(60.0, "thrust available"), (-15.0, "phi < 0")])
def test_a_constraint_that_cannot_be_met_is_reported(gamma, words):
    with pytest.raises(ConstraintError, match=r"FlightPathAngle\(gamma = .* cannot be met") as e:
        level_flight(gamma)
    assert words in str(e.value) and e.value.constraint == FlightPathAngle(gamma)
    nearest = float(str(e.value).split("gamma_c = ")[1].split(" deg")[0])
    assert (30.0 < nearest < 60.0) if gamma > 0 else (-15.0 < nearest < -5.0)


def test_other_constraints_on_the_kernel():
    run = constrained_branches([FixedAlpha(2.0)], name="alpha2")   # frees delta_e, continued in phi
    assert run.parameter == "phi"
    pts = run.results["a"].points + run.results["b"].points
    for p in pts[::10]:
        de, phi = p.u[0, 4], p.par[1]
        assert p.u[0, 1] * DEG == pytest.approx(2.0, abs=1e-10)
        assert p.par[9] == de                                            # pvls: PAR(10) = de
        assert np.max(np.abs(reference.rhs(p.u[0, :4], math.radians(de), phi))) < 1e-9
    assert all("phi range" in e for e in run.ends)
    run = constrained_branches([FixedMach(7.5)], name="mach75")        # frees phi, continued in de
    for p in run.results["b"].points[::10]:
        assert p.u[0, 0] == pytest.approx(7.5, abs=1e-10)
        assert np.max(np.abs(reference.rhs(p.u[0, :4], math.radians(p.par[0]), p.u[0, 4]))) < 1e-9
    assert any("cannot be met" in e for e in run.ends)


def test_trim_counts_of_case4_say_what_they_count(case4):
    """Issue 21: '287 vs 281 trims' of one run.  Step 1 holds each trim once (case4b starts
    at case4a's first point), step 2 its own; the report and the Case 5 finding agree."""
    import re
    from abhv_auto.study import stability_map as sm
    out, results, _ = case4
    a, b = results["case4a"].points, results["case4b"].points
    assert a[0].par[0] == pytest.approx(b[0].par[0], rel=1e-12)      # the shared start
    n1 = len(a) + len(b) - 1
    n2 = len(results["case4s2a"].points) + len(results["case4s2b"].points) - 1
    text = (out / "case4_eba.txt").read_text()
    assert re.search(rf"step 1: .*: {n1} trims \(the start once\)", text)
    assert re.search(rf"step 2: {n2} trims on the spline schedule", text)
    head = [ln for ln in sm.level_flight_findings(results) if "is unstable everywhere" in ln][0]
    assert f"Case 4 step 1, {n1} trims" in head and f"{n1} of {n1} trims unstable" in head
    m = re.search(r"\((\d+) of (\d+) inside the validity envelope: de ([0-9.]+)\.\.([0-9.]+) deg\)", head)
    assert m and int(m.group(2)) == n1
    # inside: by Table 1 typed in, qbar from the model (the trims' own Ma)
    from abhv_auto.vehicle import model
    p = model.Parameters.default()
    pts = a + b[1:]
    ins = [q for q in pts if -15 <= q.par[0] <= 15 and 0.1 <= q.u[0, 4] <= 1.2
           and abs(q.u[0, 1] * DEG) <= 10 and 500 <= model.dynamic_pressure(q.u[0, 0], p) <= 2000]
    assert int(m.group(1)) == len(ins) > 0
