"""Equilibria and periodic orbits as AUTO-07p runs them on models we were not tuned on
(issue 22), one test (or a few) per defect class, each on a problem of its own in examples/
with a closed form where one exists.  The stock AUTO-07p's labels for the same constants
files are compared by `make compare` (jobs named in each section)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine.constants import ConstantsError, parse_constants
from abhv_auto.engine.runner import run

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"


# ---------------------------------------------------------------- class 7 (job fold0)
# NTST = 0 and NCOL = 0 in the constants of an equilibrium run: AUTO ignores them.

def test_equilibrium_run_with_ntst_and_ncol_zero_runs_to_the_exact_fold(tmp_path):
    res = run(EX / "c.fold0", EX / "fold0.c", outdir=tmp_path)
    (lp,) = [p for p in res.labelled if p.itp % 10 == 2]
    assert abs(lp.par[0]) < 1e-10 and abs(np.ravel(lp.u)[0]) < 1e-5   # p - x^2: p = x = 0
    (x,) = np.ravel(res.points[-1].u)
    assert abs(res.points[-1].par[0] - x * x) < 1e-9              # on p = x^2 after the fold


@pytest.mark.parametrize("key, value", [("NTST", 0), ("NCOL", 0)])
def test_periodic_run_still_refuses_an_empty_mesh(key, value):
    text = f"NDIM = 2, IPS = 2, ICP = [1], {key} = {value}\n"
    with pytest.raises(ConstantsError, match=rf"{key}.*IPS = 2"):
        parse_constants(text)


# ---------------------------------------------------------- class 8 (jobs fold0.2, cyl.9)
# An ordinary run (ISW = 1) from a point of a two-parameter curve: AUTO takes the state
# part of the record (the first NDIM values of each point).

def test_equilibria_restart_from_a_point_of_a_fold_curve(tmp_path):
    run(EX / "c.fold0", EX / "fold0.c", outdir=tmp_path)
    curve = run(EX / "c.fold0.2", EX / "fold0.c", restart=tmp_path / "s.fold0", outdir=tmp_path)
    uz = [p for p in curve.labelled if p.lab == 4]
    assert uz and abs(uz[0].par[1] - 1.0) < 1e-9 and abs(uz[0].par[0] + 0.25) < 1e-9
    res = run(EX / "c.fold0.3", EX / "fold0.c", restart=tmp_path / "s.fold0.2", outdir=tmp_path)
    for p in res.points:                                   # p2 = 1: p1 = x^2 - x
        (x,) = np.ravel(p.u)
        assert abs(p.par[1] - 1.0) < 1e-12 and abs(p.par[0] - (x * x - x)) < 1e-9
    (uz,) = [p for p in res.labelled if abs(p.itp) % 10 == 4]     # UZR p1 = 0.75: x = 1.5 or -0.5
    (x,) = np.ravel(uz.u)
    assert abs(uz.par[0] - 0.75) < 1e-9 and min(abs(x - 1.5), abs(x + 0.5)) < 1e-9


def test_cycles_restart_from_a_point_of_a_period_doubling_curve(tmp_path):
    """cyl's PD curve (records of 2 NDIM = 12 components); from its UZ at q = 1 (p1 = 0,
    p2 = 1, rho = 1) the ordinary run follows p1 = rho^2 - rho, T = 2 pi / (1 + rho) to the
    fold of cycles at p1 = -1/4, rho = 1/2."""
    prev = None
    for i in (1, 2, 5, 6):                  # equilibria, cycles, PD starting data, PD curve
        run(EX / f"c.cyl.{i}", EX / "cyl.c", restart=prev, outdir=tmp_path)
        prev = tmp_path / f"s.cyl.{i}"
    res = run(EX / "c.cyl.9", EX / "cyl.c", restart=tmp_path / "s.cyl.6", outdir=tmp_path)
    for p in res.points[1:]:
        rho = p.umax[0] ** 2
        assert abs(p.par[0] - (rho * rho - rho)) < 1e-6
        assert abs(p.par[10] - 2 * math.pi / (1 + rho)) < 1e-6
    (lpc,) = [p for p in res.labelled if p.itp % 10 == 5]
    assert abs(lpc.par[0] + 0.25) < 1e-8 and abs(lpc.umax[0] - math.sqrt(0.5)) < 1e-6
    assert abs(lpc.par[10] - 2 * math.pi / 1.5) < 1e-8


# ------------------------------------------------------------------- class 4 (job fold0.4)
# A UZSTOP (or UZR) equal to the start value of its parameter on an ISW = 2 curve: the
# re-corrected start sits a roundoff from that zero, and it must not fire on the first step.

def test_fold_curve_does_not_stop_at_a_uzstop_equal_to_its_start_value(tmp_path):
    run(EX / "c.fold0", EX / "fold0.c", outdir=tmp_path)
    res = run(EX / "c.fold0.4", EX / "fold0.c", restart=tmp_path / "s.fold0", outdir=tmp_path)
    uz = [p for p in res.labelled if abs(p.itp) % 10 == 4]
    assert len(uz) == 1 and abs(uz[0].par[1] + 1.5) < 1e-9          # the UZSTOP p2 = -1.5
    assert abs(uz[0].par[0] + 1.5 ** 2 / 4) < 1e-9                   # p1 = -p2^2 / 4
    assert len(res.points) > 10


def test_hopf_curve_does_not_stop_at_a_uzstop_equal_to_its_start_value(tmp_path):
    """ab's Hopf curve from its HB at p3 = 2 (stpnt's value), UZSTOP p3 = 2 and 4: AUTO
    follows the curve to RL1 (p1 = 0.15) at its 11th point."""
    gold = ROOT / "tests" / "data" / "auto07p" / "ab"
    run(gold / "c.ab.1", EX / "ab.c", outdir=tmp_path)
    text = (gold / "c.ab.4").read_text().replace("DS  = -0.01", "DS = 0.01")
    text = text.replace("UZSTOP = {3: [0.5, 4.0]}", "UZSTOP = {3: [2.0, 4.0]}")
    assert "DS = 0.01" in text and "[2.0, 4.0]" in text
    (tmp_path / "c.ab.4u").write_text(text)
    res = run(tmp_path / "c.ab.4u", EX / "ab.c", restart=tmp_path / "s.ab.1", outdir=tmp_path)
    assert not [p for p in res.labelled if abs(p.itp) % 10 == 4]
    assert len(res.points) == 11 and abs(res.points[-1].par[0] - 0.15) < 2e-3


# ------------------------------------------------------------------ class 5 (job bp2.stop)
# STOP counts per branch (AUTO): bp2 (examples/bp2.c: a = x + 0.4 y - 0.1 p and
# b = y - 0.3 x + 0.2 x^2 + 0.05 p, g = (a (p - a), b (p - 1 - b^2))) with STOP = ['UZ1'],
# UZR p = +-0.5, MXBF = 10: the primary branch a = b = 0 stops at p = 0.5 (before its pitchfork),
# and the branch a = p switched at the transcritical p = 0 stops in each direction at its
# own first UZ, p = -0.5 and p = 0.5 (the stock AUTO-07p the same).

def _ab(p):
    x, y = np.ravel(p.u)[:2]
    return x + 0.4 * y - 0.1 * p.par[0], y - 0.3 * x + 0.2 * x * x + 0.05 * p.par[0]


def test_stop_counts_restart_on_every_branch(tmp_path):
    # c.bp2.stop has UZR p = 0.5 only (so the job's labels do not depend on which
    # direction of branch 2 goes first, a convention); here both values
    text = (EX / "c.bp2.stop").read_text().replace("UZR={1: [0.5]}", "UZR={1: [0.5, -0.5]}")
    assert "[0.5, -0.5]" in text
    (tmp_path / "c.bp2.stop").write_text(text)
    res = run(tmp_path / "c.bp2.stop", EX / "bp2.c", outdir=tmp_path)
    uz = [p for p in res.labelled if abs(p.itp) % 10 == 4]
    assert [(p.ibr, round(p.par[0], 6)) for p in uz if p.ibr == 1] == [(1, 0.5)]
    second = sorted(round(p.par[0], 6) for p in uz if p.ibr == 2)
    assert second == [-0.5, 0.5]
    for p in uz:
        a, b = _ab(p)
        assert abs(b) < 1e-7 and abs(a - (0.0 if p.ibr == 1 else p.par[0])) < 1e-7
    # both directions of branch 2 end at their UZ, not at NMX or a bound
    assert not [p for p in res.labelled if p.ibr == 2 and p.itp == 9]


# ------------------------------------------------------- class 2 (jobs pdreal.1, pdreal.2)
# A period doubling where a complex pair of multipliers turns real (at p1 = k^2 = 0.25) and
# one of them leaves the unit circle through -1 (at p1 = k^2 + q^2 = 0.2525) within one
# step: examples/pdreal.c, z multipliers -exp((-q +- sqrt(p1 - k^2)) 2 pi).

def test_period_doubling_where_a_complex_pair_turns_real_within_a_step(tmp_path):
    run(EX / "c.pdreal.1", EX / "pdreal.c", outdir=tmp_path)
    res = run(EX / "c.pdreal.2", EX / "pdreal.c", restart=tmp_path / "s.pdreal.1",
              outdir=tmp_path)
    (pd,) = [p for p in res.labelled if p.itp % 10 == 7]
    assert abs(pd.par[0] - 0.2525) < 1e-8                    # k^2 + q^2, k = 0.5, q = 0.05
    assert abs(pd.umax[0] - math.sqrt(0.2525)) < 1e-6        # r^2 = p1 on the cycles
    assert abs(pd.par[10] - 2 * math.pi) < 1e-8
    # the step that holds the PD starts where the pair is still complex
    k = res.points.index(pd)
    before = [p for p in res.points[:k] if p.itp == 0][-1]
    assert before.par[0] < 0.25


def test_torus_bifurcation_where_a_real_pair_turns_complex_within_a_step(tmp_path):
    """examples/trreal.c: the z pair -exp((s +- r sqrt(c^2 - p1)) 2 pi), s = -q + a p1, turns
    complex at p1 = c^2 = 0.25 and crosses the circle at s = 0, p1 = q / a = 0.255, with
    angle pi - r sqrt(p1 - c^2) 2 pi there.  At c.trreal.2's step sizes the stock AUTO-07p
    misses it; its refined run (c.trreal.3, job trreal.3) finds it at 0.255."""
    run(EX / "c.trreal.1", EX / "trreal.c", outdir=tmp_path)
    res = run(EX / "c.trreal.2", EX / "trreal.c", restart=tmp_path / "s.trreal.1",
              outdir=tmp_path)
    (tr,) = [p for p in res.labelled if p.itp % 10 == 8]
    assert abs(tr.par[0] - 0.255) < 1e-8
    assert abs(tr.umax[0] - math.sqrt(0.255)) < 1e-6
    k = res.points.index(tr)
    before = [p for p in res.points[:k] if p.itp == 0][-1]
    assert before.par[0] < 0.25                             # the step began with a real pair
