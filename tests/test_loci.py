"""Two-parameter continuation (IPS = 1, ISW = 2) and the first Lyapunov
coefficient, against closed forms:

* cusp normal form x' = a + b x - x^3: fold curve a = -2 x^3, b = 3 x^2, CP at a = b = 0;
* Bogdanov-Takens normal form x' = y, y' = b1 + b2 x + x^2 - x y: fold curve
  b2^2 = 4 b1 and Hopf curve b1 = 0 (b2 < 0), both ending in BT at b1 = b2 = 0;
* Brusselator: Hopf curve b = 1 + a^2 for every a, omega = a;
* Bautin normal form z' = (b1 + i w) z + (b2 - 0.3) z|z|^2 - z|z|^4: Hopf curve b1 = 0,
  l1 = 2 (b2 - 0.3) / w in Kuznetsov's normalisation, GH at b2 = 0.3.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.runner import run

TAIL = """
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
"""

CUSP = r"""
#include "auto_f2c.h"
/* x' = a + b x - x^3, a = PAR(1), b = PAR(2) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{ double x = u[0]; f[0] = par[0] + par[1] * x - x * x * x; return 0; }
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ u[0] = -2.0; par[0] = -6.0; par[1] = 1.0; return 0; }
""" + TAIL

BTNF = r"""
#include "auto_f2c.h"
/* x' = y, y' = b1 + b2 x + x^2 - x y; b1 = PAR(1), b2 = PAR(2) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{ double x = u[0], y = u[1]; f[0] = y; f[1] = par[0] + par[1] * x + x * x - x * y; return 0; }
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ u[0] = 0.0; u[1] = 0.0; par[0] = 0.0; par[1] = 1.0; return 0; }
""" + TAIL

BTNF_HOPF = BTNF.replace("u[0] = 0.0; u[1] = 0.0; par[0] = 0.0; par[1] = 1.0;",
                         "u[0] = -0.5; u[1] = 0.0; par[0] = -0.75; par[1] = -1.0;")

BRUSSELATOR = r"""
#include "auto_f2c.h"
/* x' = a - (b + 1) x + x^2 y, y' = b x - x^2 y; a = PAR(1), b = PAR(2) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    double x = u[0], y = u[1], a = par[0], b = par[1];
    f[0] = a - (b + 1.0) * x + x * x * y;
    f[1] = b * x - x * x * y;
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ par[0] = 1.0; par[1] = 1.0; u[0] = 1.0; u[1] = 1.0; return 0; }
""" + TAIL

BAUTIN = r"""
#include "auto_f2c.h"
/* z' = (b1 + i w) z + c z|z|^2 - z|z|^4, c = b2 - 0.3; b1, b2, w = PAR(1..3) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    double x = u[0], y = u[1], r2 = x * x + y * y, c = par[1] - 0.3, w = par[2];
    double g = par[0] + c * r2 - r2 * r2;
    f[0] = g * x - w * y;
    f[1] = w * x + g * y;
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ u[0] = 0.0; u[1] = 0.0; par[0] = -0.5; par[1] = 0.0; par[2] = 2.0; return 0; }
""" + TAIL

TIGHT = "EPSL = 1e-10, EPSU = 1e-10, EPSS = 1e-8"


def _model(tmp_path, name, text):
    p = tmp_path / f"{name}.c"
    p.write_text(text)
    return p


def test_cusp_fold_curve_and_cusp_point(tmp_path):
    src = _model(tmp_path, "cusp", CUSP)
    one = run(f"NDIM = 1, IPS = 1, ICP = [1], NMX = 200, DS = 0.05, DSMAX = 0.1, RL1 = 10, {TIGHT}\n",
              src, name="cusp.1", outdir=tmp_path)
    lp = one["LP1"]
    assert lp.u[0, 0] == pytest.approx(-1 / math.sqrt(3), abs=1e-8)
    fold = run(f"NDIM = 1, IPS = 1, ISW = 2, IRS = {lp.lab}, ICP = [1, 2], NMX = 60, DS = -0.05, "
               f"DSMAX = 0.05, {TIGHT}, UZSTOP = {{2: 2.0}}\n", src, restart=one, name="cusp.2",
               outdir=tmp_path)
    x = np.array([p.u[0, 0] for p in fold.points])
    a = np.array([p.par[0] for p in fold.points])
    b = np.array([p.par[1] for p in fold.points])
    # every point is a fold: a = -2 x^3, b = 3 x^2, and the curve crosses x = 0
    assert np.max(np.abs(a + 2 * x ** 3)) < 1e-9
    assert np.max(np.abs(b - 3 * x ** 2)) < 1e-9
    assert x.min() < -0.5 and x.max() > 0.5
    cps = fold.special("CP")
    assert len(cps) == 1
    assert abs(cps[0].par[0]) < 1e-9 and abs(cps[0].par[1]) < 1e-9 and abs(cps[0].u[0, 0]) < 1e-8
    assert cps[0].itp == -22 and fold.special("BT") == []
    # the files carry AUTO's extended state (u, v, PAR(2)) and type code
    recs = aio.read_s(tmp_path / "s.cusp.2")
    cp_rec = [r for r in recs if r.lab == cps[0].lab][0]
    assert cp_rec.itp == -22 and cp_rec.nar == 4 and cp_rec.ndimu == 1
    assert "Cusp Function:" in (tmp_path / "d.cusp.2").read_text()


def test_bogdanov_takens_on_the_fold_curve(tmp_path):
    src = _model(tmp_path, "btnf", BTNF)
    one = run(f"NDIM = 2, IPS = 1, ICP = [1], NMX = 100, DS = 0.02, DSMAX = 0.05, RL1 = 1, {TIGHT}\n",
              src, name="bt.1", outdir=tmp_path)
    lp = one["LP1"]
    assert lp.par[0] == pytest.approx(0.25, abs=1e-9)
    fold = run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {lp.lab}, ICP = [1, 2], NMX = 80, DS = -0.02, "
               f"DSMAX = 0.05, {TIGHT}, UZSTOP = {{2: -1.0}}\n", src, restart=one, name="bt.2",
               outdir=tmp_path)
    b1 = np.array([p.par[0] for p in fold.points])
    b2 = np.array([p.par[1] for p in fold.points])
    assert np.max(np.abs(b2 ** 2 - 4 * b1)) < 1e-9
    bts = fold.special("BT")
    assert len(bts) == 1 and bts[0].itp == -21
    assert abs(bts[0].par[0]) < 1e-9 and abs(bts[0].par[1]) < 1e-8
    assert fold.special("CP") == []


def test_bogdanov_takens_ends_the_hopf_curve(tmp_path):
    src = _model(tmp_path, "btnfh", BTNF_HOPF)
    one = run(f"NDIM = 2, IPS = 1, ICP = [1], NMX = 100, DS = 0.02, DSMAX = 0.05, RL1 = 0.5, {TIGHT}\n",
              src, name="bth.1", outdir=tmp_path)
    hb = one["HB1"]
    assert abs(hb.par[0]) < 1e-9
    curves = [run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {hb.lab}, ICP = [1, 2], NMX = 100, DS = {ds}, "
                  f"DSMAX = 0.05, {TIGHT}, UZSTOP = {{2: [-2.0, 0.5]}}\n", src, restart=one,
                  name="bth.2", outdir=tmp_path) for ds in (0.02, -0.02)]
    pts = [p for c in curves for p in c.points]
    b1 = np.array([p.par[0] for p in pts])
    assert np.max(np.abs(b1)) < 1e-9          # the Hopf curve is b1 = 0
    kappa = np.array([p.u[0, 4] for p in pts])
    b2 = np.array([p.par[1] for p in pts])
    assert b2.max() > 0.49 and b2.min() < -1.99
    assert np.max(np.abs(kappa + b2)) < 1e-8  # omega^2 = -b2 (negative past BT: neutral saddles)
    bts = [p for c in curves for p in c.special("BT")]
    assert len(bts) == 1 and bts[0].itp == -31
    assert abs(bts[0].par[1]) < 1e-9


def _brusselator_l1(a: float) -> float:
    """l1 of the Brusselator at its Hopf point b = 1 + a^2 from Kuznetsov's formula
    with the exact derivatives of its one nonlinear term x^2 y (numpy eigenvectors)."""
    b = 1 + a * a
    x, y = a, b / a
    J = np.array([[b - 1, a * a], [-b, -a * a]])
    om = a

    def B(u, v):   # second derivative of x^2 y: f_xx = 2y, f_xy = 2x
        s = 2 * y * u[0] * v[0] + 2 * x * (u[0] * v[1] + u[1] * v[0])
        return np.array([s, -s])

    def C(u, v, w):   # f_xxy = 2
        s = 2 * (u[0] * v[0] * w[1] + u[0] * v[1] * w[0] + u[1] * v[0] * w[0])
        return np.array([s, -s])

    lam, V = np.linalg.eig(J)
    q = V[:, np.argmin(np.abs(lam - 1j * om))]
    q = q / np.linalg.norm(q)
    lamT, W = np.linalg.eig(J.T)
    p = W[:, np.argmin(np.abs(lamT + 1j * om))]
    p = p / np.conj(np.vdot(p, q))        # <p, q> = 1
    qb = np.conj(q)
    r = np.linalg.solve(J, B(q, qb))
    s_ = np.linalg.solve(2j * om * np.eye(2) - J, B(q, q))
    term = np.vdot(p, C(q, q, qb)) - 2 * np.vdot(p, B(q, r)) + np.vdot(p, B(qb, s_))
    return float(term.real / (2 * om))


def test_brusselator_hopf_curve_and_l1(tmp_path):
    src = _model(tmp_path, "bru", BRUSSELATOR)
    one = run(f"NDIM = 2, IPS = 1, ICP = [2], NMX = 100, DS = 0.05, DSMAX = 0.1, RL1 = 3, {TIGHT}\n",
              src, name="bru.1", outdir=tmp_path)
    hb = one["HB1"]
    assert hb.par[1] == pytest.approx(2.0, abs=1e-9)
    assert hb.l1 == pytest.approx(_brusselator_l1(1.0), rel=1e-5)
    assert hb.l1 < 0 and hb.criticality == "supercritical"
    assert "(supercritical)" in (tmp_path / "d.bru.1").read_text()
    curves = []
    for ds in (0.05, -0.05):
        curves.append(run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {hb.lab}, ICP = [2, 1], NMX = 200, "
                          f"DS = {ds}, DSMAX = 0.1, {TIGHT}, UZSTOP = {{1: [0.3, 3.0]}}\n", src,
                          restart=one, name="bru.2", outdir=tmp_path))
    pts = [p for c in curves for p in c.points]
    a = np.array([p.par[0] for p in pts])
    b = np.array([p.par[1] for p in pts])
    assert a.min() < 0.31 and a.max() > 2.99
    assert np.max(np.abs(b - 1 - a ** 2)) < 1e-9           # b = 1 + a^2 for all a
    period = np.array([p.par[10] for p in pts])
    assert np.max(np.abs(period - 2 * np.pi / a)) < 1e-7   # omega = a
    for p in pts[::25]:
        assert p.l1 == pytest.approx(_brusselator_l1(float(p.par[0])), rel=1e-4, abs=1e-7)


def test_hopf_normal_form_l1_value_and_bautin_gh(tmp_path):
    src = _model(tmp_path, "bautin", BAUTIN)
    one = run(f"NDIM = 2, IPS = 1, ICP = [1], NMX = 100, DS = 0.05, DSMAX = 0.05, RL1 = 0.2, {TIGHT}\n",
              src, name="ba.1", outdir=tmp_path)
    hb = one["HB1"]
    assert abs(hb.par[0]) < 1e-9
    # Hopf normal form with cubic coefficient c = -0.3, omega = 2: l1 = 2 c / omega
    assert hb.l1 == pytest.approx(-0.3, abs=1e-7)
    curves = [run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = {hb.lab}, ICP = [1, 2], NMX = 40, DS = {ds}, "
                  f"DSMAX = 0.05, {TIGHT}, UZSTOP = {{2: [-1.0, 1.0]}}\n", src, restart=one,
                  name="ba.2", outdir=tmp_path) for ds in (0.05, -0.05)]
    pts = [p for c in curves for p in c.points]
    b2 = np.array([p.par[1] for p in pts])
    l1 = np.array([p.l1 for p in pts])
    assert b2.max() > 0.99 and b2.min() < -0.99
    assert np.max(np.abs([p.par[0] for p in pts])) < 1e-9
    assert np.max(np.abs(l1 - (b2 - 0.3))) < 1e-6   # l1 = 2 c / omega, c = b2 - 0.3, omega = 2
    gh = [p for c in curves for p in c.special("GH")]
    assert len(gh) == 1 and gh[0].itp == -32
    assert gh[0].par[1] == pytest.approx(0.3, abs=1e-8)
    d = (tmp_path / "d.ba.2").read_text()   # the run towards b2 < 0.3, written last
    assert "GH   Function:" in d and "(supercritical)" in d


def test_c_and_python_writers_agree_on_loci(tmp_path):
    """The kernel's writer (csrc/output.c) and io.py's write the same b./s./d. bytes for
    Hopf curves (GH, l1 with its criticality) and for the l1 line of a located HB."""
    src = _model(tmp_path, "bautin", BAUTIN)
    files = {}
    for writer in ("c", "python"):
        out = tmp_path / writer
        one = run(f"NDIM = 2, IPS = 1, ICP = [1], NMX = 30, DS = 0.05, DSMAX = 0.05, RL1 = 0.2, {TIGHT}\n",
                  src, name="w.1", outdir=out, writer=writer)
        run(f"NDIM = 2, IPS = 1, ISW = 2, IRS = 'HB1', ICP = [1, 2], NMX = 20, DS = -0.05, "
            f"DSMAX = 0.05, {TIGHT}\n", src, restart=one, name="w.2", outdir=out, writer=writer)
        files[writer] = {f.name: f.read_bytes() for f in sorted(out.glob("[bsd].w.*"))}
    assert files["c"].keys() == files["python"].keys() and len(files["c"]) == 6
    for name in files["c"]:
        assert files["c"][name] == files["python"][name], name
    d1 = files["c"]["d.w.1"].decode()
    assert "Lyapunov l1  :" in d1 and "(supercritical)" in d1
    assert "GH   Function:" in files["c"]["d.w.2"].decode()


ZH_FOLD = r"""
#include "auto_f2c.h"
/* x' = a + x^2, y' = b y - z, z' = y + b z: fold curve a = 0 (x = 0), a pair b +- i
 * crosses at b = 0: zero-Hopf at a = b = 0; a = PAR(1), b = PAR(2) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    double x = u[0], y = u[1], z = u[2], a = par[0], b = par[1];
    f[0] = a + x * x; f[1] = b * y - z - y * (y * y + z * z); f[2] = y + b * z - z * (y * y + z * z);
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ u[0] = -1.0; u[1] = 0.0; u[2] = 0.0; par[0] = -1.0; par[1] = -0.5; return 0; }
""" + TAIL

HH_HOPF = r"""
#include "auto_f2c.h"
/* two oscillators, damping a (frequency 1) and b (frequency 2), cubic damping:
 * Hopf curve a = 0, double Hopf at a = b = 0; a = PAR(1), b = PAR(2) */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
    double a = par[0], b = par[1];
    double r1 = u[0] * u[0] + u[1] * u[1], r2 = u[2] * u[2] + u[3] * u[3];
    f[0] = a * u[0] - u[1] - u[0] * r1; f[1] = u[0] + a * u[1] - u[1] * r1;
    f[2] = b * u[2] - 2 * u[3] - u[2] * r2; f[3] = 2 * u[2] + b * u[3] - u[3] * r2;
    return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ for (int i = 0; i < 4; i++) u[i] = 0.0; par[0] = -0.5; par[1] = -0.5; return 0; }
""" + TAIL


def test_zero_hopf_on_a_fold_curve(tmp_path):
    src = _model(tmp_path, "zh", ZH_FOLD)
    one = run(f"NDIM = 3, IPS = 1, ICP = [1], NMX = 100, DS = 0.05, DSMAX = 0.05, RL1 = 0.5, {TIGHT}\n",
              src, name="zh.1", outdir=tmp_path)
    lp = one["LP1"]
    assert abs(lp.par[0]) < 1e-9
    curves = [run(f"NDIM = 3, IPS = 1, ISW = 2, IRS = {lp.lab}, ICP = [1, 2], NMX = 40, DS = {ds}, "
                  f"DSMAX = 0.05, {TIGHT}, UZSTOP = {{2: [-1.0, 1.0]}}\n", src, restart=one,
                  name="zh.2", outdir=tmp_path) for ds in (0.05, -0.05)]
    pts = [p for c in curves for p in c.points]
    assert max(abs(p.par[0]) for p in pts) < 1e-9 and max(p.par[1] for p in pts) > 0.99
    zh = [p for c in curves for p in c.special("ZH")]
    assert len(zh) == 1 and zh[0].itp == -23
    assert abs(zh[0].par[1]) < 1e-9
    assert [p for c in curves for p in c.special("BT") + c.special("CP")] == []


def test_double_hopf_on_a_hopf_curve(tmp_path):
    src = _model(tmp_path, "hh", HH_HOPF)
    one = run(f"NDIM = 4, IPS = 1, ICP = [1], NMX = 100, DS = 0.05, DSMAX = 0.05, RL1 = 0.2, {TIGHT}\n",
              src, name="hh.1", outdir=tmp_path)
    hb = one["HB1"]
    assert abs(hb.par[0]) < 1e-9
    assert hb.l1 == pytest.approx(-2.0, abs=1e-6)   # l1 = 2 c / omega with c = -1, omega = 1
    curves = [run(f"NDIM = 4, IPS = 1, ISW = 2, IRS = {hb.lab}, ICP = [1, 2], NMX = 40, DS = {ds}, "
                  f"DSMAX = 0.05, {TIGHT}, UZSTOP = {{2: [-1.0, 1.0]}}\n", src, restart=one,
                  name="hh.2", outdir=tmp_path) for ds in (0.05, -0.05)]
    pts = [p for c in curves for p in c.points]
    assert max(abs(p.par[0]) for p in pts) < 1e-9 and max(p.par[1] for p in pts) > 0.99
    hh = [p for c in curves for p in c.special("HH")]
    assert len(hh) == 1 and hh[0].itp == 33
    assert abs(hh[0].par[1]) < 1e-9
    assert [p for c in curves for p in c.special("GH") + c.special("ZH") + c.special("BT")] == []
