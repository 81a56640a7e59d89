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
