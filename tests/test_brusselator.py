"""The user guide's worked example (docs/guide.md), run exactly as the guide runs it:
examples/brusselator.c with examples/c.brusselator.1 (equilibria in b at a = 1) and
examples/c.brusselator.2 (periodic orbits from HB1).

Independent truths, all analytic: the equilibrium x = a, y = b/a; its Jacobian
[[b-1, a^2], [-b, -a^2]] (trace b - 1 - a^2, determinant a^2), so the Hopf point is at
b = 1 + a^2 = 2 with eigenvalues +-i a = +-i and the period at onset is 2 pi / a = 2 pi;
the eigenvalues of every equilibrium are the roots of l^2 - (b - 1 - a^2) l + a^2.  On the
periodic branch one Floquet multiplier is 1 (the phase shift along the orbit) and the
other is exp(integral of the trace of the Jacobian over one period) (Liouville), computed
here from the orbit AUTO-style files hold, independently of the kernel's multipliers.
The stock AUTO-07p (when installed) runs the same files and must give the same labels.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import abhv_auto
from abhv_auto.engine import io as aio
from abhv_auto.oracle import auto07p

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
SOURCE = EXAMPLES / "brusselator.c"
C1 = EXAMPLES / "c.brusselator.1"
C2 = EXAMPLES / "c.brusselator.2"
A = 1.0


def cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "abhv_auto", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Both runs from Python, as the guide's Python section does them."""
    out = tmp_path_factory.mktemp("bru")
    eq = abhv_auto.run(str(C1), outdir=out)            # e='brusselator' finds the .c beside it
    po = abhv_auto.run(str(C2), restart=eq, outdir=out)
    return out, eq, po


def test_equilibria_are_x_a_y_b_over_a_with_analytic_eigenvalues(runs):
    _, eq, _ = runs
    assert len(eq.points) > 20
    for p in eq.points:
        a, b = p.par[0], p.par[1]
        assert a == A
        assert p.u[0, 0] == pytest.approx(a, abs=1e-9)
        assert p.u[0, 1] == pytest.approx(b / a, abs=1e-9)
        tr = b - 1 - a * a
        truth = np.roots([1.0, -tr, a * a])
        assert np.sort_complex(p.ev) == pytest.approx(np.sort_complex(truth), abs=1e-7)
        # stable exactly while the trace is negative (below the Hopf point)
        if abs(tr) > 1e-6:
            assert p.stable == (tr < 0)
    # the columns by the constants' names
    assert np.array_equal(eq.column("b"), eq.column("PAR(2)"))
    assert np.allclose(eq.column("y"), eq.column("b") / A, atol=1e-9)


def test_hopf_point_at_b_2_with_eigenvalues_plus_minus_i(runs):
    _, eq, _ = runs
    assert [p.type_name for p in eq.labelled] == ["EP", "HB", "UZ", "EP"]
    hb = eq["HB1"]
    assert abs(hb.par[1] - (1 + A * A)) < 1e-8
    assert hb.period == pytest.approx(2 * math.pi / A, abs=1e-8)
    ev = np.sort_complex(hb.ev)
    assert abs(ev[0] - (-1j * A)) < 1e-7 and abs(ev[1] - (1j * A)) < 1e-7
    assert eq["UZ1"].par[1] == pytest.approx(2.5, abs=1e-12)


def test_period_tends_to_2_pi_as_the_orbit_shrinks(runs):
    _, eq, po = runs
    pts = [p for p in po.points if p.ips == 2]
    assert pts[0].par[1] == pytest.approx(2.0, abs=1e-8)          # the branch starts at HB1
    assert pts[0].period == pytest.approx(2 * math.pi, abs=1e-8)
    # the amplitude -> 0 limit of the computed orbits: near a Hopf point the period is
    # smooth in the squared amplitude E = mean over the orbit of (x - a)^2 (and in b - 2);
    # fit the 8 smallest orbits and extrapolate to E = 0
    orbits = pts[1:9]
    sq_amp = np.array([_mean_over_orbit((p.u[:, 0] - A) ** 2, p.t) for p in orbits])
    per = np.array([p.period for p in orbits])
    assert sq_amp.max() < 3e-3 and np.all(np.diff(sq_amp) > 0)
    assert abs(np.polyfit(sq_amp, per, 2)[-1] - 2 * math.pi) < 1e-8
    b = np.array([p.par[1] for p in orbits])
    assert abs(np.polyfit(b - 2.0, per, 3)[-1] - 2 * math.pi) < 1e-8
    per = np.array([p.period for p in pts])
    assert np.all(np.diff(per) > 0)                                # the period grows with b
    assert po.column("PERIOD")[0] == pytest.approx(2 * math.pi, abs=1e-8)
    assert np.array_equal(po.column("T"), po.column("PERIOD"))     # parnames {11: 'T'}


def _mean_over_orbit(values, t, ncol: int = 4) -> float:
    """The integral of `values` over t in [0, 1]: the stored orbit has ncol + 1 points per
    mesh interval (its collocation polynomial's nodes), so integrate the degree-ncol
    interpolant of each interval exactly."""
    total = 0.0
    for j in range(0, len(t) - 1, ncol):
        tj, vj = t[j:j + ncol + 1], values[j:j + ncol + 1]
        poly = np.polynomial.Polynomial.fit(tj, vj, ncol).integ()
        total += poly(tj[-1]) - poly(tj[0])
    return float(total)


def _liouville_multiplier(p) -> float:
    """exp(integral over one period of trace(J(x(t), y(t)))), trace = -(b+1) + 2xy - x^2,
    from the orbit's collocation values (t in [0, 1], so dt = T d(t))."""
    x, y = p.u[:, 0], p.u[:, 1]
    b = p.par[1]
    tr = -(b + 1) + 2 * x * y - x * x
    return math.exp(p.period * _mean_over_orbit(tr, p.t))


def test_floquet_multipliers_one_trivial_and_one_from_liouville(runs):
    _, _, po = runs
    pts = [p for p in po.points if p.ips == 2 and p.stable is not None]
    assert len(pts) > 100
    for p in pts[5::20]:
        ev = p.ev
        assert len(ev) == 2
        k = int(np.argmin(abs(ev - 1.0)))
        assert abs(ev[k] - 1.0) < 1e-6                               # the trivial multiplier
        other = ev[1 - k]
        assert abs(other.imag) < 1e-12
        assert other.real == pytest.approx(_liouville_multiplier(p), rel=1e-6)
        assert 0 < other.real < 1 and p.stable                      # supercritical: stable orbits
    assert runs[1]["HB1"].criticality == "supercritical"            # l1 < 0 agrees
    # labels: NPR regular points, the UZ at b = 2.5, the end at RL1
    assert po["UZ1"].par[1] == pytest.approx(2.5, abs=1e-10)
    assert po.labelled[-1].type_name == "EP"
    assert all(p.ibr == 2 for p in po.points)                        # BR = the HB's label


def test_cli_runs_as_the_guide_says(tmp_path):
    out = tmp_path / "out"
    r1 = cli("run", C1, "-e", SOURCE, "-o", out)
    assert r1.returncode == 0, r1.stderr
    assert "HB    2   2.00000E+00" in r1.stdout
    r2 = cli("run", C2, "-e", SOURCE, "-s", out / "s.brusselator.1", "-o", out)
    assert r2.returncode == 0, r2.stderr
    for name in ("b.brusselator.1", "s.brusselator.1", "d.brusselator.1",
                 "b.brusselator.2", "s.brusselator.2", "d.brusselator.2"):
        assert (out / name).stat().st_size > 0
    sols = aio.read_s(out / "s.brusselator.2", constants=abhv_auto.parse_constants(C2))
    assert sols.by_spec("UZ1")["b"] == pytest.approx(2.5, abs=1e-10)
    orbit = sols.by_spec("UZ1")
    assert orbit["x"].shape == orbit["t"].shape == (30 * 4 + 1,)


def test_auto_parsers_read_the_example_files(runs, auto_parsers):
    out, eq, po = runs
    parseB, parseS = auto_parsers
    for name, res in (("brusselator.1", eq), ("brusselator.2", po)):
        theirs = parseB.parseBR(str(out / f"b.{name}"))
        assert len(theirs) == 1
        assert sorted(theirs[0].getLabels()) == [p.lab for p in res.labelled]
        sols = parseS.parseS(str(out / f"s.{name}"))
        assert [s["Type name"] for s in sols] == [p.type_name for p in res.labelled]


@pytest.mark.skipif(not auto07p.available(), reason="stock AUTO-07p (Debian auto-07p) missing")
def test_stock_auto07p_gives_the_same_labels(runs, tmp_path):
    _, eq, po = runs
    a1 = auto07p.run(C1, SOURCE, workdir=tmp_path)
    a2 = auto07p.run(C2, SOURCE, restart=a1.s, workdir=tmp_path)
    for theirs, ours in ((a1.labelled_points(), eq), (a2.labelled_points(), po)):
        assert [(t["type_name"], t["lab"]) for t in theirs] == \
            [(p.type_name, p.lab) for p in ours.labelled]
    hb = [t for t in a1.labelled_points() if t["type_name"] == "HB"][0]
    assert hb["b"] == pytest.approx(2.0, abs=1e-5)      # AUTO locates to EPSS only
    uz = [t for t in a2.labelled_points() if t["type_name"] == "UZ"][0]
    assert uz["T"] == pytest.approx(po["UZ1"].period, rel=1e-6)
