"""The stock AUTO-07p wrapper (abhv_auto.oracle.auto07p) against AUTO's own golden runs.

Our compile of the user files must reproduce AUTO's own runs in tests/data/auto07p, and each
failure mode of the always-exit-0 executable must surface as Auto07pError naming its cause.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from abhv_auto.oracle import auto07p
from abhv_auto.oracle.auto07p import Auto07pError
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.io import read_b

pytestmark = pytest.mark.auto07p

REPO_ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = REPO_ROOT / "tests" / "data" / "auto07p"

# Tiny AUTO-style user files (the problems of the golden runs, tests/data/auto07p/README.md).
PF_C = r"""
#include "auto_f2c.h"
/* pitchfork u' = p u - u^3, started from p = -1, u = 0 */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{ f[0] = par[0] * u[0] - u[0] * u[0] * u[0]; return 0; }
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ par[0] = -1.0; u[0] = 0.0; return 0; }
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
"""

AB_C = r"""
#include <math.h>
#include "auto_f2c.h"
/* A->B reaction: u1' = -u1 + p1 (1-u1) e^u2, u2' = -u2 + p1 p2 (1-u1) e^u2 - p3 u2 */
int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
         integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
{
  doublereal e = exp(u[1]);
  f[0] = -u[0] + par[0] * (1.0 - u[0]) * e;
  f[1] = -u[1] + par[0] * par[1] * (1.0 - u[0]) * e - par[2] * u[1];
  return 0;
}
int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
{ par[0] = 0.0; par[1] = 14.0; par[2] = 2.0; u[0] = 0.0; u[1] = 0.0; return 0; }
int bcnd() { return 0; }
int icnd() { return 0; }
int fopt() { return 0; }
int pvls() { return 0; }
"""

REL = 1e-9
ABS_FLOOR = 1e-12  # for values that are exactly 0 in the golden file


@pytest.fixture(scope="module", autouse=True)
def _stock_auto():
    if not auto07p.available():   # never apt-get from a test (no network, no 30 min wait)
        pytest.skip(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("auto07p_src")
    paths = {"pf": d / "pf.c", "ab": d / "ab.c"}
    paths["pf"].write_text(PF_C)
    paths["ab"].write_text(AB_C)
    return paths


@pytest.fixture(scope="module")
def ab1(sources, tmp_path_factory) -> auto07p.AutoRun:
    return auto07p.run(EXAMPLES / "ab" / "c.ab.1", sources["ab"],
                       workdir=tmp_path_factory.mktemp("ab1"))


def assert_same_points(ours: list[dict], golden: list[dict]) -> None:
    """Same labels, types and branches; every column equal to REL relative."""
    assert [(p["br"], p["lab"], p["ty"]) for p in ours] == \
           [(p["br"], p["lab"], p["ty"]) for p in golden]
    for mine, ref in zip(ours, golden):
        assert mine["pt"] == ref["pt"], (mine, ref)
        assert mine.keys() == ref.keys()
        for key, value in ref.items():
            if isinstance(value, float):
                assert math.isclose(mine[key], value, rel_tol=REL, abs_tol=ABS_FLOOR), \
                    (mine["lab"], key, mine[key], value)


def assert_same_diagram(ours: Path, golden: Path) -> None:
    """Every row of every branch, not just the labelled ones, matches the golden b. file."""
    mine, ref = read_b(ours), read_b(golden)
    assert len(mine) == len(ref)
    for bm, br in zip(mine, ref):
        assert list(bm.columns) == list(br.columns)
        assert list(bm.pt) == list(br.pt) and list(bm.ty) == list(br.ty)
        assert bm.data.shape == br.data.shape
        assert bm.data == pytest.approx(br.data, rel=REL, abs=ABS_FLOOR)


def by_type(points: list[dict], name: str) -> list[dict]:
    return [p for p in points if p["type_name"] == name]


def test_availability_reported():
    assert auto07p.available()
    assert auto07p.unavailable_reason() is None


def test_pitchfork_reproduces_golden_run(sources, tmp_path):
    run = auto07p.run(EXAMPLES / "pf" / "c.pf", sources["pf"], workdir=tmp_path)
    assert run.name == "pf"
    assert run.b == tmp_path / "b.pf" and run.s == tmp_path / "s.pf" and run.d == tmp_path / "d.pf"
    ours = auto07p.labelled_points(run.b)
    assert_same_points(ours, auto07p.labelled_points(EXAMPLES / "pf" / "b.pf"))
    assert_same_diagram(run.b, EXAMPLES / "pf" / "b.pf")
    # Independent truth: the pitchfork is at p = 0, and both bifurcating branches are there.
    (bp,) = by_type(ours, "BP")
    assert abs(bp["PAR(1)"]) <= 1e-6
    assert sorted(p["br"] for p in ours).count(2) == 2


def test_ab_equilibria_reproduce_golden_run(ab1):
    assert ab1.name == "ab.1" and ab1.b.name == "b.ab.1"
    ours = ab1.labelled_points()
    assert_same_points(ours, auto07p.labelled_points(EXAMPLES / "ab" / "b.ab.1"))
    assert_same_diagram(ab1.b, EXAMPLES / "ab" / "b.ab.1")
    assert [p["PAR(1)"] for p in by_type(ours, "LP")] == \
        pytest.approx([0.10573897826, 0.088931846186], rel=1e-9)
    assert [p["PAR(1)"] for p in by_type(ours, "HB")] == pytest.approx([0.13089964372], rel=1e-9)


def test_ab_timings_parsed(ab1):
    (line,) = [ln for ln in ab1.stdout.splitlines() if "Total Time" in ln]
    assert ab1.solver_seconds == float(line.split()[-1])
    assert 0 < ab1.solver_seconds <= ab1.elapsed  # AUTO times itself inside the process


def test_restart_from_hopf_gives_lp_of_cycles(ab1, sources, tmp_path):
    run = auto07p.run(EXAMPLES / "ab" / "c.ab.2", sources["ab"], restart=ab1.s,
                      workdir=tmp_path)
    ours = run.labelled_points()
    assert_same_points(ours, auto07p.labelled_points(EXAMPLES / "ab" / "b.ab.2"))
    assert_same_diagram(run.b, EXAMPLES / "ab" / "b.ab.2")
    (lpc,) = by_type(ours, "LP")
    assert lpc["ty"] == 5 and lpc["br"] == -4  # LP of cycles on the periodic branch from label 4
    assert lpc["PAR(1)"] == pytest.approx(0.10550742057, rel=1e-9)
    assert lpc["PERIOD"] == pytest.approx(25.388212818, rel=1e-8)


def test_constants_as_text_and_explicit_name(sources, tmp_path):
    text = (EXAMPLES / "pf" / "c.pf").read_text()
    run = auto07p.run(text, sources["pf"], workdir=tmp_path, name="pitch")
    assert run.b == tmp_path / "b.pitch" and (tmp_path / "s.pitch").is_file()
    assert [p["type_name"] for p in run.labelled_points()] == ["EP", "BP", "EP", "EP", "EP"]


def test_without_workdir_files_stay_in_rundir(sources):
    run = auto07p.run(EXAMPLES / "pf" / "c.pf", sources["pf"])
    try:
        assert run.b == run.rundir / "b.pf" and run.b.stat().st_size > 0
        assert not (run.rundir / "fort.7").exists()
    finally:
        for f in run.rundir.iterdir():
            f.unlink()
        run.rundir.rmdir()


def _ab1_with(extra: str) -> str:
    return (EXAMPLES / "ab" / "c.ab.1").read_text() + extra + "\n"


def test_unknown_constant_raises(sources):
    with pytest.raises(Auto07pError, match="Unknown AUTO constant FOO"):
        auto07p.run(_ab1_with("FOO=1"), sources["ab"])


def test_missing_restart_label_raises(sources):
    with pytest.raises(Auto07pError, match="Restart label 77 not found"):
        auto07p.run(_ab1_with("IRS=77"), sources["ab"], restart=EXAMPLES / "ab" / "s.ab.1")


def test_missing_restart_file_raises(sources):
    with pytest.raises(Auto07pError, match="could not be found"):
        auto07p.run(_ab1_with("IRS=4"), sources["ab"])
    with pytest.raises(Auto07pError, match="restart file .*nonexistent.* does not exist"):
        auto07p.run(_ab1_with("IRS=4"), sources["ab"], restart="/nonexistent/s.x")


def test_bad_value_raises(sources):
    text = (EXAMPLES / "pf" / "c.pf").read_text().replace("NMX= 50", "NMX= abc")
    with pytest.raises(Auto07pError, match=r"bad value on line +3"):
        auto07p.run(text, sources["pf"])


def test_error_class_is_a_project_error():
    assert issubclass(Auto07pError, AbhvAutoError)


def test_timeout_raises(tmp_path):
    hang = tmp_path / "hang.c"
    hang.write_text(PF_C.replace("{ par[0] = -1.0;", "{ volatile int spin = 1; while (spin) {} "
                                                      "par[0] = -1.0;"))
    with pytest.raises(Auto07pError, match="timed out after 1 s"):
        auto07p.run(EXAMPLES / "pf" / "c.pf", hang, timeout=1)


def test_compile_error_raises(tmp_path):
    broken = tmp_path / "broken.c"
    broken.write_text(PF_C.replace("int pvls() { return 0; }", ""))  # all six are required
    with pytest.raises(Auto07pError, match=r"(?s)linking of .*broken\.c.*pvls"):
        auto07p.build_executable(broken)


def test_build_cache_by_content(tmp_path, monkeypatch, sources):
    monkeypatch.setenv("ABHV_AUTO_CACHE", str(tmp_path / "cache"))
    exe = auto07p.build_executable(sources["pf"])
    assert exe.parent == tmp_path / "cache" / "auto07p" and os.access(exe, os.X_OK)
    stamp = exe.stat().st_mtime_ns
    assert auto07p.build_executable(str(sources["pf"])) == exe
    assert exe.stat().st_mtime_ns == stamp  # reused, not rebuilt
    changed = tmp_path / "pf.c"
    changed.write_text(PF_C + "\n/* different content */\n")
    assert auto07p.build_executable(changed) != exe
    assert not list((tmp_path / "cache" / "auto07p").glob(".build-*"))  # no leftovers


def test_stock_header_used_not_a_neighbour(tmp_path):
    # A wrong auto_f2c.h beside the source must not be picked up: the oracle is stock AUTO.
    (tmp_path / "auto_f2c.h").write_text("#error not the stock header\n")
    src = tmp_path / "pf.c"
    src.write_text(PF_C + "\n/* built beside a poisoned header */\n")  # new content: no cache hit
    assert auto07p.build_executable(src).is_file()


def test_unavailable_is_reported_not_raised(monkeypatch, tmp_path, sources):
    # As a non-root user with the library gone: no apt-get, a False and a reason naming both.
    monkeypatch.setattr(auto07p, "AUTO_LIB", tmp_path / "libauto_c.a")
    monkeypatch.setattr(auto07p.os, "geteuid", lambda: 1000)
    monkeypatch.setattr(auto07p, "_install_failure", None)
    assert not auto07p.available()
    assert auto07p.ensure_installed() is False
    reason = auto07p.unavailable_reason()
    assert str(tmp_path / "libauto_c.a") in reason and "not root" in reason
    with pytest.raises(Auto07pError, match="libauto_c.a"):
        auto07p.build_executable(sources["pf"])
