"""AUTO-07p's own behaviour for users' files (issue 10): the name 'PERIOD', dat= starting
data, IRS = 0 periodic starts from stpnt(t), Fortran user files.

Truths: the osc model's exact orbit (r^2 = P1, period 2 pi / (1 + 2 P1)) and the stock
AUTO-07p run on the same files.
"""
from __future__ import annotations

import filecmp
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import abhv_auto.vehicle  # noqa: F401  (registers the generated model)
from abhv_auto.engine.build import BuildError, load_equations
from abhv_auto.engine.constants import Constants, parse_constants
from abhv_auto.engine.errors import ConstantsError, RestartError
from abhv_auto.engine.io import read_s
from abhv_auto.engine.runner import run
from abhv_auto.oracle import auto07p

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
needs_auto = pytest.mark.skipif(not auto07p.available(),
                                reason=str(auto07p.unavailable_reason()))


def osc_p1(period: float) -> float:
    """P1 of the osc orbit with this period: 2 pi / T = 1 + 2 P1."""
    return (2 * math.pi / period - 1) / 2


def uz_points(res):
    return [p for p in res.labelled if p.type_name == "UZ"]


# ------------------------------------------------------------------ 'PERIOD'

def test_period_is_par_11_in_every_indexed_key():
    c = Constants({"ICP": [1, "PERIOD"], "THL": {"PERIOD": 0.0},
                   "UZR": {"PERIOD": [3.0, 2.5], "-PERIOD": 2.0}, "UZSTOP": {"PERIOD": 2.4}})
    assert c.resolved("ICP") == [1, 11]
    assert c.resolved("THL") == {11: 0.0}
    assert c.resolved("UZR") == {11: [3.0, 2.5], -11: 2.0}
    assert c.resolved("UZSTOP") == {11: 2.4}


def test_parnames_win_over_period_and_names_are_case_sensitive():
    c = Constants({"parnames": {5: "PERIOD"}, "ICP": ["PERIOD"]})
    assert c.resolved("ICP") == [5]      # AUTO looks in parnames first
    with pytest.raises(ConstantsError, match="'period'"):
        Constants({"ICP": [1, "period"]})


def test_period_names_run_like_auto_and_hit_the_exact_orbits(tmp_path):
    res = run(EXAMPLES / "c.osc.1", EXAMPLES / "osc.c", outdir=tmp_path)
    uz = uz_points(res)
    assert [round(p.par[10], 9) for p in uz] == [pytest.approx(v) for v in
                                                  (2 * math.pi / 1.8, 3.0, 2.5, 2.4)]
    for p in uz:   # every UZ lies on the exact branch
        assert p.par[0] == pytest.approx(osc_p1(p.par[10]), abs=1e-8)
    assert uz[0].par[0] == pytest.approx(0.4, abs=1e-10)
    assert uz[-1].par[10] == pytest.approx(2.4, abs=1e-9)    # UZSTOP on PERIOD ends it
    assert res.points[-1] is uz[-1]


@needs_auto
def test_period_run_agrees_with_stock_auto(tmp_path):
    ours = run(EXAMPLES / "c.osc.1", EXAMPLES / "osc.c", outdir=tmp_path / "ours")
    theirs = auto07p.run(EXAMPLES / "c.osc.1", EXAMPLES / "osc.c", workdir=tmp_path / "auto")
    rows = [r for r in theirs.labelled_points() if r["type_name"] == "UZ"]
    assert len(rows) == len(uz_points(ours)) == 4
    for p, r in zip(uz_points(ours), rows):
        assert p.par[0] == pytest.approx(r["PAR(1)"], rel=1e-6)
        assert p.par[10] == pytest.approx(r["PERIOD"], rel=1e-6)


# ------------------------------------------------------------------ dat= and stpnt(t)

def _osc_variant(tmp_path: Path, name: str, *, period_line: str, u_lines: str) -> Path:
    """osc.c with stpnt's PAR(11) and U lines replaced (a stpnt that gives no orbit)."""
    text = (EXAMPLES / "osc.c").read_text()
    text = text.replace("    par[10] = 2.0 * pi / (1.0 + 2.0 * 0.25);\n", period_line)
    text = text.replace("    u[0] = 0.5 * cos(2.0 * pi * t);\n    u[1] = 0.5 * sin(2.0 * pi * t);\n",
                        u_lines)
    path = tmp_path / f"{name}.c"
    path.write_text(text)
    return path


def test_dat_start_takes_orbit_phase_and_period_from_the_table(tmp_path):
    # stpnt sets neither the period nor an orbit: both must come from osc.dat
    eq = _osc_variant(tmp_path, "oscd", period_line="",
                      u_lines="    u[0] = 7.0;\n    u[1] = -3.0;\n    (void)pi; (void)t;\n")
    shutil.copy(EXAMPLES / "osc.dat", tmp_path / "osc.dat")
    shutil.copy(EXAMPLES / "c.osc.2", tmp_path / "c.osc.2")
    res = run(tmp_path / "c.osc.2", eq, outdir=tmp_path / "out")
    first = res.labelled[0]
    table = np.loadtxt(EXAMPLES / "osc.dat")
    assert first.par[10] == pytest.approx(2 * math.pi / 1.5, rel=1e-7)   # exact period at P1 = 0.25
    assert table[-1, 0] - table[0, 0] == pytest.approx(2 * math.pi / 1.5, rel=1e-9)
    # the phase of the data (0.7 rad at t = 0), not stpnt's (7, -3)
    assert first.u[0] == pytest.approx(table[0, 1:], abs=2e-3)
    assert np.hypot(*first.u.T).max() == pytest.approx(0.5, abs=1e-6)
    uz = uz_points(res)
    assert [round(p.par[0], 6) for p in uz[:2]] == [0.3, 0.5]
    for p in uz:
        assert p.par[0] == pytest.approx(osc_p1(p.par[10]), abs=1e-8)


def test_dat_period_is_set_before_stpnt_so_stpnt_can_override_it(tmp_path):
    eq = _osc_variant(tmp_path, "osc9", period_line="    par[10] = 9.0;\n",
                      u_lines="    u[0] = 7.0;\n    u[1] = -3.0;\n    (void)pi; (void)t;\n")
    from abhv_auto.engine import startdata
    loaded = load_equations(eq)
    t, u, par, period = startdata.dat_start(EXAMPLES / "osc.dat", loaded, 2, 20, 4)
    assert period == pytest.approx(2 * math.pi / 1.5)
    assert par[10] == 9.0 and par[0] == 0.25     # AUTO: stpnt's values win
    assert t[0] == 0.0 and t[-1] == 1.0 and len(t) == 81 and np.all(np.diff(t) > 0)


def test_bad_dat_rows_name_file_and_line(tmp_path):
    from abhv_auto.engine import startdata
    bad = tmp_path / "x.dat"
    bad.write_text("0.0 1.0 2.0\n0.5 1.0\n")
    with pytest.raises(ConstantsError, match=r"line 2 of .*x\.dat"):
        startdata.read_dat(bad, 2)
    bad.write_text("0.0 1.0 2.0\n0.0 1.0 2.0\n")
    with pytest.raises(ConstantsError, match="must increase.*line 2"):
        startdata.read_dat(bad, 2)


def test_dat_for_an_equilibrium_run_is_a_clear_error(tmp_path):
    (tmp_path / "osc.dat").write_text((EXAMPLES / "osc.dat").read_text())
    with pytest.raises(RestartError, match="dat='osc'.*IPS = 2"):
        run({"NDIM": 2, "IPS": 1, "ICP": [1], "dat": "osc", "NMX": 5}, EXAMPLES / "osc.c")


@needs_auto
def test_dat_start_agrees_with_stock_auto(tmp_path):
    ours = run(EXAMPLES / "c.osc.2", EXAMPLES / "osc.c", outdir=tmp_path / "ours")
    theirs = auto07p.run(EXAMPLES / "c.osc.2", EXAMPLES / "osc.c", workdir=tmp_path / "auto")
    rows = [r for r in theirs.labelled_points() if r["type_name"] == "UZ"]
    assert len(rows) == len(uz_points(ours)) == 4
    for p, r in zip(uz_points(ours), rows):
        assert p.par[0] == pytest.approx(r["PAR(1)"], rel=1e-6)
        assert p.par[10] == pytest.approx(r["PERIOD"], rel=1e-6)
    # both start on the table's first row (phase 0.7)
    s_auto = read_s(theirs.s)[0]
    assert np.asarray(s_auto.u)[0] == pytest.approx(np.loadtxt(EXAMPLES / "osc.dat")[0, 1:],
                                                    abs=1e-8)


def test_par_overrides_apply_to_a_periodic_stpnt_start(tmp_path):
    # PAR= must reach a periodic IRS = 0 start (the kernel used to sample stpnt itself)
    c = parse_constants(EXAMPLES / "c.osc.1")
    c["PAR"] = {3: 1.0}     # w = 1 + r^2: at P1 = 0.25 the period is 2 pi / 1.25
    c["NMX"] = 3
    res = run(c, EXAMPLES / "osc.c")
    first = res.labelled[0]
    assert first.par[2] == 1.0
    assert first.par[10] == pytest.approx(2 * math.pi / 1.25, rel=1e-7)


# ------------------------------------------------------------------ Fortran user files

@pytest.mark.parametrize("model, constants", [("ab", "c.abf.1"), ("lor", None)])
def test_fortran_and_c_user_files_give_identical_files(tmp_path, model, constants):
    if constants is None:
        c = {"NDIM": 3, "IPS": 1, "ICP": [1], "NMX": 120, "RL0": 0.0, "RL1": 30.0,
             "DS": 0.1, "DSMAX": 1.0, "UZR": {1: 24.0}, "ISP": 1}
    else:
        c = EXAMPLES / constants
    outs = {}
    for ext in ("c", "f90"):
        outs[ext] = tmp_path / ext
        run(c, EXAMPLES / f"{model}.{ext}", outdir=outs[ext], name=model)
    for kind in "bsd":
        assert filecmp.cmp(outs["c"] / f"{kind}.{model}", outs["f90"] / f"{kind}.{model}",
                           shallow=False), f"{kind}.{model} differs between C and Fortran"


def test_e_name_finds_the_fortran_file_first(tmp_path):
    res = run(EXAMPLES / "c.abf.1")
    assert res.equations.source_path.name == "ab.f90"
    assert [p.type_name for p in res.labelled if p.type_name in ("LP", "HB")] == \
        ["LP", "LP", "HB"]


def test_fortran_routines_agree_with_the_c_ones():
    fort, c = load_equations(EXAMPLES / "ab.f90"), load_equations(EXAMPLES / "ab.c")
    u, par = np.array([0.3, 1.2]), np.r_[0.11, 14.0, 2.0, np.zeros(33)]
    for a, b in zip(fort.func(u, par, ijac=2), c.func(u, par, ijac=2)):
        assert np.array_equal(a, b)
    assert all(np.array_equal(a, b) for a, b in zip(fort.stpnt(0.0, ndim=2), c.stpnt(0.0, ndim=2)))


def test_fortran_compile_error_is_one_line_with_file_and_line(tmp_path):
    bad = tmp_path / "bad.f90"
    bad.write_text((EXAMPLES / "ab.f90").read_text().replace("  U1 = U(1)\n", "  U1 = U(1) +\n"))
    line = bad.read_text().splitlines().index("  U1 = U(1) +") + 1
    with pytest.raises(BuildError) as err:
        load_equations(bad)
    msg = str(err.value)
    assert "\n" not in msg and f"bad.f90 line {line}: Error" in msg


def test_fixed_form_f77_user_file(tmp_path):
    # the same ab model in fixed form (columns 7-72), as old AUTO demos are written
    f = tmp_path / "abfix.f77"
    f.write_text(
        "      SUBROUTINE FUNC(NDIM,U,ICP,PAR,IJAC,F,DFDU,DFDP)\n"
        "      IMPLICIT DOUBLE PRECISION (A-H,O-Z)\n"
        "      DIMENSION U(NDIM),PAR(*),F(NDIM),DFDU(NDIM,NDIM),DFDP(NDIM,*)\n"
        "      E=EXP(U(2))\n"
        "      F(1)=-U(1)+PAR(1)*(1-U(1))*E\n"
        "      F(2)=-U(2)+PAR(1)*PAR(2)*(1-U(1))*E-PAR(3)*U(2)\n"
        "      END\n"
        "      SUBROUTINE STPNT(NDIM,U,PAR,T)\n"
        "      IMPLICIT DOUBLE PRECISION (A-H,O-Z)\n"
        "      DIMENSION U(NDIM),PAR(*)\n"
        "      PAR(1)=0.0D0\n      PAR(2)=14.0D0\n      PAR(3)=2.0D0\n"
        "      U(1)=0.0D0\n      U(2)=0.0D0\n      END\n")
    fort, c = load_equations(f), load_equations(EXAMPLES / "ab.c")
    u, par = np.array([0.3, 1.2]), np.r_[0.11, 14.0, 2.0, np.zeros(33)]
    assert np.array_equal(fort.func(u, par)[0], c.func(u, par)[0])
    res = run({"NDIM": 2, "ICP": [1], "NMX": 60, "RL1": 0.15, "ISP": 1}, f)
    assert res.special("LP")[0].par[0] == pytest.approx(0.105738978272, abs=1e-9)


def test_fortran_file_without_func_is_named(tmp_path):
    f = tmp_path / "nofunc.f"
    f.write_text("      SUBROUTINE STPNT(NDIM,U,PAR,T)\n      END\n")
    with pytest.raises(BuildError, match="no SUBROUTINE FUNC"):
        load_equations(f)


def test_fortran_getp_reaches_the_kernel(tmp_path):
    # PVLS stores GETP('NRM', 1, U) in PAR(4): the L2 norm of U(1) over the orbit
    text = (EXAMPLES / "ab.f90").read_text().replace(
        "SUBROUTINE PVLS\nEND SUBROUTINE PVLS\n",
        "SUBROUTINE PVLS(NDIM,U,PAR)\n  INTEGER NDIM\n  DOUBLE PRECISION U(NDIM), PAR(*), GETP\n"
        "  PAR(4) = GETP('NRM', 1, U)\nEND SUBROUTINE PVLS\n")
    f = tmp_path / "abp.f90"
    f.write_text(text)
    res = run(EXAMPLES / "c.abf.1", f, outdir=tmp_path)
    for p in res.labelled:
        assert p.par[3] == pytest.approx(abs(p.u[0][0]), rel=1e-12, abs=1e-300)
