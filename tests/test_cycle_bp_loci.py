"""Loci of branch points of cycles (IPS = 2, ISW = 2 at a BP of cycles, TY 6).

examples/bpc.c has the family z = 0, r^2 = p, T = 2 pi of symmetric cycles whose
z-multiplier exp(2 pi (q - p)) passes +1 at p = q: a pitchfork of cycles (the system is
Z2-symmetric in z), so its locus in (p, q) is the line p = q with r^2 = p (L2-norm
sqrt(p)), T = 2 pi (the non-generic case, ISW = 2).  Two runs, as in the stock AUTO-07p:
examples/c.bpc.4 (starting data, written with ISW = -2, an EP of TY 69) and c.bpc.5 (the
curve).  Ours is checked against the closed form and the stock AUTO-07p, restart files
crossing both ways.  examples/bpcg.c breaks the symmetry with PAR(3): the same BPs are then
generic, continued in three parameters (ISW = 3) on p = q, PAR(3) = 0.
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
BPC = EX / "bpc.c"
BPCG = EX / "bpcg.c"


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


@pytest.fixture(scope="module")
def locus(cycles):
    out, two = cycles
    start = run(EX / "c.bpc.4", BPC, restart=two, outdir=out)
    curve = run(EX / "c.bpc.5", BPC, restart=start, outdir=out)
    return start, curve


def _closed_form(points, tol):
    for p in points:
        assert p.par[1] == pytest.approx(p.par[0], abs=tol)              # q = p
        assert p.par[10] == pytest.approx(2 * math.pi, abs=tol)          # T = 2 pi


def test_starting_data_is_the_adjoint_null_function(cycles, locus):
    out, _ = cycles
    start, _ = locus
    (ep,) = start.special("EP")
    assert ep.itp == 69 and ep.par[13] > 0                                # TY 69, the norm N
    (rec,) = aio.read_s(out / "s.bpc.4")
    assert rec.u.shape[1] == 6
    w = rec.u[:, 3:]
    # the adjoint null function of the pitchfork: constant in z, nothing in x, y
    assert abs(w[:, :2]).max() < 1e-12
    assert w[:, 2].max() - w[:, 2].min() < 1e-6
    assert (w[:, 2] ** 2).mean() == pytest.approx(ep.par[13], rel=1e-6)


def test_the_curve_is_the_closed_form(locus):
    _, curve = locus
    pts = [p for p in curve.points]
    assert len(pts) == 20
    _closed_form(pts, 1e-6)
    for p in pts:
        assert p.measure == pytest.approx(math.sqrt(p.par[0]), abs=1e-6)
        assert abs(p.par[14]) < 1e-9                                     # beta = 0
    uz = curve.special("UZ")
    assert [round(p.par[0], 12) for p in uz] == [0.6, 0.8, 1.0]
    assert all(p.itp == -64 for p in uz)


def test_isw3_needs_three_parameters_and_a_bp(cycles, tmp_path):
    _, two = cycles
    with pytest.raises(AbhvAutoError, match="ISW = 3 with IPS = 2 needs three problem parameters"):
        run(EX / "c.bpc.4", BPC, restart=two, outdir=tmp_path, ISW=3)
    with pytest.raises(AbhvAutoError, match="ISW = 3 with IPS = 2 is not supported at label 5"):
        run(EX / "c.bpc.4", BPC, restart=two, outdir=tmp_path, ISW=3, IRS=5, ICP=[1, 2, 3])


@pytest.fixture(scope="module")
def generic(tmp_path_factory):
    """examples/bpcg.c: bpc with the symmetry broken by PAR(3); ISW = 3 in (p, q, s)."""
    out = tmp_path_factory.mktemp("bpcg")
    return out, chains.ours("bpcg", BPCG, (1, 2, 3, 4), out)


def test_generic_bp_curve_in_three_parameters(generic):
    out, runs = generic
    (ep,) = runs[3].special("EP")
    assert ep.itp == 69
    curve = runs[4]
    _closed_form(curve.points, 1e-6)
    for p in curve.points:
        assert abs(p.par[2]) < 1e-9                                       # s = 0
        assert p.measure == pytest.approx(math.sqrt(p.par[0]), abs=1e-6)
    assert [round(p.par[0], 12) for p in curve.special("UZ")] == [0.6, 0.8, 1.0]
    assert [p.ibr for p in curve.points][:1] == [3]
    head = (out / "b.bpcg.4").read_text()
    assert "NINT=   4" in head and "NPAR=  14" in head and "ISW =   3" in head
    assert "Active continuation parameters:    1   11   2   3   13" in head


# ------------------------------------------------------------------- the stock AUTO-07p

@pytest.fixture(scope="module")
def auto_runs(tmp_path_factory):
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")
    return chains.auto("bpc", BPC, {1: None, 2: 1, 4: 2, 5: 4},
                       tmp_path_factory.mktemp("auto_bpc"))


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
    # UZR = {1: [0.6, 0.8, 1.0]}, then the end of the curve (stock AUTO 0.9.2: exactly these)
    assert [p["type_name"] for p in pts] == ["UZ", "UZ", "UZ", "EP"]
    assert [round(p["PAR(1)"], 4) for p in pts[:3]] == [0.6, 0.8, 1.0]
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


def _uz(b_path):
    return [p for p in auto07p.labelled_points(b_path) if p["type_name"] == "UZ"]


def _ours_uz(result):
    return [{"PAR(1)": p.par[0], "PAR(2)": p.par[1], "L2-NORM": p.measure,
             "PERIOD": p.par[10]} for p in result.special("UZ")]


def _agree(ours, theirs, tol=1e-6):
    """Labelled points at the same PAR(1) (to tol) agree in PAR(2), L2-NORM, PERIOD."""
    matched = 0
    for a in theirs:
        same = [b for b in ours if abs(b["PAR(1)"] - a["PAR(1)"]) < tol]
        if not same:
            continue
        matched += 1
        for key in ("PAR(2)", "L2-NORM", "PERIOD"):
            if key not in a:
                continue
            assert same[0][key] == pytest.approx(a[key], abs=tol), (a["PAR(1)"], key)
    return matched


@pytest.mark.auto07p
def test_curve_agrees_with_the_stock_auto07p(locus, auto_runs, tmp_path):
    start, _ = locus
    theirs = _uz(auto_runs[5].b)
    assert len(theirs) == 3
    for a in theirs:   # AUTO's own points on the closed form
        assert a["PAR(2)"] == pytest.approx(a["PAR(1)"], abs=1e-6)
        assert a["L2-NORM"] == pytest.approx(math.sqrt(a["PAR(1)"]), abs=1e-6)
    # AUTO locates its UZ only to ~5e-5 in PAR(1) here (0.59996, 0.799994, 1.0000014):
    # ours at AUTO's PAR(1) values
    at = run(EX / "c.bpc.5", BPC, restart=start, outdir=tmp_path,
             UZR={1: [a["PAR(1)"] for a in theirs]})
    assert _agree(_ours_uz(at), theirs) == 3


@pytest.mark.auto07p
def test_our_curve_from_auto07p_starting_data(locus, auto_runs, tmp_path):
    """AUTO's 4n starting data (u, v1, v2, w): our curve takes its first 2n columns."""
    _, curve = locus
    again = run(EX / "c.bpc.5", BPC, restart=auto_runs[4].s, outdir=tmp_path)
    _closed_form(again.points, 1e-6)
    assert _agree(_ours_uz(again), _ours_uz(curve), tol=1e-8) == 3


@pytest.mark.auto07p
def test_auto07p_continues_our_starting_data(cycles, locus, tmp_path):
    out, _ = cycles
    _, curve = locus
    r = auto07p.run(EX / "c.bpc.5", BPC, name="bpc.5", restart=out / "s.bpc.4")
    try:
        theirs = _uz(r.rundir / "b.bpc.5")
        assert len(theirs) == 3
        for a in theirs:
            assert a["PAR(2)"] == pytest.approx(a["PAR(1)"], abs=1e-6)
            assert a["L2-NORM"] == pytest.approx(math.sqrt(a["PAR(1)"]), abs=1e-6)
    finally:
        shutil.rmtree(r.rundir, ignore_errors=True)



def test_a_non_constant_adjoint_null_function(tmp_path):
    """z' = z (q - r^2 - z^2 + x / 2 + 3 y / 10) keeps the symmetry z -> -z and the locus
    p = q (the mean of x, y over the circle is 0), but the adjoint null function is
    w = (0, 0, w_z) with w_z' = -T (x / 2 + 3 y / 10) w_z: on r^2 = p, T = 2 pi,
    log|w_z| + y / 2 - 3 x / 10 is constant along the orbit."""
    src = BPC.read_text().replace("f[2] = z * (q - r2 - z * z);",
                                  "f[2] = z * (q - r2 - z * z + 0.5 * x + 0.3 * y);")
    assert "0.5 * x" in src
    user = tmp_path / "bpv.c"
    user.write_text(src)
    one = run(EX / "c.bpc.1", user, outdir=tmp_path)
    two = run(EX / "c.bpc.2", user, restart=one, outdir=tmp_path)
    start = run(EX / "c.bpc.4", user, restart=two, outdir=tmp_path)
    curve = run(EX / "c.bpc.5", user, restart=start, outdir=tmp_path)
    _closed_form(curve.points, 1e-6)
    for p in curve.special("UZ"):
        x, y, wz = p.u[:, 0], p.u[:, 1], p.u[:, 5]
        assert abs(p.u[:, 3:5]).max() < 1e-12 and np.all(wz != 0)
        inv = np.log(np.abs(wz)) + 0.5 * y - 0.3 * x
        assert inv.max() - inv.min() < 2e-5     # NTST = 10, NCOL = 4: the mesh error (6e-6)
        assert wz.max() - wz.min() > 0.1 * abs(wz).max()    # really not constant


@pytest.mark.auto07p
def test_generic_curve_agrees_with_the_stock_auto07p(generic, tmp_path):
    out, runs = generic
    auto_runs = chains.auto("bpcg", BPCG, {1: None, 2: 1, 3: 2, 4: 3}, tmp_path)
    theirs = _uz(auto_runs[4].b)
    assert len(theirs) == 3
    for a in theirs:
        assert a["PAR(2)"] == pytest.approx(a["PAR(1)"], abs=1e-6)
        assert abs(a["PAR(3)"]) < 1e-8
        assert a["L2-NORM"] == pytest.approx(math.sqrt(a["PAR(1)"]), abs=1e-6)
    at = run(EX / "c.bpcg.4", BPCG, restart=runs[3], outdir=tmp_path,
             UZR={1: [a["PAR(1)"] for a in theirs]})
    assert _agree(_ours_uz(at), theirs) == 3
    # and each engine's curve from the other's starting data
    again = run(EX / "c.bpcg.4", BPCG, restart=auto_runs[3].s, outdir=tmp_path / "o")
    _closed_form(again.points, 1e-6)
    assert _agree(_ours_uz(again), _ours_uz(runs[4]), tol=1e-8) == 3
    auto07p.run(EX / "c.bpcg.4", BPCG, name="bpcg.4", workdir=tmp_path / "x",
                restart=out / "s.bpcg.3")
    crossed = _uz(tmp_path / "x" / "b.bpcg.4")
    assert len(crossed) == 3
    for a in crossed:
        assert a["PAR(2)"] == pytest.approx(a["PAR(1)"], abs=1e-6) and abs(a["PAR(3)"]) < 1e-8


BPCW = EX / "bpcw.c"


def _boole(t, y, ncol=4):
    """int_0^1 y dt on the ntst x ncol equally spaced nodes of each mesh interval
    (Boole's rule: exact for degree 5, the accuracy of the collocation solution)."""
    total = 0.0
    for j in range(0, len(t) - 1, ncol):
        h = t[j + ncol] - t[j]
        total += h / 90.0 * np.dot([7, 32, 12, 32, 7], y[j:j + ncol + 1])
    return total


@pytest.fixture(scope="module")
def vdp(tmp_path_factory):
    """examples/bpcw.c: a pitchfork of non-circular cycles (no closed form of the curve)."""
    out = tmp_path_factory.mktemp("bpcw")
    return out, chains.ours("bpcw", BPCW, (1, 2, 3, 4), out)


def test_non_circular_bp_curve_satisfies_its_condition(vdp):
    """On the curve the z-multiplier is +1: q = <x^2> over the orbit (to the mesh error)."""
    _, runs = vdp
    uz = runs[4].special("UZ")
    assert [round(p.par[0], 12) for p in uz] == [0.3, 0.4, 0.5]
    for p in uz:
        assert p.par[1] == pytest.approx(_boole(p.t, p.u[:, 0] ** 2), abs=1e-6)
        assert abs(p.u[:, 2]).max() < 1e-12 and abs(p.u[:, 3:5]).max() < 1e-12


@pytest.mark.auto07p
def test_non_circular_curve_agrees_with_the_stock_auto07p(vdp, tmp_path):
    out, runs = vdp
    theirs = _uz(chains.auto("bpcw", BPCW, {1: None, 2: 1, 3: 2, 4: 3}, tmp_path)[4].b)
    assert len(theirs) == 3
    at = run(EX / "c.bpcw.4", BPCW, restart=runs[3], outdir=tmp_path,
             UZR={1: [a["PAR(1)"] for a in theirs]})
    assert _agree(_ours_uz(at), theirs) == 3


def test_a_point_of_the_curve_restarts_the_curve(cycles, locus, tmp_path):
    _, curve = locus
    again = run(EX / "c.bpc.5", BPC, restart=curve, outdir=tmp_path, IRS="UZ2", NMX=6,
                UZR={1: [0.85]})
    (uz,) = again.special("UZ")
    assert uz.itp == -64 and uz.ibr == curve.points[0].ibr
    assert uz.par[0] == pytest.approx(0.85, abs=1e-12)
    assert uz.par[1] == pytest.approx(0.85, abs=1e-9)
    assert uz.measure == pytest.approx(math.sqrt(0.85), abs=1e-6)


def test_isw2_at_a_bp_of_cycles_needs_a_second_parameter(cycles, tmp_path):
    _, two = cycles
    with pytest.raises(AbhvAutoError, match="ISW = 2 with IPS = 2 needs two problem parameters"):
        run(EX / "c.bpc.4", BPC, restart=two, outdir=tmp_path, ICP=[1])
