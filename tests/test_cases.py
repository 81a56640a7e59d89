"""Cases 1 and 3 of the paper as shipped, on the bundled kernel, and the
same constants files on the stock AUTO-07p (same generated C file).

Truths: MODEL.md's measured values (fold at delta_e ~ 1.7562 deg, Ma ~
4.2532; Case 3 level flight near phi ~ 0.5605; Hopf only beyond phi = 1.2),
and the stock AUTO-07p's labelled points to 1e-6 relative wherever both
engines find them.  Where we find more (the two Hopf points beside the
Case 1 fold, which AUTO misses at DSMAX = 0.2) the test says so explicitly.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.oracle import auto07p
from abhv_auto.vehicle import codegen
from abhv_auto.study.cases import constants_dir
from abhv_auto.engine.io import read_b
from abhv_auto.engine.runner import run

COMPARED = ("BP", "LP", "HB", "UZ")
DEG = 180.0 / math.pi


@pytest.fixture(scope="module")
def ours(tmp_path_factory):
    out = tmp_path_factory.mktemp("ours")
    res = {}
    res["case1a"] = run(constants_dir() / "c.case1a", outdir=out)
    res["case1b"] = run(constants_dir() / "c.case1b", outdir=out)
    for n in ("case3a", "case3b"):
        res[n] = run(constants_dir() / f"c.{n}", restart=res["case1a"], outdir=out)
    return res


@pytest.fixture(scope="module")
def theirs(tmp_path_factory):
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(f"stock AUTO-07p not available: {auto07p.unavailable_reason()}")
    out = tmp_path_factory.mktemp("auto")
    c_file = codegen.write_model_c(out / "abhv.c")
    runs = {}
    for n in ("case1a", "case1b"):
        runs[n] = auto07p.run(constants_dir() / f"c.{n}", c_file, workdir=out)
    for n in ("case3a", "case3b"):
        runs[n] = auto07p.run(constants_dir() / f"c.{n}", c_file, restart=runs["case1a"].s, workdir=out)
    return {n: r.labelled_points() for n, r in runs.items()}


def _ours_labelled(res):
    return [p for p in res.labelled if p.type_name in COMPARED]


def test_case1_fold_and_hopf_points_beside_it(ours):
    pts = ours["case1a"].labelled
    lps = [p for p in pts if p.type_name == "LP"]
    assert len(lps) == 1
    lp = lps[0]
    assert lp.par[0] == pytest.approx(1.7562, abs=2e-4)
    assert lp.u[0, 0] == pytest.approx(4.2532, abs=2e-4)
    hbs = [p for p in pts if p.type_name == "HB"]
    assert len(hbs) == 2, "one Hopf point on each side of the fold"
    k = pts.index(lp)
    assert pts[k - 1].type_name == "HB" and pts[k + 1].type_name == "HB"
    for hb in hbs:
        assert abs(hb.par[0] - lp.par[0]) < 0.1
        # a Hopf point: a pure imaginary pair among the eigenvalues, period estimate in PAR(11)
        crit = min(hb.ev, key=lambda z: abs(z.real) if abs(z.imag) > 1e-8 else np.inf)
        assert abs(crit.real) < 1e-6 * max(1.0, abs(crit.imag))
        assert hb.par[10] == pytest.approx(2 * math.pi / abs(crit.imag), rel=1e-6)


# ---------------------------------------------------------------- Case 1 fold and Hopf points
# The independent truth: equilibria at phi = 0.268 parametrised by the Mach number (the
# trim Newton of vehicle/trim.py, nothing of the continuation), numpy eigenvalues of the
# model Jacobian there, and scipy's brentq on a scalar: det F_u for the fold, the real part
# of the complex pair for each Hopf point.  Brackets from a scan of the eigenvalues.
_CASE1_BRACKETS = {"HB before the fold": (4.30, 4.325), "LP": (4.25, 4.275),
                   "HB after the fold": (4.07, 4.085)}


@pytest.fixture(scope="module")
def case1_reference():
    from scipy.optimize import brentq
    from abhv_auto.vehicle.trim import default_equations, trim
    eq = default_equations()
    guess = [4.3, -0.15, -3.16, 0.0, 1.76, 0.268]

    def point(ma):
        return trim(Ma=ma, phi=0.268, guess=guess, equations=eq, check_validity=False, tol=1e-14)

    def jac(t):
        return np.asarray(eq.func(np.asarray(t.state), np.asarray(t.par), 1)[1])

    def pair_real(ma):   # the complex pair with the largest imaginary part
        ev = np.linalg.eigvals(jac(point(ma)))
        return max((z for z in ev if z.imag > 0), key=lambda z: z.imag).real

    out = {}
    for name, bracket in _CASE1_BRACKETS.items():
        f = (lambda m: np.linalg.det(jac(point(m)))) if name == "LP" else pair_real
        ma = brentq(f, *bracket, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
        t = point(ma)
        omega = max(z.imag for z in np.linalg.eigvals(jac(t)))
        out[name] = {"de": t.de_deg, "Ma": ma, "alpha": t.state[1], "theta": t.state[2],
                     "period": 2 * math.pi / omega if omega > 0 else math.inf}
    return out


def test_case1_fold_and_hopf_points_at_the_root_finder(ours, case1_reference):
    """Issue 28 item 1: the fold and both Hopf points beside it, in memory, within 1e-13 of
    the root-finder (reached: 4e-15 in de and Ma); a point moved by 1e-5 (or 1e-12) fails."""
    pts = ours["case1a"].labelled
    got = [p for p in pts if p.type_name in ("HB", "LP")]
    assert [p.type_name for p in got] == ["HB", "LP", "HB"]
    for p, name in zip(got, ["HB before the fold", "LP", "HB after the fold"]):
        ref = case1_reference[name]
        assert p.par[0] == pytest.approx(ref["de"], rel=1e-13), name
        for k, col in enumerate(("Ma", "alpha", "theta")):
            assert p.u[0, k] == pytest.approx(ref[col], rel=1e-13), (name, col)
        if p.type_name == "HB":
            assert p.par[10] == pytest.approx(ref["period"], rel=1e-11), name


def test_known_differences_hold_the_root_finders_points(case1_reference):
    """The truths of data/known_differences.json for the Case 1 Hopf points (case1a,
    case5s) are this reference, to the 15 digits they are written with."""
    from abhv_auto.oracle.compare import load_known
    hb = {"before": case1_reference["HB before the fold"],
          "after": case1_reference["HB after the fold"]}
    entries = [kd for kd in load_known() if kd.job in ("case1a", "case5s") and kd.type == "HB"]
    assert len(entries) == 3
    for kd in entries:
        ref = hb["before"] if kd.within["de"][1] <= 1.79 else hb["after"]
        for col, value in kd.truth.items():
            exact = ref["period"] if col == "s:PAR(11)" else ref[col]
            assert value == pytest.approx(exact, rel=2e-14), (kd.job, col)


def test_case1_start_and_structure(ours):
    a, b = ours["case1a"], ours["case1b"]
    start = a.points[0]
    assert start.type_name == "EP" and start.par[0] == pytest.approx(12.546604844712, rel=1e-9)
    assert start.u[0, 0] == pytest.approx(6.8400, abs=1e-4)
    # the nominal trim is unstable (one real eigenvalue +1.6931); so is the whole
    # low-alpha branch; the branch beyond the fold carries stable equilibria near Mach 3
    assert not start.stable
    assert sum(1 for z in start.ev if z.real > 0) == 1
    assert not any(p.stable for p in b.points)
    stable = [p for p in a.points if p.stable]
    assert stable and all(2.5 < p.u[0, 0] < 4.3 for p in stable)
    assert all(abs(p.u[0, 2]) * DEG > 150 for p in stable)      # large |theta|
    # no equilibrium at negative delta_e on the start branch
    assert min(p.par[0] for p in a.points) > 1.7
    # every equilibrium in the model's alpha range (-10..10 deg) is unstable
    assert not any(p.stable and abs(p.u[0, 1]) * DEG <= 10 for p in a.points + b.points)
    # UZ at delta_e = 12.5 and 8.79 deg, one of them with alpha ~ 0
    uz = [p for p in a.labelled if p.type_name == "UZ"]
    assert [round(p.par[0], 6) for p in uz[:2]] == [12.5, 8.79]
    assert abs(uz[1].u[0, 1]) * DEG < 0.01


def test_case3_level_flight_and_late_hopf(ours):
    a = ours["case3a"]
    assert a.points[0].par[0] == pytest.approx(8.79, rel=1e-9)
    assert all(p.par[0] == pytest.approx(8.79) for p in a.points)    # delta_e fixed
    level = [p for p in a.labelled if p.type_name == "UZ" and abs(p.par[3]) < 1e-6]
    assert len(level) == 1
    assert level[0].par[1] == pytest.approx(0.5605, abs=5e-4)
    gam_at_0 = [p.par[3] for p in ours["case3b"].points]
    assert min(gam_at_0) < 0                                          # descent at small phi
    hbs = [p for p in a.labelled + ours["case3b"].labelled if p.type_name == "HB"]
    assert hbs and all(p.par[1] > 1.2 for p in hbs)


@pytest.mark.auto07p
@pytest.mark.parametrize("name", ["case1a", "case1b", "case3a", "case3b"])
def test_same_labelled_points_as_stock_auto(ours, theirs, name):
    mine = _ours_labelled(ours[name])
    auto = [r for r in theirs[name] if r["type_name"] in COMPARED]
    # The one known difference: AUTO-07p misses both Hopf points beside the
    # Case 1 fold at DSMAX = 0.2 (its test function changes sign twice within
    # one step); we find them.  Everything else must match.
    extra = []
    if name == "case1a":
        extra = [p for p in mine if p.type_name == "HB"]
        assert len(extra) == 2 and not any(r["type_name"] == "HB" for r in auto), \
            "expected difference: ours has the 2 HB beside the fold, AUTO has none"
        mine = [p for p in mine if p.type_name != "HB"]
    assert [p.type_name for p in mine] == [r["type_name"] for r in auto]
    icp0 = ours[name].constants.resolved("ICP")[0]
    for p, r in zip(mine, auto):
        cols = [k for k in r if k not in ("br", "pt", "ty", "type_name", "lab", "branch")]
        # parameter (first column) and the states Ma, alpha, theta, Q
        # compare's rtol 5e-7 (the two engines agree to 1e-8 or better on these points)
        assert p.par[icp0 - 1] == pytest.approx(r[cols[0]], rel=5e-7)
        for k, col in enumerate(cols[2:6]):
            assert p.u[0, k] == pytest.approx(r[col], rel=5e-7, abs=5e-9), (p.type_name, col)


# ------------------------------------------------------------------ the second Case 3 branch
# Paper Fig 11: a pair of equilibrium branches at delta_e = 8.79 deg.  The second starts at
# the Case 1 trim at delta_e = 8.79 on the lower sheet (alpha ~ -15.8 deg).  Truth: the trim
# solver (vehicle/trim.py, plain Newton on the model equations, no continuation) along the
# branch parametrised by the Mach number, numpy eigenvalues of the model Jacobian there, and
# a scalar root-finder (brentq, Ma to 1e-14) on the Hopf test (largest real part of a
# complex pair) and on det(A) (a fold in phi).  The engine's points reach ~1e-15 of it; the
# tests ask for 1e-9, the truth being good to ~1e-13.
CASE3_DE = 8.79


@pytest.fixture(scope="module")
def second(tmp_path_factory):
    out = tmp_path_factory.mktemp("ours3")
    res = {"case3s": run(constants_dir() / "c.case3s", outdir=out)}
    for n in ("case3c", "case3d"):
        res[n] = run(constants_dir() / f"c.{n}", restart=res["case3s"], outdir=out)
    return res


def _trim_at_mach(ma: float, guess):
    from abhv_auto.vehicle.trim import trim
    t = trim(de=CASE3_DE, Ma=ma, guess=guess, check_validity=False, tol=1e-14)
    par = np.zeros(36)
    par[0], par[1] = t.de_deg, t.phi
    _, A, _ = t.equations.func(t.state, par, 2)
    return t, A


def _guess(ma, alpha_deg, theta_deg, phi):
    return [ma, alpha_deg / DEG, theta_deg / DEG, 0.0, CASE3_DE, phi]


def _truth_hopf():
    from scipy.optimize import brentq
    g = _guess(4.2, -9.3, 156.0, 1.68)

    def re_pair(ma):
        ev = np.linalg.eigvals(_trim_at_mach(ma, g)[1])
        return max(z.real for z in ev if abs(z.imag) > 1e-6)
    ma = brentq(re_pair, 4.15, 4.25, xtol=1e-14, rtol=4 * np.finfo(float).eps)
    t, A = _trim_at_mach(ma, g)
    return t, np.linalg.eigvals(A)


def _truth_folds():
    from scipy.optimize import brentq
    out = []
    for ma0, lo, hi in ((5.06, 4.8, 5.3), (6.59, 6.3, 6.9)):
        g = _guess(ma0, -5.0, 150.0, 1.9)
        ma = brentq(lambda m: np.linalg.det(_trim_at_mach(m, g)[1]), lo, hi,
                    xtol=1e-14, rtol=4 * np.finfo(float).eps)
        out.append(_trim_at_mach(ma, g)[0])
    return out


def test_case3_second_branch_starts_on_the_lower_case1_sheet(second):
    from abhv_auto.vehicle.trim import trim
    uz = [p for p in second["case3s"].labelled if p.type_name == "UZ"]
    assert [round(p.par[0], 9) for p in uz] == [CASE3_DE, CASE3_DE]   # exactly two: 'UZ2' is the second
    assert abs(uz[0].u[0, 1]) * DEG < 0.01                            # the Case 3a/b start
    start = second["case3c"].points[0]
    assert start.par[0] == pytest.approx(CASE3_DE, rel=1e-12) and start.par[1] == pytest.approx(0.268)
    truth = trim(de=CASE3_DE, phi=0.268, guess=_guess(3.2, -15.8, 175.0, 0.268),
                 check_validity=False, tol=1e-14)
    assert start.u[0, 0] == pytest.approx(truth.Ma, rel=1e-9)
    assert start.u[0, 1] * DEG == pytest.approx(truth.alpha_deg, rel=1e-9)      # -15.83 deg
    assert truth.alpha_deg == pytest.approx(-15.828, abs=1e-3)
    assert second["case3d"].points[0].u[0, 0] == pytest.approx(truth.Ma, rel=1e-9)
    assert all(p.par[0] == pytest.approx(CASE3_DE) for r in second.values() if r is not second["case3s"]
               for p in r.points)


def test_case3_second_branch_hopf_and_two_folds(second):
    c = second["case3c"]
    special = [p for p in c.labelled if p.type_name in ("HB", "LP")]
    assert [p.type_name for p in special] == ["HB", "LP", "LP"]
    assert not [p for p in second["case3d"].labelled if p.type_name in ("HB", "LP")]
    hb, lp1, lp2 = special
    t, ev = _truth_hopf()
    assert t.phi == pytest.approx(1.685, abs=1e-3)
    assert hb.par[1] == pytest.approx(t.phi, abs=1e-9)
    assert hb.u[0, 0] == pytest.approx(t.Ma, rel=1e-9)
    assert hb.u[0, 1] * DEG == pytest.approx(t.alpha_deg, abs=1e-7)
    omega = max(abs(z.imag) for z in ev if abs(z.real) < 1e-9)
    assert hb.par[10] == pytest.approx(2 * math.pi / omega, rel=1e-7)      # period 27.65 s
    folds = _truth_folds()
    assert [round(f.phi, 2) for f in folds] == [1.95, 1.90]
    for lp, f in zip((lp1, lp2), folds):
        assert lp.par[1] == pytest.approx(f.phi, abs=1e-9)
        assert lp.u[0, 0] == pytest.approx(f.Ma, rel=1e-6)   # Ma along a fold in phi: sqrt-sensitive
    # stable from phi = 0 to the Hopf point (every eigenvalue of the truth in the left half
    # plane at the start), unstable beyond it
    k = c.points.index(hb)
    assert all(p.stable for p in c.points[:k]) and not any(p.stable for p in c.points[k + 1:])
    assert all(p.stable for p in second["case3d"].points)
    a0 = _trim_at_mach(c.points[0].u[0, 0], _guess(3.2, -15.8, 175.0, 0.268))[1]
    assert np.linalg.eigvals(a0).real.max() < 0


@pytest.mark.auto07p
def test_case3_second_branch_as_stock_auto(second, tmp_path):
    if not auto07p.ensure_installed():
        pytest.skip(f"stock AUTO-07p not available: {auto07p.unavailable_reason()}")
    c_file = codegen.write_model_c(tmp_path / "abhv.c")
    seed = auto07p.run(constants_dir() / "c.case3s", c_file, workdir=tmp_path)
    for name in ("case3c", "case3d"):
        auto = [r for r in auto07p.run(constants_dir() / f"c.{name}", c_file, restart=seed.s,
                                       workdir=tmp_path).labelled_points()
                if r["type_name"] in COMPARED]
        mine = _ours_labelled(second[name])
        assert [p.type_name for p in mine] == [r["type_name"] for r in auto]
        for p, r in zip(mine, auto):
            cols = [k for k in r if k not in ("br", "pt", "ty", "type_name", "lab", "branch")]
            assert p.par[1] == pytest.approx(r[cols[0]], rel=1e-6)
            for k, col in enumerate(cols[2:6]):
                assert p.u[0, k] == pytest.approx(r[col], rel=1e-6, abs=1e-9), (p.type_name, col)


def test_case3_both_branches_in_the_summary_and_figures_md(tmp_path):
    """run_cases(only=3): summary.txt has the second branch's Hopf point and folds, the
    Case 3 figure list names its runs, the figure draws both branches."""
    from abhv_auto.study.cases import run_cases
    res = run_cases(tmp_path, only=["3"])
    assert {"case3a", "case3b", "case3s", "case3c", "case3d"} <= set(res)
    rows = [ln.split() for ln in (tmp_path / "summary.txt").read_text().splitlines()
            if ln.startswith("case3c ")]
    assert [r[3] for r in rows] == ["HB", "LP", "LP", "EP"]
    assert [round(float(r[6]), 4) for r in rows[:3]] == [1.6851, 1.9470, 1.8989]
    md = (tmp_path / "figures.md").read_text()
    row = next(ln for ln in md.splitlines() if ln.startswith("| 11 "))
    assert "c.case3c" in row and "1.685" in row and "`case3_states.png`" in row
