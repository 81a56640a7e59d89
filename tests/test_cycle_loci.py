"""Curves of folds (LPC), period doublings (PD) and tori (TR) of cycles (IPS = 2, ISW = 2)
on examples/cyl.c, whose loci are known in closed form (see the file's comment):

* LPC  p1 = -p2^2 / 4,    T = 2 pi / (1 + p2 / 2)
* PD   p1 = q^4 - p2 q^2, T = 2 pi / (1 + q^2)          (q = PAR(3), p2 = 1)
* TR   p1 = s^2 - p2 s,   T = 2 pi / (1 + s), angle PAR(12) = T   (s = PAR(4))

and against the stock AUTO-07p on the same constants files (c.cyl.1 .. c.cyl.8), AUTO's
two runs per locus: the starting data from the labelled LP / PD / TR (ISW = -2 in the
files, NDIM 2n / 3n), then the curve from its EP.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.runner import run
from abhv_auto.oracle import auto07p

import run_chains as chains

EX = Path(__file__).resolve().parents[1] / "examples"
CYL = EX / "cyl.c"
# (stage-1 file, stage-2 file, the second parameter's index, its UZ values, the closed form)
LOCI = {
    "LPC": (3, 4, 2, [1.2, 1.4, 1.6], lambda p2: (-p2 * p2 / 4, 2 * math.pi / (1 + p2 / 2))),
    "PD": (5, 6, 3, [0.95, 1.0, 1.05], lambda q: (q ** 4 - q * q, 2 * math.pi / (1 + q * q))),
    "TR": (7, 8, 4, [1.3, 1.5, 1.7], lambda s: (s * s - s, 2 * math.pi / (1 + s))),
}


@pytest.fixture(scope="module")
def periodic(tmp_path_factory):
    out = tmp_path_factory.mktemp("cyl")
    one = run(EX / "c.cyl.1", CYL, outdir=out)
    two = run(EX / "c.cyl.2", CYL, restart=one, outdir=out)
    return out, two


def _curve(periodic, kind):
    out, two = periodic
    s1, s2, _, _, _ = LOCI[kind]
    start = run(EX / f"c.cyl.{s1}", CYL, restart=two, outdir=out)
    curve = run(EX / f"c.cyl.{s2}", CYL, restart=start, outdir=out)
    return start, curve


def test_the_periodic_branch_has_lpc_pd_tr_where_the_closed_form_says(periodic):
    _, two = periodic
    lp, pd, tr = two["LP1"], two["PD1"], two["TR1"]
    assert lp.par[0] == pytest.approx(-0.25, abs=1e-10)
    assert pd.par[0] == pytest.approx(0.9 ** 4 - 0.81, abs=1e-10)
    assert tr.par[0] == pytest.approx(1.44 - 1.2, abs=1e-10)
    assert tr.par[11] == pytest.approx(2 * math.pi / 2.2, abs=1e-9)   # the torus angle


@pytest.mark.parametrize("kind", sorted(LOCI))
def test_starting_data_then_the_curve_match_the_closed_form(periodic, kind):
    out, _ = periodic
    s1, s2, ip, uz, exact = LOCI[kind]
    start, curve = _curve(periodic, kind)
    k = 3 if kind == "TR" else 2
    # stage 1: five points at the fixed orbit, the last an EP of the locus type
    assert len(start.points) == 5
    ep = start.labelled[-1]
    assert ep.lab == 8 and ep.itp == 9 + 10 * {"LPC": 5, "PD": 7, "TR": 8}[kind]
    assert {p.par[0] for p in start.points} == {ep.par[0]}
    rec = list(aio.read_s(out / f"s.cyl.{s1}"))[-1]
    assert rec.isw == -2 and rec.ndimu == 6 and np.asarray(rec.u).shape == (81, 6 * k)
    assert rec.icp == {"LPC": [1, 11, 16, 15], "PD": [1, 11, 15], "TR": [1, 11, 12, 15]}[kind]
    norm = 15 if kind == "LPC" else 14   # PAR(NPAR+2) / PAR(NPAR+1), NPAR = 14: int <v, v> (+ theta^2)
    assert ep.par[norm] > 0
    # stage 2: every point on the closed-form curve, the UZ points where they belong
    for p in curve.points:
        p1, period = exact(p.par[ip - 1])
        assert p.par[0] == pytest.approx(p1, abs=1e-8), p.ntot
        assert p.par[10] == pytest.approx(period, rel=1e-8), p.ntot
        if kind == "TR":
            assert p.par[11] == pytest.approx(period, rel=1e-8)   # angle = T on this problem
        assert p.par[norm] == pytest.approx(ep.par[norm], rel=1e-12)   # the norm stays fixed
    uzs = curve.special("UZ")
    assert [round(p.par[ip - 1], 9) for p in uzs] == uz
    for p, v in zip(uzs, uz):
        assert p.par[0] == pytest.approx(exact(v)[0], abs=1e-9)
    rec = list(aio.read_s(out / f"s.cyl.{s2}"))[0]
    assert rec.isw == 2 and np.asarray(rec.u).shape[1] == 6 * k
    # the Floquet multipliers of u along the curve show the bifurcation: a second +1 (LPC),
    # a -1 (PD), a pair e^{+-i phi} with phi = PAR(12) (TR)
    for p in uzs:
        mu = np.asarray(p.ev)
        assert len(mu) == 6
        if kind == "LPC":   # a Jordan block: the discrete pair splits by sqrt(error), 2e-5
            assert np.sort(np.abs(mu - 1))[1] < 1e-4
        elif kind == "PD":
            assert abs(mu[0] - 1) < 1e-8 and np.min(np.abs(mu + 1)) < 1e-7
        else:
            z = np.exp(1j * p.par[11])
            assert np.min(np.abs(mu - z)) < 1e-7 and np.min(np.abs(mu - z.conjugate())) < 1e-7


def test_a_point_of_the_curve_restarts_the_curve(periodic, tmp_path):
    _, curve = _curve(periodic, "PD")
    again = run(EX / "c.cyl.6", CYL, restart=curve, outdir=tmp_path, IRS="UZ2", NMX=8,
                UZR={3: [1.02]})
    uz = again.special("UZ")
    assert uz and uz[0].par[2] == pytest.approx(1.02, abs=1e-12)
    assert uz[0].par[0] == pytest.approx(1.02 ** 4 - 1.02 ** 2, abs=1e-9)


def test_isw2_needs_a_special_point_and_isw3_says_so(periodic, tmp_path):
    _, two = periodic
    with pytest.raises(AbhvAutoError, match="not a fold .LP., period doubling .PD. or torus"):
        run(EX / "c.cyl.3", CYL, restart=two, outdir=tmp_path, IRS="EP1")
    with pytest.raises(AbhvAutoError, match="ISW = 3 with IPS = 2 is not supported"):
        run(EX / "c.cyl.3", CYL, restart=two, outdir=tmp_path, ISW=3)


def test_auto07p_parsers_read_the_locus_files(periodic, auto_parsers):
    parseB, parseS = auto_parsers
    out, _ = periodic
    _curve(periodic, "TR")
    sols = parseS.parseS(str(out / "s.cyl.7"))
    # AUTO's NDIM is the user's (NDIMU); the record holds the 18 columns of (u, vr, vi)
    assert len(sols) == 1 and sols[0]["NDIM"] == 6 and sols[0]["ISW"] == -2
    assert len(sols[0].coordnames) == 18 and sols[0]["PAR(15)"] > 0   # the norm, PAR(NPAR+1)
    sols = parseS.parseS(str(out / "s.cyl.8"))
    assert [s["LAB"] for s in sols] == [9, 10, 11, 12]
    assert sols[1]["PAR(4)"] == pytest.approx(1.5) and sols[1]["PAR(1)"] == pytest.approx(0.75)
    b = parseB.parseB(str(out / "b.cyl.8"))
    assert len(b.getLabels()) == 4


# ------------------------------------------------------------------- the stock AUTO-07p

@pytest.fixture(scope="module")
def auto_runs(tmp_path_factory):
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")
    return chains.auto("cyl", CYL, {1: None, 2: 1, 3: 2, 4: 3, 5: 2, 6: 5, 7: 2, 8: 7},
                       tmp_path_factory.mktemp("auto"))


@pytest.mark.auto07p
@pytest.mark.parametrize("kind", sorted(LOCI))
def test_curves_agree_with_the_stock_auto07p(periodic, auto_runs, kind):
    s1, s2, ip, uz, exact = LOCI[kind]
    _, curve = _curve(periodic, kind)
    theirs = [p for p in auto07p.labelled_points(auto_runs[s2].b) if p["type_name"] == "UZ"]
    ours = curve.special("UZ")
    assert len(theirs) == len(ours) == len(uz)
    for a, p in zip(theirs, ours):
        assert a["lab"] == p.lab
        assert a[f"PAR({ip})"] == pytest.approx(p.par[ip - 1], abs=1e-6)
        assert a["PAR(1)"] == pytest.approx(p.par[0], abs=1e-6)
        assert a["PERIOD"] == pytest.approx(p.par[10], rel=1e-6)


@pytest.mark.auto07p
def test_our_curve_from_auto07p_starting_data(auto_runs, tmp_path):
    """AUTO's own stage-1 s. file (its null function, its norm) restarts our LPC curve."""
    curve = run(EX / "c.cyl.4", CYL, restart=auto_runs[3].s, outdir=tmp_path)
    uzs = curve.special("UZ")
    assert [round(p.par[1], 9) for p in uzs] == [1.2, 1.4, 1.6]
    for p in uzs:
        assert p.par[0] == pytest.approx(-p.par[1] ** 2 / 4, abs=1e-9)
    rec = list(aio.read_s(auto_runs[3].s))[-1]
    assert curve.points[0].par[15] == pytest.approx(rec.par[15], rel=1e-12)   # AUTO's norm kept


@pytest.mark.auto07p
def test_auto07p_continues_our_starting_data(periodic, auto_runs, tmp_path):
    """The stock AUTO-07p restarts from our stage-1 s. file (NPARI tells it where the
    internal parameters are) and computes the same PD curve."""
    out, _ = periodic
    _curve(periodic, "PD")
    r = auto07p.run(EX / "c.cyl.6", CYL, name="cyl.6", restart=out / "s.cyl.5")
    try:
        theirs = [p for p in r.labelled_points() if p["type_name"] == "UZ"]
    finally:
        shutil.rmtree(r.rundir, ignore_errors=True)
    assert [round(p["PAR(3)"], 6) for p in theirs] == [0.95, 1.0, 1.05]
    for p in theirs:
        assert p["PAR(1)"] == pytest.approx(p["PAR(3)"] ** 4 - p["PAR(3)"] ** 2, abs=1e-6)


def test_c_and_python_writers_agree_on_cycle_loci(tmp_path):
    """The kernel's writer (csrc/output.c) and io.py's write the same b./s./d. bytes for
    the starting data and the curve (extended NDIM, NPARI, the locus type codes)."""
    files = {}
    for writer in ("c", "python"):
        out = tmp_path / writer
        one = run(EX / "c.cyl.1", CYL, outdir=out, writer=writer)
        two = run(EX / "c.cyl.2", CYL, restart=one, outdir=out, writer=writer)
        three = run(EX / "c.cyl.3", CYL, restart=two, outdir=out, writer=writer)
        run(EX / "c.cyl.4", CYL, restart=three, outdir=out, writer=writer, NMX=12)
        files[writer] = {f.name: f.read_bytes() for f in sorted(out.glob("[bsd].cyl.*"))}
    assert files["c"].keys() == files["python"].keys() and len(files["c"]) == 12
    for name in files["c"]:
        assert files["c"][name] == files["python"][name], name
    head = files["c"]["s.cyl.4"].decode().splitlines()[0].split()
    assert head[2] == "-54" and head[11:13] == ["16", "2"]   # UZ on an LPC curve; NPAR, NPARI


def test_cli_runs_both_stages(periodic, tmp_path):
    import subprocess
    import sys
    out, _ = periodic
    env = dict(__import__("os").environ)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = src + (":" + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    for k, restart in ((5, out / "s.cyl.2"), (6, tmp_path / "s.cyl.5")):
        p = subprocess.run([sys.executable, "-m", "abhv_auto", "run", str(EX / f"c.cyl.{k}"),
                            "-e", str(CYL), "-s", str(restart), "-o", str(tmp_path)],
                           capture_output=True, text=True, env=env, timeout=300)
        assert p.returncode == 0, p.stderr
    rows = [r for r in aio.read_s(tmp_path / "s.cyl.6") if r.itp == -74]
    assert [round(r.par[2], 9) for r in rows] == [0.95, 1.0, 1.05]


# ------------------------------------------------- a generic problem: the Rossler system

ROS = EX / "ros.c"


def test_rossler_pd_curve_points_are_period_doublings(tmp_path):
    """Every UZ of the PD curve in (a, c) is where the one-parameter branch at that c has
    its period doubling (a Floquet multiplier through -1), found independently."""
    one = run(EX / "c.ros.1", ROS, outdir=tmp_path)
    two = run(EX / "c.ros.2", ROS, restart=one, outdir=tmp_path)
    start = run(EX / "c.ros.3", ROS, restart=two, outdir=tmp_path)
    curve = run(EX / "c.ros.4", ROS, restart=start, outdir=tmp_path)
    uzs = curve.special("UZ")
    assert [round(p.par[2], 9) for p in uzs] == [3.8, 3.5, 3.0]
    for p in uzs[:2]:
        c = p.par[2]
        e1 = run(EX / "c.ros.1", ROS, outdir=tmp_path, name="r1", PAR={3: c})
        e2 = run(EX / "c.ros.2", ROS, restart=e1, outdir=tmp_path, name="r2", PAR={3: c},
                 RL1=0.6, NMX=400)
        pd = e2.special("PD")
        assert pd, c
        assert pd[0].par[0] == pytest.approx(p.par[0], abs=1e-7)
        assert pd[0].par[10] == pytest.approx(p.par[10], rel=1e-7)


@pytest.mark.auto07p
def test_rossler_pd_curve_agrees_with_the_stock_auto07p(tmp_path):
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")
    ours = chains.ours("ros", ROS, (1, 2, 3, 4), tmp_path)
    theirs = chains.auto("ros", ROS, {1: None, 2: 1, 3: 2, 4: 3}, tmp_path)
    a = [p for p in auto07p.labelled_points(theirs[4].b) if p["type_name"] == "UZ"]
    b = ours[4].special("UZ")
    assert len(a) == len(b) == 3
    for x, y in zip(a, b):
        assert x["PAR(3)"] == pytest.approx(y.par[2], abs=1e-6)
        assert x["PAR(1)"] == pytest.approx(y.par[0], rel=1e-6)
        assert x["PERIOD"] == pytest.approx(y.par[10], rel=1e-6)


@pytest.mark.auto07p
@pytest.mark.parametrize("kind", sorted(LOCI))
def test_our_starting_data_from_auto07p_periodic_records(auto_runs, tmp_path, kind):
    """AUTO's own LP / PD / TR records of the periodic branch start our two runs."""
    s1, s2, ip, uz, exact = LOCI[kind]
    start = run(EX / f"c.cyl.{s1}", CYL, restart=auto_runs[2].s, outdir=tmp_path)
    curve = run(EX / f"c.cyl.{s2}", CYL, restart=start, outdir=tmp_path)
    uzs = curve.special("UZ")
    assert [round(p.par[ip - 1], 9) for p in uzs] == uz
    for p, v in zip(uzs, uz):
        assert p.par[0] == pytest.approx(exact(v)[0], abs=1e-9)
