"""Continuation of branch points of equilibria (IPS = 1, ISW = 2 and 3, csrc/cont_bploci.c)
against closed forms, the defining equations evaluated in numpy, and the stock AUTO-07p.

The problems are examples/bpsym.c (a symmetric pitchfork family: BP curve p1 = p2^2 - p2,
LP on it at p2 = 1/2) and examples/bpgen.c (a generic transcritical family: BP curve
p2 = p3 = s, p1 = s^2 - 0.15 s in three parameters, LP at s = 0.075); see their headers.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.runner import run
from abhv_auto.oracle import auto07p

EX = Path(__file__).resolve().parents[1] / "examples"
SYM, GEN = EX / "bpsym.c", EX / "bpgen.c"
TIGHT = "EPSL = 1e-10, EPSU = 1e-10, EPSS = 1e-8"
M = np.array([[1.0, 0.5], [-0.2, 1.0]])


def ab(u):
    x, y = u[0], u[1]
    return x + 0.4 * y, y - 0.3 * x + 0.2 * x * x


def f_gen(u, p):
    """examples/bpgen.c in numpy (p = PAR(1..3))."""
    a, b = ab(u)
    g1 = (p[0] - p[2] ** 2) * a - a * a + p[1] - p[2] + 0.3 * a * b
    g2 = -b + 0.5 * p[1] + 0.2 * a * a
    return M @ np.array([g1, g2])


def _one(src, name, tmp_path, ndim_par):
    return run(f"NDIM = 2, IPS = 1, ICP = [1], NMX = 40, DS = 0.05, DSMAX = 0.2, RL0 = -2, RL1 = 2, "
               f"NPAR = {ndim_par}, {TIGHT}\n", src, name=name, outdir=tmp_path)


def test_symmetric_bp_curve_in_two_parameters(tmp_path):
    one = _one(SYM, "sym.1", tmp_path, 2)
    bp = one["BP1"]
    assert bp.par[0] == pytest.approx(0.2 ** 2 - 0.2, abs=1e-9)
    curve = run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {bp.lab}, ICP = [1, 2], NMX = 100, DS = -0.05, "
                f"DSMAX = 0.1, RL0 = -3, RL1 = 1, {TIGHT}, UZR = {{2: 1.0}}\n", SYM, restart=one,
                name="sym.2", outdir=tmp_path)
    p1 = np.array([p.par[0] for p in curve.points])
    p2 = np.array([p.par[1] for p in curve.points])
    u = np.array([p.u[0] for p in curve.points])          # extended state: u, psi, p2, b
    a, b = ab(u[:, :2].T)
    assert np.max(np.abs(p1 - (p2 ** 2 - p2))) < 1e-9      # the closed-form BP curve
    assert np.max(np.abs(a)) < 1e-9 and np.max(np.abs(b - p2)) < 1e-9
    assert np.max(np.abs(u[:, 4] - p2)) < 1e-12            # U(2n+1) = PAR(ICP(2))
    assert np.max(np.abs(u[:, 5])) < 1e-9                   # b = 0: genuine BPs all along
    assert np.max(np.abs(np.hypot(u[:, 2], u[:, 3]) - 1)) < 1e-12
    # psi is the left null vector of F_u: psi^T M ~ e1^T (g_u has a zero first row there)
    lhs = u[:, 2:4] @ M
    assert np.max(np.abs(lhs[:, 1])) < 1e-9
    assert p2.min() < 0.3 and p2.max() > 1.2
    lps = curve.special("LP")
    assert len(lps) == 1 and lps[0].itp == 12
    assert lps[0].par[0] == pytest.approx(-0.25, abs=1e-10)
    assert lps[0].par[1] == pytest.approx(0.5, abs=1e-6)
    uz = curve.special("UZ")
    assert len(uz) == 1 and uz[0].itp == -14 and abs(uz[0].par[0]) < 1e-9
    assert curve.points[-1].itp == 19
    # AUTO's s. layout: NDIM 2n + 2 values, NDIMU n, ISW 2, ICP (1, 2)
    rec = [r for r in aio.read_s(tmp_path / "s.sym.2") if r.lab == lps[0].lab][0]
    assert rec.itp == 12 and rec.nar == 7 and rec.ndimu == 2 and rec.isw == 2
    assert list(rec.icp) == [1, 2]
    assert "Fold Function:" in (tmp_path / "d.sym.2").read_text()


def test_generic_bp_curve_in_three_parameters(tmp_path):
    one = _one(GEN, "gen.1", tmp_path, 3)
    bp = one["BP1"]
    assert bp.par[0] == pytest.approx(0.25 - 0.075, abs=1e-9)
    curve = run(f"NDIM = 2, IPS = 1, ISW = 3, IRS = {bp.lab}, ICP = [1, 2, 3], NMX = 100, DS = -0.05, "
                f"DSMAX = 0.1, RL0 = -3, RL1 = 1, {TIGHT}, UZR = {{3: -0.5}}\n", GEN, restart=one,
                name="gen.3", outdir=tmp_path)
    par = np.array([p.par[:3] for p in curve.points])
    u = np.array([p.u[0] for p in curve.points])           # u, psi, p2, p3
    s = par[:, 2]
    a, b = ab(u[:, :2].T)
    assert np.max(np.abs(par[:, 1] - s)) < 1e-9
    assert np.max(np.abs(par[:, 0] - (s ** 2 - 0.15 * s))) < 1e-9
    assert np.max(np.abs(a)) < 1e-9 and np.max(np.abs(b - s / 2)) < 1e-9
    assert np.max(np.abs(u[:, 4] - par[:, 1])) < 1e-12 and np.max(np.abs(u[:, 5] - s)) < 1e-12
    # ISW = 3 keeps b = 0: F(u, p) = 0 exactly
    assert max(np.max(np.abs(f_gen(ui[:2], pi))) for ui, pi in zip(u, par)) < 1e-9
    lps = curve.special("LP")
    assert len(lps) == 1 and lps[0].itp == 12
    assert lps[0].par[0] == pytest.approx(-0.075 ** 2, abs=1e-10)
    assert lps[0].par[2] == pytest.approx(0.075, abs=1e-6)
    uz = curve.special("UZ")
    assert len(uz) == 1 and uz[0].par[0] == pytest.approx(0.25 + 0.075, abs=1e-9)
    assert curve.points[0].ibr == 1   # ISW = 3 keeps the restart's branch number, as AUTO does
    rec = aio.read_s(tmp_path / "s.gen.3")[-1]
    assert rec.isw == 3 and list(rec.icp) == [1, 2, 3] and rec.nar == 7


def _fd(fun, x, h=1e-6):
    cols = []
    for j in range(len(x)):
        e = np.zeros(len(x))
        e[j] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.array(cols).T


def test_generic_problem_in_two_parameters_follows_the_unfolding(tmp_path):
    """ISW = 2 at a generic BP: F + b psi = 0, F_u^T psi = 0, psi^T F_p1 = 0, |psi| = 1 with
    b free, checked at every point in numpy; b leaves 0 (no BPs of F itself off the start)."""
    one = _one(GEN, "gen.1", tmp_path, 3)
    curve = run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {one['BP1'].lab}, ICP = [1, 2], NMX = 30, "
                f"DS = 0.05, DSMAX = 0.1, {TIGHT}\n", GEN, restart=one, name="gen.2",
                outdir=tmp_path)
    worst = 0.0
    bs = []
    for p in curve.points:
        v = p.u[0]
        x, psi, b = v[:2], v[2:4], v[5]
        par = np.array(p.par[:3])
        assert v[4] == pytest.approx(par[1], abs=1e-12)
        fu = _fd(lambda z: f_gen(z, par), x)
        fp1 = _fd(lambda q: f_gen(x, np.array([q[0], par[1], par[2]])), np.array([par[0]]))[:, 0]
        res = np.concatenate([f_gen(x, par) + b * psi, fu.T @ psi, [psi @ psi - 1, psi @ fp1]])
        worst = max(worst, float(np.max(np.abs(res))))
        bs.append(b)
    assert worst < 1e-8
    assert abs(bs[0]) < 1e-9 and max(abs(b) for b in bs) > 0.1


def test_restart_from_a_point_of_a_bp_curve(tmp_path):
    one = _one(SYM, "sym.1", tmp_path, 2)
    first = run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {one['BP1'].lab}, ICP = [1, 2], NMX = 60, "
                f"DS = -0.05, DSMAX = 0.1, RL1 = 1, {TIGHT}, UZR = {{2: 1.0}}\n", SYM, restart=one,
                name="sym.2", outdir=tmp_path)
    uz = first["UZ1"]
    again = run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {uz.lab}, ICP = [1, 2], NMX = 5, DS = 0.05, "
                f"DSMAX = 0.1, {TIGHT}\n", SYM, restart=first, name="sym.3", outdir=tmp_path)
    p1 = np.array([p.par[0] for p in again.points])
    p2 = np.array([p.par[1] for p in again.points])
    assert len(p1) == 5 and np.max(np.abs(p1 - (p2 ** 2 - p2))) < 1e-9
    assert again.points[0].par[1] == pytest.approx(1.0, abs=1e-9)


def test_isw3_needs_a_branch_point(tmp_path):
    one = run(f"NDIM = 2, IPS = 1, ICP = [1], NMX = 10, DS = 0.05, NPAR = 3, {TIGHT}\n", GEN,
              name="gen.1", outdir=tmp_path)
    with pytest.raises(AbhvAutoError) as err:
        run(f"NDIM = 2, IPS = 1, ISW = 3, IRS = {one.points[-1].lab}, ICP = [1, 2, 3], NMX = 5\n", GEN,
            restart=one, name="gen.bad", outdir=tmp_path)
    msg = str(err.value)
    assert "not supported" not in msg and "BP" in msg
    with pytest.raises(AbhvAutoError) as err:
        run(f"NDIM = 2, IPS = 1, ISW = 3, IRS = 2, ICP = [1, 2], NMX = 5\n", GEN,
            restart=_one(GEN, "gen.1b", tmp_path, 3), name="gen.bad2", outdir=tmp_path)
    assert "3 continuation parameters" in str(err.value)


@pytest.mark.auto07p
@pytest.mark.skipif(not auto07p.available(), reason="stock AUTO-07p (Debian auto-07p) missing")
def test_stock_auto07p_gives_the_same_bp_curve_labels(tmp_path):
    """bpgen in two parameters (b != 0, no closed form): the UZ points of both engines."""
    c1 = EX / "c.bpgen.1"
    c3 = EX / "c.bpgen.3"
    a1 = auto07p.run(c1, GEN, workdir=tmp_path / "auto", name="bpgen.1")
    a3 = auto07p.run(c3, GEN, restart=a1.s, workdir=tmp_path / "auto", name="bpgen.3")
    o1 = run(c1, GEN, name="bpgen.1", outdir=tmp_path / "ours")
    o3 = run(c3, GEN, restart=o1, name="bpgen.3", outdir=tmp_path / "ours")
    theirs = [r for r in aio.read_s(a3.s) if r.itp == -14]
    ours = o3.special("UZ")
    assert len(theirs) == len(ours) == 2
    for r, p in zip(theirs, ours):
        assert np.asarray(r.u).ravel()[:2] == pytest.approx(p.u[0, :2], rel=1e-6, abs=1e-8)
        assert np.asarray(r.par)[:3] == pytest.approx(p.par[:3], rel=1e-6, abs=1e-8)
        # the unfolding b and psi too (psi's sign is a convention; both pick the same here)
        assert np.asarray(r.u).ravel()[2:6] == pytest.approx(p.u[0, 2:6], rel=1e-6, abs=1e-8)
