"""Periodic orbits (IPS = 2) through the Python runner: analytic truths
(the Hopf normal form), AUTO's demo problems, and Case 2 of the paper.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.oracle import auto07p
from abhv_auto.vehicle import codegen
from abhv_auto.study.cases import constants_dir
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
# AUTO-07p's own runs of the examples: the c. files whose published answers the tests use
GOLDEN = REPO / "tests" / "data" / "auto07p"

HOPF_NF = r"""
#include "auto_f2c.h"
/* Hopf normal form, mu = PAR(1): x' = mu x - y - x r^2, y' = x + mu y - y r^2.
 * Hopf point at mu = 0; orbits of radius sqrt(mu), period 2 pi, nontrivial
 * Floquet multiplier exp(-4 pi mu).  Starts at the equilibrium for mu = -0.2. */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    double x = u[0], y = u[1], mu = par[0], r2 = x * x + y * y;
    f[0] = mu * x - y - x * r2;
    f[1] = x + mu * y - y * r2;
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ u[0] = 0.0; u[1] = 0.0; par[0] = -0.2; return 0; }
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
"""


@pytest.fixture(scope="module")
def hopf_nf(tmp_path_factory):
    d = tmp_path_factory.mktemp("hopfnf")
    src = d / "hopfnf.c"
    src.write_text(HOPF_NF)
    eq = run("NDIM = 2, IPS = 1, ICP = [1], NMX = 50, DS = 0.05, DSMAX = 0.05, RL1 = 0.1, "
             "EPSL = 1e-10, EPSU = 1e-10, EPSS = 1e-8\n", src, name="nf.1", outdir=d)
    po = run("NDIM = 2, IPS = 2, IRS = 'HB1', ICP = [1, 11], NTST = 20, NCOL = 4, NMX = 200, "
             "DS = 0.01, DSMAX = 0.05, RL1 = 0.6, EPSL = 1e-10, EPSU = 1e-10, EPSS = 1e-8, "
             "UZR = {1: [0.05, 0.2, 0.5]}\n", src, restart=eq, name="nf.2", outdir=d)
    return eq, po


def test_hopf_normal_form_orbits_are_exact(hopf_nf):
    eq, po = hopf_nf
    hb = eq["HB1"]
    assert abs(hb.par[0]) < 1e-9
    assert hb.par[10] == pytest.approx(2 * math.pi, rel=1e-9)
    uz = po.special("UZ")
    assert [round(p.par[0], 9) for p in uz] == [0.05, 0.2, 0.5]
    for p in uz:
        mu = p.par[0]
        r = np.hypot(p.u[:, 0], p.u[:, 1])
        assert np.max(np.abs(r - math.sqrt(mu))) < 1e-8
        assert p.par[10] == pytest.approx(2 * math.pi, abs=1e-8)
        # multipliers: the trivial one first, then exp(-4 pi mu)
        assert abs(p.ev[0] - 1.0) < 1e-8
        assert abs(p.ev[1] - math.exp(-4 * math.pi * mu)) < 1e-8
        assert p.stable
    assert all(p.ibr == hb.lab for p in po.points)      # AUTO: BR = IRS label from a HB


def test_ab_periodic_branch_lp_of_cycles(tmp_path):
    run(GOLDEN / "ab/c.ab.1", EXAMPLES / "ab.c", outdir=tmp_path)
    po = run(GOLDEN / "ab/c.ab.2", EXAMPLES / "ab.c",
             restart=tmp_path / "s.ab.1", outdir=tmp_path)
    pts = [p for p in po.points if p.stable is not None]
    assert all(p.stable for p in pts[:100])                       # supercritical: stable orbits
    lp = po["LP1"]
    # the mesh-converged fold p1 = 0.10550707004 (AUTO at NTST = 100, golden b.ab.2n100,
    # known to 1e-9); ours at NTST = 20 is 2e-8 from it
    assert lp.par[0] == pytest.approx(0.10550707004, rel=2e-7)
    assert lp.par[10] > 20.0


def test_ab_ntst100_climbs_to_the_homoclinic_limit(tmp_path):
    run(GOLDEN / "ab/c.ab.1", EXAMPLES / "ab.c", outdir=tmp_path)
    po = run(GOLDEN / "ab/c.ab.2", EXAMPLES / "ab.c",
             restart=tmp_path / "s.ab.1", NTST=100, NMX=400, name="ab.2n100")
    top = max(po.points, key=lambda p: p.par[10])
    assert top.par[10] > 1000.0
    assert top.par[0] == pytest.approx(0.10550707004, rel=1e-8)


def test_lorenz_branch_reaches_period_40(tmp_path):
    run(GOLDEN / "lor/c.lor.1", EXAMPLES / "lor.c", outdir=tmp_path)
    po = run(GOLDEN / "lor/c.lor.2", EXAMPLES / "lor.c",
             restart=tmp_path / "s.lor.1", outdir=tmp_path)
    end = po.labelled[-1]
    assert end.type_name == "UZ"
    assert end.par[10] == pytest.approx(40.0, rel=1e-10)      # UZSTOP, located to 1e-11
    # r of the mesh-converged orbit (stock AUTO at NTST = 400 and 200, EPSS 1e-9:
    # 13.926557408); NTST = 20 leaves ours 7.4e-7 below it
    assert end.par[0] == pytest.approx(13.926557408, rel=7.5e-6)


# ------------------------------------------------------------------ Case 2
@pytest.fixture(scope="module")
def case2(tmp_path_factory):
    out = tmp_path_factory.mktemp("case2")
    c1 = run(constants_dir() / "c.case1a", outdir=out)
    eq = run(constants_dir() / "c.case2a", restart=c1, outdir=out)
    po = run(constants_dir() / "c.case2po", restart=eq, outdir=out)
    return out, eq, po


def _case2_hopf_reference(guess):
    """The Case 2 Hopf point by a different method: equilibria at delta_e = 12.5 deg
    parametrised by the Mach number (trim Newton), numpy eigenvalues of the model
    Jacobian, brentq on the real part of the complex pair (phugoid, omega ~ 0.006)."""
    from scipy.optimize import brentq
    from abhv_auto.vehicle.trim import default_equations, trim
    eq = default_equations()

    def point(ma):
        return trim(Ma=ma, de=12.5, guess=guess, equations=eq, check_validity=False, tol=1e-14)

    def pair_real(ma):
        t = point(ma)
        ev = np.linalg.eigvals(np.asarray(eq.func(np.asarray(t.state), np.asarray(t.par), 1)[1]))
        return min((z for z in ev if z.imag > 0), key=lambda z: abs(z.real)).real

    ma = brentq(pair_real, 7.66, 7.70, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    return ma, point(ma)


# The three folds of cycles of c.case2po, mesh-converged: the stock AUTO-07p at NTST = 200
# (and 100, the same to 11 digits), ISP = 0, EPSL = EPSU = 1e-10, EPSS = 1e-9, DSMAX = 0.01:
# (phi, period).  Ours at NTST = 50 reaches 2.9e-11 / 7.8e-10 / 2.7e-8 in phi.
CASE2_FOLDS = [(0.68031749873, 1088.3687819), (0.69128756801, 1082.2298205),
               (0.68365736834, 1085.5772252)]
CASE2_FOLD_TOL = [(3e-10, 3e-9), (8e-9, 3.4e-8), (3e-7, 4e-7)]


def test_case2_hopf_and_fold_of_cycles(case2):
    out, eq, po = case2
    hb = eq["HB1"]
    ma, ref = _case2_hopf_reference(list(hb.u[0]) + [12.5, hb.par[1]])
    # reached: 1e-15 in phi and Ma
    assert hb.par[1] == pytest.approx(ref.phi, rel=1e-13)
    assert hb.u[0, 0] == pytest.approx(ma, rel=1e-13)
    lps = po.special("LP")
    assert len(lps) == 3, "three folds of cycles on the Case 2 branch"
    for lp, (phi, period), (tol_phi, tol_period) in zip(lps, CASE2_FOLDS, CASE2_FOLD_TOL):
        assert lp.par[1] == pytest.approx(phi, rel=tol_phi)
        assert lp.par[10] == pytest.approx(period, rel=tol_period)
    # zero BP labels (the stock AUTO-07p reports more than 100 spurious ones here)
    assert not po.special("BP")
    # unstable orbits (subcritical Hopf), multipliers far beyond double range reported as logs
    assert not any(p.stable for p in po.points if p.stable is not None)
    big = max(np.max(p.ev_logabs) for p in po.points if p.ev_logabs is not None)
    assert big > 40.0


@pytest.mark.auto07p
def test_case2_lp_of_cycles_matches_stock_auto(case2, tmp_path):
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(f"stock AUTO-07p not available: {auto07p.unavailable_reason()}")
    out, eq, po = case2
    c_file = codegen.write_model_c(tmp_path / "abhv.c")
    r1 = auto07p.run(constants_dir() / "c.case1a", c_file, workdir=tmp_path)
    r2 = auto07p.run(constants_dir() / "c.case2a", c_file, restart=r1.s, workdir=tmp_path)
    r3 = auto07p.run(constants_dir() / "c.case2po", c_file, restart=r2.s, workdir=tmp_path)
    theirs = r3.labelled_points()
    auto_lp = [r["phi"] for r in theirs if r["type_name"] == "LP"]
    auto_bp = [r for r in theirs if r["type_name"] == "BP"]
    assert len(auto_bp) > 100          # the difference the issue names: AUTO's spurious BPs
    ours_lp = [p.par[1] for p in po.special("LP")]
    # The LP of cycles both engines locate cleanly (phi ~ 0.68366) agrees to 4e-8.
    common = [a for a in auto_lp if any(abs(a - o) < 1e-3 for o in ours_lp) and abs(a - 0.6837) < 1e-3]
    assert common, (auto_lp, ours_lp)
    for a in common:
        nearest = min(ours_lp, key=lambda o: abs(o - a))
        assert nearest == pytest.approx(a, rel=2e-7)


def test_case2_fine_mesh_multipliers_beyond_double_range(case2, tmp_path):
    """At NTST 400 the short-period mode gives a multiplier near exp(1.9 * 1047):
    reported as a finite log-magnitude, written to d. as such, and no false
    bifurcation from it."""
    from abhv_auto.engine.io import read_d
    out, eq, po = case2
    fine = run(constants_dir() / "c.case2po", restart=eq, outdir=tmp_path, NTST=400, NMX=15)
    logs = np.array([np.max(p.ev_logabs) for p in fine.points[1:]])
    assert np.all(np.isfinite(logs)) and logs.min() > 1500.0
    assert any(np.isinf(p.ev.real).any() for p in fine.points[1:])     # the plain value overflows
    assert not [p for p in fine.labelled if p.type_name in ("BP", "PD", "TR")]
    text = "".join(read_d(tmp_path / "d.case2po"))
    assert "overflows:  log|mu| =" in text and "Infinity" not in text and "nan" not in text.lower()
