"""Branch points and the steps around special points (issue 10, items 3-6), on problems
whose branches are known exactly (examples/bp2.c, pf2.c, bpc.c).  The stock AUTO-07p's
labels for the same constants files are compared by `make compare` (jobs bp2, pf2,
bpc.1-3); the few AUTO numbers used here (end points, point counts) were read from its
runs of the same files and are the behaviour the kernel has to reproduce."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from abhv_auto.engine.runner import run

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples"

# bp2's pitchfork lies on a = b = 0 at p = 1: x + 0.4 y = 0.1, y - 0.3 x + 0.2 x^2 = -0.05
BP2_X, BP2_Y = 0.107975623955, -0.019939059887


def bp_of_cycles(res):
    """Labelled BPs of periodic orbits (TY 6; AUTO names them 'BP' too)."""
    return [p for p in res.labelled if p.itp % 10 == 6]


def branches(res):
    out = {}
    for p in res.points:
        out.setdefault(p.ibr, []).append(p)
    return out


@pytest.fixture(scope="module")
def bpc(tmp_path_factory):
    """Equilibria to the Hopf point, cycles to the BP of cycles, switching there."""
    d = tmp_path_factory.mktemp("bpc")
    r1 = run(EX / "c.bpc.1", EX / "bpc.c", outdir=d)
    r2 = run(EX / "c.bpc.2", EX / "bpc.c", restart=d / "s.bpc.1", outdir=d)
    r3 = run(EX / "c.bpc.3", EX / "bpc.c", restart=d / "s.bpc.2", outdir=d)
    return r1, r2, r3, d


# ----------------------------------------------------------------------------- item 3

def test_bp_of_cycles_is_located_at_the_exact_point(bpc):
    _, r2, _, _ = bpc
    (bp,) = bp_of_cycles(r2)
    assert abs(bp.par[0] - 0.5) < 1e-9                       # z-multiplier exp(2 pi (q - p)) = 1
    assert abs(bp.umax[0] - math.sqrt(0.5)) < 2e-7           # r^2 = p on the primary family
    assert abs(bp.par[10] - 2 * math.pi) < 1e-8
    assert not any("failed" in str(n) for n in r2.notes)


def test_bp_of_cycles_record_stores_the_tangent_of_its_own_family(bpc):
    """At a BP every bordered system is singular: the solved tangent there points along
    the crossing family (z != 0).  The record must hold the primary family's (z = 0)."""
    _, r2, _, _ = bpc
    (bp,) = bp_of_cycles(r2)
    udot = np.asarray(bp.udot).reshape(len(bp.t), -1)
    assert np.max(np.abs(udot[:, 2])) < 1e-3
    assert np.max(np.abs(udot[:, :2])) > 0.1


def test_switching_at_a_bp_of_cycles_follows_the_crossing_family(bpc):
    _, _, r3, _ = bpc
    pts = r3.points
    assert pts[0].ibr == 3 and abs(pts[0].par[0] - 0.5) < 1e-9
    # the first step along the second null vector: z = ds, p on z^2 = q - p (AUTO: 0.4975)
    assert abs(pts[1].umax[2] - 0.05) < 1e-6 and abs(pts[1].par[0] - 0.4975) < 1e-7
    for p in pts[1:]:   # every orbit on z^2 = q - p, r^2 = p, T = 2 pi / (1 + z^2)
        z = p.umax[2]
        assert abs(z * z - (0.5 - p.par[0])) < 1e-6
        assert abs(p.par[10] - 2 * math.pi / (1 + z * z)) < 1e-6
    (uz,) = r3.special("UZ")
    assert abs(uz.par[0] - 0.25) < 1e-12
    assert abs(uz.umax[2] - 0.5) < 1e-7 and abs(uz.umax[0] - 0.5) < 1e-6
    assert abs(uz.par[10] - 2 * math.pi / 1.25) < 1e-7


def test_switched_cycles_restart_from_their_own_records(bpc, tmp_path):
    """The s. records written on the switched family restart (ISW = 1) onto it."""
    _, _, r3, d = bpc
    s3 = d / "s.bpc.3"
    r4 = run(EX / "c.bpc.3", EX / "bpc.c", restart=s3, outdir=tmp_path, ISW=1, IRS=6,
             NMX=5, UZR={}, name="bpc.4")
    for p in r4.points[1:]:
        z = p.umax[2]
        assert abs(z * z - (0.5 - p.par[0])) < 1e-6


# ----------------------------------------------------------------------------- item 4

def test_mxbf_at_a_transcritical_and_a_pitchfork_in_a_row(tmp_path):
    res = run(EX / "c.bp2", EX / "bp2.c", outdir=tmp_path)
    assert not res.special("MX")
    bps = res.special("BP")
    assert len(bps) == 2, [(p.ibr, p.ntot, p.par[0]) for p in bps]   # no duplicate BP
    assert abs(bps[0].par[0]) < 1e-8 and np.max(np.abs(bps[0].u)) < 1e-8
    assert abs(bps[1].par[0] - 1) < 1e-7
    assert abs(bps[1].u[0, 0] - BP2_X) < 1e-6 and abs(bps[1].u[0, 1] - BP2_Y) < 1e-6
    br = branches(res)
    assert sorted(br) == [1, 2, 3]
    # every point on its exact branch: a = 0 or a = p, and b = 0 or b^2 = p - 1
    for ibr, pts in br.items():
        for p in pts:
            x, y = p.u[0]
            q = p.par[0]
            a, b = x + 0.4 * y - 0.1 * q, y - 0.3 * x + 0.2 * x * x + 0.05 * q
            assert min(abs(a), abs(a - q)) < 1e-6, (ibr, p.ntot)
            assert min(abs(b), abs(b * b - (q - 1))) < 1e-6, (ibr, p.ntot)
            if ibr == 2:    # switched at the transcritical: the branch a = p, b = 0
                assert abs(a - q) < 1e-6 and abs(b) < 1e-6
            if ibr == 3:    # switched at the pitchfork: b != 0
                assert p.new_branch or abs(b) > 1e-3
    # item 6: the step after each BP as AUTO takes it, so NMX ends where AUTO ends
    assert abs(br[1][-1].par[0] - 2.1924629176) < 1e-7


def test_mxbf_two_pitchforks_of_a_symmetric_system(tmp_path):
    res = run(EX / "c.pf2", EX / "pf2.c", outdir=tmp_path)
    assert not res.special("MX")
    bps = res.special("BP")
    got = sorted(round(p.par[0], 6) for p in bps)
    assert got == [0.0, 0.833333, 0.833333, 1.0]               # 1 / 1.2 on both a-branches
    for p in bps:
        assert abs(p.par[0] - round(p.par[0] * 6) / 6) < 1e-7
    br = branches(res)
    assert sorted(br) == [1, 2, 3, 4, 5]
    # BR 2 (a-branch) stops at NMX = 40 where AUTO's does: the step after its BP is AUTO's
    end = br[2][-1]
    assert end.ntot == 40 and abs(end.par[0] - 1.4232264439) < 1e-6


# ----------------------------------------------------------------------------- item 5

LIN = """NDIM=2, IPS=1, ILP=1, ICP=[1], NTST=5, NCOL=4, IAD=0, ISP=1, ISW=1, IPLT=0, NBC=0, NINT=0
NMX=30, NPR=100, MXBF=0, IID=2, ITMX=8, ITNW=5, NWTN=3, JAC=0
EPSL=1e-7, EPSU=1e-7, EPSS=0.1
DS=0.3, DSMIN=1e-4, DSMAX=0.5, IADS=1
RL0=-2, RL1=2, A0=0, A1=10
NPAR=2, IIS=3
UZR={1: [0.0, 0.5]}
"""

LIN_C = r"""#include "auto_f2c.h"
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{ double x = u[0], y = u[1], p = par[0];
  f[0] = p - x + 0.3 * x * x * x - 0.2 * y; f[1] = x - 2 * y + par[1]; return 0; }
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ par[0] = -0.8; par[1] = 0.0; u[0] = -1.0; u[1] = -0.5; return 0; }
int bcnd(void) { return 0; }
int icnd(void) { return 0; }
int fopt(void) { return 0; }
int pvls(void) { return 0; }
"""


def test_uz_at_zero_lands_at_zero_after_long_steps(tmp_path):
    """EPSS = 0.1 and steps of 0.3-0.5: a tolerance relative to the step alone leaves
    the UZ at PAR(1) = 0 at 5e-9; the absolute floor on the test function puts it at 0."""
    user = tmp_path / "lin.c"
    user.write_text(LIN_C)
    res = run(LIN, user, outdir=tmp_path, name="lin")
    uz = res.special("UZ")
    zeros = [p for p in uz if abs(p.par[0]) < 0.25]
    assert len(zeros) == 2, [p.par[0] for p in uz]             # once each way past the fold
    for p in zeros:
        assert abs(p.par[0]) < 1e-12
    for p in uz:
        if abs(p.par[0]) >= 0.25:
            assert abs(p.par[0] - 0.5) < 1e-12


def test_periodic_uz_at_zero_with_a_loose_epss(bpc, tmp_path):
    """Cycles of bpc from the Hopf point with long steps and a loose EPSS: the located UZ
    sits on its value to the absolute floor of the test function, not to EPSS * step."""
    d = bpc[3]
    s1 = d / "s.bpc.1"
    res = run(EX / "c.bpc.2", EX / "bpc.c", restart=s1, outdir=tmp_path, name="bpc.uz", EPSS=1e-2,
              DS=0.3, DSMAX=0.5, UZR={1: [0.3]}, ISP=0)
    (uz,) = res.special("UZ")
    assert abs(uz.par[0] - 0.3) < 1e-12
    assert abs(uz.umax[0] - math.sqrt(0.3)) < 1e-6
