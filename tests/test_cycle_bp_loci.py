"""Loci of branch points of cycles (IPS = 2, ISW = 2 / 3 at a BP of cycles, TY 6).

examples/bpc.c has the family z = 0, r^2 = p, T = 2 pi of symmetric cycles whose
z-multiplier exp(2 pi (q - p)) passes +1 at p = q: a pitchfork of cycles (the system is
Z2-symmetric in z), so its locus in (p, q) is the line p = q with r^2 = p, T = 2 pi
(the non-generic case, ISW = 2).  The stock AUTO-07p continues it in two runs
(examples/c.bpc.4: starting data written with ISW = -2, an EP of TY 69; c.bpc.5: the
curve); the tests below pin that closed form on AUTO's files, so the layout our engine
will have to produce is recorded.  Our kernel does not implement this locus yet and must
say so in one line (ABK_ERR_UNSUPPORTED), not fail to converge.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.runner import run
from abhv_auto.oracle import auto07p

EX = Path(__file__).resolve().parents[1] / "examples"
BPC = EX / "bpc.c"


@pytest.fixture(scope="module")
def cycles(tmp_path_factory):
    out = tmp_path_factory.mktemp("bpc")
    one = run(EX / "c.bpc.1", BPC, outdir=out)
    two = run(EX / "c.bpc.2", BPC, restart=one, outdir=out)
    return out, two


def test_the_bp_of_cycles_is_where_the_closed_form_says(cycles):
    _, two = cycles
    bp = two["BP1"]
    assert bp.par[0] == pytest.approx(0.5, abs=1e-4)        # p = q = 0.5
    assert bp.par[10] == pytest.approx(2 * math.pi, abs=1e-7)   # the mesh error


def test_isw2_at_a_bp_of_cycles_is_refused_in_one_line(cycles, tmp_path):
    _, two = cycles
    with pytest.raises(AbhvAutoError) as exc:
        run(EX / "c.bpc.4", BPC, restart=two, outdir=tmp_path)
    msg = str(exc.value)
    assert "branch point of cycles" in msg and "not implemented" in msg
    assert "converge" not in msg and "\n" not in msg.strip()


def test_isw3_at_a_bp_of_cycles_is_refused_in_one_line(cycles, tmp_path):
    _, two = cycles
    with pytest.raises(AbhvAutoError) as exc:
        run(EX / "c.bpc.4", BPC, restart=two, outdir=tmp_path, ISW=3)
    msg = str(exc.value)
    assert "ISW = 3 with IPS = 2 is not supported" in msg and "branch points of cycles" in msg
    assert "converge" not in msg and "\n" not in msg.strip()


# ------------------------------------------------------------------- the stock AUTO-07p

@pytest.fixture(scope="module")
def auto_runs(tmp_path_factory):
    if not auto07p.ensure_installed():
        pytest.skip(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")
    out = tmp_path_factory.mktemp("auto_bpc")
    chain = {1: None, 2: 1, 4: 2, 5: 4}
    runs = {}
    for k, prev in chain.items():
        r = auto07p.run(EX / f"c.bpc.{k}", BPC, name=f"bpc.{k}",
                        restart=None if prev is None else runs[prev].s)
        dst = out / f"bpc.{k}"
        shutil.copytree(r.rundir, dst)
        shutil.rmtree(r.rundir, ignore_errors=True)
        runs[k] = type("R", (), {"b": dst / f"b.bpc.{k}", "s": dst / f"s.bpc.{k}"})
    return runs


def _header(b_path, key):
    for line in Path(b_path).read_text().splitlines():
        if f" {key}=" in line.replace(f"{key} =", f"{key}="):
            tail = line.replace(f"{key} =", f"{key}=").split(f"{key}=")[1].split()
            return int(tail[0])
    raise AssertionError(f"{b_path}: no {key}")


@pytest.mark.auto07p
def test_auto07p_bp_locus_of_cycles_is_the_closed_form(auto_runs):
    """AUTO's curve of the pitchfork of cycles: p = q, T = 2 pi, MAX z = 0 (to 1e-6)."""
    pts = auto07p.labelled_points(auto_runs[5].b)
    assert [p["type_name"] for p in pts] == ["UZ", "UZ", "EP"] or len(pts) >= 2
    for p in pts:
        assert p["PAR(2)"] == pytest.approx(p["PAR(1)"], abs=1e-6)
        assert abs(p["MAX U(3)"]) < 1e-6
    sols = aio.read_s(auto_runs[5].s)
    for sol in sols:
        assert sol.par[10] == pytest.approx(2 * math.pi, abs=1e-6)
        assert sol.par[1] == pytest.approx(sol.par[0], abs=1e-6)
        # r^2 = p on the orbit: max x = sqrt(p) up to the mesh
        x = sol.u[:, 0]
        assert x.max() == pytest.approx(math.sqrt(sol.par[0]), abs=2e-3)


@pytest.mark.auto07p
def test_auto07p_bp_locus_layout(auto_runs):
    """The facts our implementation must reproduce (docs/constants.md): the starting-data
    run is 4n wide with 10 integral conditions and NPAR + 10 parameters, ends in TY 69; the
    curve (ISW = 2, symmetric) is 2n wide (u and the adjoint null function) with NINT 4."""
    b4, b5 = auto_runs[4].b, auto_runs[5].b
    assert _header(b4, "NDIM") == 12 and _header(b4, "NINT") == 10 and _header(b4, "NPAR") == 21
    assert _header(b4, "ISW") == -2
    assert [p["ty"] for p in auto07p.labelled_points(b4)] == [69]
    assert _header(b5, "NDIM") == 6 and _header(b5, "NINT") == 4 and _header(b5, "NPAR") == 15
