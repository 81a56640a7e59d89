"""Equilibria and periodic orbits as AUTO-07p runs them on models we were not tuned on
(issue 22), one test (or a few) per defect class, each on a problem of its own in examples/
with a closed form where one exists.  The stock AUTO-07p's labels for the same constants
files are compared by `make compare` (jobs named in each section)."""
from __future__ import annotations

import math
from pathlib import Path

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
    assert abs(lp.par[0]) < 1e-10 and abs(lp.u[0]) < 1e-5        # x' = p - x^2: p = x = 0
    end = res.points[-1]
    assert abs(end.par[0] - end.u[0] ** 2) < 1e-9                 # on p = x^2 after the fold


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
        assert len(p.u) == 1 and abs(p.par[1] - 1.0) < 1e-12
        assert abs(p.par[0] - (p.u[0] ** 2 - p.u[0])) < 1e-9
    (uz,) = [p for p in res.labelled if abs(p.itp) % 10 == 4]     # UZR p1 = 0.75: x = 1.5 or -0.5
    assert abs(uz.par[0] - 0.75) < 1e-9 and min(abs(uz.u[0] - 1.5), abs(uz.u[0] + 0.5)) < 1e-9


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
