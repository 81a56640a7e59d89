"""Labelled points of the bundled kernel against the stock AUTO-07p (abhv_auto.oracle.compare).

Every shipped constants file and every example runs on both engines; their labelled points
must agree to 5e-7 except for the differences listed in data/known_differences.json, which
must be seen exactly.  The machinery itself is checked on real AUTO runs whose outcome is
known independently (AUTO finds the Case 1 Hopf points at DSMAX = 0.05 and misses them at
0.2), and its failure paths (a too tight tolerance, a corrupted b. file) must fail loudly.
"""
from __future__ import annotations

import io
import json
import re
import shutil
from dataclasses import replace

import pytest

from abhv_auto.oracle import auto07p
from abhv_auto.oracle import compare
from abhv_auto.oracle.compare import (DEFAULT_RTOL, EngineRun, KnownDifference, compare_all,
                               compare_job, compare_runs, deviation, job_by_name, jobs,
                               load_known)

pytestmark = pytest.mark.auto07p

ALL_JOBS = jobs()
JOB_NAMES = [j.name for j in ALL_JOBS]


@pytest.fixture(scope="module", autouse=True)
def _stock_auto():
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> compare.Session:
    """One run per (engine, job) for the whole module: restart chains are run once."""
    return compare.Session(tmp_path_factory.mktemp("compare"), ALL_JOBS)


def need_ours():
    reason = compare.ours_unavailable_reason()
    if reason:
        pytest.skip(reason)


def need_examples(job):
    if job.equations is not None and not job.equations.is_file():
        pytest.skip(f"example user file {job.equations} not written yet")
    if not job.constants.is_file():
        pytest.skip(f"constants file {job.constants} not found")


# ----------------------------------------------------------------------------- the rule

def test_deviation_is_relative_with_a_floor_near_zero():
    assert deviation(1.0, 1.0 + 1e-6) == pytest.approx(1e-6 / (1 + 1e-6), rel=1e-9)
    assert deviation(-250.0, -250.0) == 0.0
    # below 1e-2 in magnitude the comparison is absolute, at rtol * 1e-2
    assert deviation(1.4e-10, -3e-12) == pytest.approx(1.43e-8, rel=1e-6)
    assert deviation(4e-27, 0.0) < 1e-20
    assert deviation(1e-7, 0.0) == pytest.approx(1e-5)
    assert deviation(float("nan"), 1.0) == float("inf")


def test_known_differences_file_is_valid_and_names_real_jobs():
    known = load_known()
    assert known, "the known differences file is empty"
    for kd in known:
        assert kd.job in JOB_NAMES, f"{kd.job} is not a comparison job"
        assert len(kd.reason) > 40, f"{kd.job}: the reason must explain the difference"
    kinds = {(kd.job, kd.kind, kd.type) for kd in known}
    assert ("case1a", "only_ours", "HB") in kinds   # issue 2: AUTO misses the Hopf points
    assert ("case2po", "only_auto", "BPC") in kinds  # issue 4: AUTO's spurious BP of cycles


def test_every_entry_states_its_accuracy_and_no_bound_is_vacuous():
    """Issue 28: no max_dev >= 1 (a relative bound that can never be exceeded), each entry
    states the accuracy reached, and every truth bound is below the 1e-6 mutation size
    in at least one column (else a point moved by 1e-6 would still meet its truth)."""
    for kd in load_known():
        raw = next(e for e in json.loads(compare.KNOWN_DIFFERENCES.read_text())["differences"]
                   if e["job"] == kd.job and e["kind"] == kd.kind and e["type"] == kd.type
                   and e.get("within", {}) == {c: list(v) for c, v in kd.within.items()})
        assert str(raw.get("reached", "")).strip(), f"{kd.describe()} ({kd.job}): no 'reached'"
        assert kd.max_dev is None or kd.max_dev < 1, f"{kd.job}: max_dev {kd.max_dev}"
        if kd.truth:
            assert min(kd.truth_bound(c) for c in kd.truth) < 1e-6, kd.job


def test_every_shipped_constants_file_has_a_job():
    assert compare.unregistered_constants() == []
    shipped = sorted(p.name[2:] for p in (compare.repo_root() / "constants").glob("c.*"))
    assert set(shipped) <= set(JOB_NAMES)


# ----------------------------------------------------------------------------- machinery on AUTO alone

@pytest.fixture(scope="module")
def auto_case1a(session, tmp_path_factory):
    """Stock AUTO on c.case1a as shipped (DSMAX 0.2) and at DSMAX 0.05, where it does find
    both Hopf points beside the fold: a stand-in for 'ours' with a known answer."""
    job = job_by_name("case1a", ALL_JOBS)
    shipped = session.run("auto", job)
    text = job.constants.read_text() + "DSMAX = 0.05\nNMX = 20000\n"
    fine = compare.run_auto(text, session.equations_for(job), name="case1a",
                            workdir=tmp_path_factory.mktemp("dsmax005"))
    return job, EngineRun("ours", "case1a", fine.b, fine.s), shipped


def _without_truths(known):
    """The listed differences with their truths dropped: AUTO at DSMAX 0.05 stands in for
    ours below, and AUTO locates the Hopf points only to its EPSS (1.5e-8 in de)."""
    return [replace(kd, truth={}, truth_dev=None) for kd in known]


def test_listed_difference_seen_exactly_passes(auto_case1a):
    job, fine, shipped = auto_case1a
    res = compare_runs(job, fine, shipped, known=_without_truths(load_known()))
    assert res.ok, res.table()
    assert res.counts() == {"match": 5, "known": 2, "diff": 0}
    hb = [p for p in res.pairs if p.kind == "only_ours"]
    assert [p.a.type for p in hb] == ["HB", "HB"]
    assert [round(p.a.values["de"], 4) for p in hb] == [1.7633, 1.8202]
    # with the truths (the root-finder's Hopf points, 2e-10) AUTO's own location fails
    res = compare_runs(job, fine, shipped, known=load_known())
    assert any("not within 2e-10 of the exact 1.820154086" in f for f in res.failures), \
        res.table()


def test_orbit_extremes_are_compared_relative_to_the_orbit_extent():
    def orbit(lo, hi):
        return compare.LabelledPoint(-4, "UZ", 1, 1, 1, 1, {"s:max U(3)": hi, "s:min U(3)": lo}, "")
    # lor.2: min z 5.5e-6 in ours, -0.0107 in AUTO, on an orbit that spans 21.7 in z
    pair = compare.compare_values(orbit(-5.5e-6, 21.6726), orbit(-0.0107, 21.6722), DEFAULT_RTOL)
    dev = dict((c, d) for c, _, _, d in pair.diffs)
    assert dev["s:min U(3)"] == pytest.approx(0.0107 / 21.6829, rel=1e-3)
    assert dev["s:max U(3)"] == pytest.approx(0.0004 / 21.6829, rel=1e-3)


def test_mutation_check_finds_a_point_pinned_by_nothing(auto_case1a):
    """A point listed only by a window escapes the mutation check; with its truth, or
    matched by AUTO within rtol, it does not."""
    job, fine, shipped = auto_case1a
    from abhv_auto.oracle.compare import load_points, mutation_escapes
    ours, auto = load_points(fine.b, fine.s), load_points(shipped.b, shipped.s)
    windows = _without_truths([kd for kd in load_known() if kd.job == "case1a"])
    escapes = mutation_escapes("case1a", ours, auto, windows)
    # both Hopf points, each moved either way; removing one changes the count
    assert len(escapes) == 4 and all("HB LAB" in e and "moved by" in e for e in escapes), escapes
    truth = [replace(kd, truth={"de": fine_de}, truth_dev=1e-9)
             for kd, fine_de in zip(windows, [p.values["de"] for p in ours if p.type == "HB"])]
    assert mutation_escapes("case1a", ours, auto, truth) == []


def test_listed_difference_that_vanished_fails(auto_case1a):
    job, _, shipped = auto_case1a
    res = compare_runs(job, shipped, shipped, known=load_known())
    assert not res.ok
    assert any("known difference vanished" in f and "HB" in f for f in res.failures), res.table()


def test_unlisted_or_changed_difference_fails(auto_case1a):
    job, fine, shipped = auto_case1a
    res = compare_runs(job, fine, shipped, known=[])
    assert not res.ok
    assert sum("new difference" in f and "HB LAB" in f for f in res.failures) == 2, res.table()
    one = KnownDifference("case1a", "only_ours", "HB", 1, "a wrong count, for the test")
    res = compare_runs(job, fine, shipped, known=[one])
    assert any("2 seen instead of 1" in f for f in res.failures), res.table()
    far = replace(one, count=2, within={"de": (5.0, 6.0)})  # listed elsewhere on the branch
    res = compare_runs(job, fine, shipped, known=[far])
    assert any("known difference vanished" in f for f in res.failures), res.table()
    assert sum("new difference" in f for f in res.failures) == 2, res.table()


def test_a_shifted_value_in_a_b_file_fails_with_a_diff_naming_the_file(auto_case1a, tmp_path):
    job, fine, shipped = auto_case1a
    bad = tmp_path / "b.case1a"
    text = shipped.b.read_text()
    # the LP row: change de 1.7561905297 -> 1.7561915297 (6e-7 relative... at the 6th digit)
    new = text.replace("1.7561905297E+000", "1.7562905297E+000")
    assert new != text
    bad.write_text(new)
    res = compare_runs(job, fine, EngineRun("auto", "case1a", bad, shipped.s), known=load_known())
    assert not res.ok
    table = res.table()
    assert "new difference: LP" in table and "de" in table and "5.69e-05 > 5e-07" in table, table
    assert str(bad) in table


# ----------------------------------------------------------------------------- the oracle

@pytest.mark.parametrize("name", [j.name for j in ALL_JOBS if j.golden is not None])
def test_stock_auto_reproduces_its_golden_files(name, session):
    job = job_by_name(name, ALL_JOBS)
    need_examples(job)
    res = compare_job(job, session=session, engines=("auto", "golden"))
    assert res.ok, res.table()
    assert res.counts()["match"] >= 1 and res.counts()["diff"] == 0


# ----------------------------------------------------------------------------- ours vs AUTO

@pytest.mark.parametrize("name", JOB_NAMES)
def test_ours_matches_auto(name, session):
    """Every labelled point within 5e-7, except the listed differences, seen exactly; and
    the mutation check: each of our points, removed or moved by 1e-6, fails a check."""
    need_ours()
    job = job_by_name(name, ALL_JOBS)
    need_examples(job)
    res = compare_job(job, DEFAULT_RTOL, session=session)
    print(res.table())
    if res.skipped:
        pytest.skip(res.skipped)
    assert res.ok, res.table()


@pytest.mark.parametrize("lab", [4, 6])
def test_a_case1_hopf_point_moved_by_1e5_fails(session, tmp_path, lab):
    """Issue 28 item 1: either Hopf point beside the Case 1 fold moved by 1e-5 relative in
    our b.case1a (delta_e and the states of its row) fails the comparison: its truth."""
    need_ours()
    job = job_by_name("case1a", ALL_JOBS)
    ours, auto = session.run("ours", job), session.run("auto", job)
    assert compare_runs(job, ours, auto, known=load_known()).ok
    lines = ours.b.read_text().splitlines(keepends=True)
    row = next(k for k, line in enumerate(lines)
               if re.match(rf"\s+1\s+-?\d+\s+3\s+{lab}\s", line))
    fields = lines[row].split()
    moved = [f"{float(v) * (1 + 1e-5): .10E}".replace("E+0", "E+00").replace("E-0", "E-00")
             for v in fields[4:]]
    lines[row] = "".join(f"{v:>6}" for v in fields[:2]) + f"{fields[2]:>4}{fields[3]:>5}" + \
        "".join(f" {v:>17}" for v in moved) + "\n"
    bad = tmp_path / "b.case1a"
    bad.write_text("".join(lines))
    res = compare_runs(job, EngineRun("ours", job.name, bad, ours.s), auto, known=load_known())
    assert not res.ok
    assert any("known difference changed" in f and "not within 2e-10" in f
               for f in res.failures), res.table()


def test_too_tight_tolerance_fails_with_a_readable_diff(session):
    need_ours()
    out = io.StringIO()
    for j in ("case1a", "case3a"):
        session.run("ours", job_by_name(j, ALL_JOBS))
        session.run("auto", job_by_name(j, ALL_JOBS))
    code, results = compare_all(session.workdir, rtol=1e-13, only=["case3a"], reuse=True, out=out)
    text = out.getvalue()
    assert code == 1, text
    assert "FAIL" in text and "new difference" in text
    assert re.search(r"ours +-?\d\.\d{10}e[+-]\d\d +AUTO +-?\d\.\d{10}e[+-]\d\d +dev \S+ > 1e-13",
                     text), text
    summary = json.loads((session.workdir / "compare.json").read_text())
    assert summary["jobs"][0]["status"] == "FAIL"


def test_corrupted_b_file_fails_naming_the_file(session, tmp_path):
    need_ours()
    job = job_by_name("case1a", ALL_JOBS)
    ours, auto = session.run("ours", job), session.run("auto", job)
    bad = tmp_path / "b.case1a"
    lines = auto.b.read_text().splitlines(keepends=True)
    row = next(k for k, line in enumerate(lines) if re.match(r"\s+1\s+-?\d+\s+2\s+\d+\s", line))
    lines[row] = lines[row][:30] + "garbage" + lines[row][37:]
    bad.write_text("".join(lines))
    res = compare_runs(job, ours, EngineRun("auto", job.name, bad, auto.s), known=load_known())
    assert not res.ok
    assert any(str(bad) in f and "cannot read b. file" in f for f in res.failures), res.table()
    # a truncated copy (the run 'stopped' before the fold): the LP and later points vanish
    short = tmp_path / "short" / "b.case1a"
    short.parent.mkdir()
    short.write_text("".join(lines[:row]))
    res = compare_runs(job, ours, EngineRun("auto", job.name, short, auto.s), known=load_known())
    assert not res.ok
    table = res.table()
    assert "new difference: LP LAB" in table and str(short) in table, table


def test_cli_entry_point_reports_clean_and_failure(session, tmp_path):
    """main(args) as `abhv-auto compare` calls it: 0 on a clean job, 1 on a failing one."""
    need_ours()
    from types import SimpleNamespace
    out = tmp_path / "cmp"
    shutil.copytree(session.workdir, out, ignore=shutil.ignore_patterns("compare.*"))
    assert compare.main(SimpleNamespace(rtol=1e-6, out=str(out), only="case1b", reuse=True)) == 0
    assert compare.main(SimpleNamespace(rtol=1e-14, out=str(out), only="case1b", reuse=True)) == 1
    assert "FAIL" in (out / "compare.txt").read_text()
