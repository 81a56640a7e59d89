"""A rerun into the same output directory never costs the previous results (issue 20).

The previous b./s./d. stay byte-identical until the new run has accepted its first
point (engine/outlock.OutputSet): a run the kernel refuses at its start, a crash in
the first call of the user code, a start record of the wrong NDIM leave them as they
were, and a write that fails (a full disk, a file size limit) puts them back.  Both
the isolated (child process) path and the in-process one, both writers.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.build import load_equations
from abhv_auto.engine.errors import AbhvAutoError, KernelError
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"
AB_C = "NDIM=2, IPS=1, ICP=[1], NMX=150, NPR=50, RL1=0.15, DS=0.01, DSMAX=0.05, UZR={1: 0.1}"
CRASHY_C = "NDIM=1, IPS=1, ICP=[1], NMX=40, NPR=5, DS=0.01, DSMAX=0.01"

#: u' = f(u, p) whose start the kernel must refuse: $ABHV_TEST_START picks how
START_FAIL_C = textwrap.dedent("""
    #include "auto_f2c.h"
    #include <math.h>
    #include <stdlib.h>
    #include <string.h>
    int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
             integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
    {
        const char *how = getenv("ABHV_TEST_START");
        (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
        if (how && !strcmp(how, "nan")) f[0] = NAN;
        else if (how && !strcmp(how, "noroot")) f[0] = u[0] * u[0] + 1.0 + 0.0 * par[0];
        else f[0] = par[0] - u[0];
        return 0;
    }
    int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
    { (void)ndim; (void)t; u[0] = 0.5; par[0] = 0.0; return 0; }
    int bcnd() { return 0; }
    int icnd() { return 0; }
    int fopt() { return 0; }
    int pvls() { return 0; }
""")


@pytest.fixture(scope="module")
def startfail(tmp_path_factory):
    src = tmp_path_factory.mktemp("startfail") / "startfail.c"
    src.write_text(START_FAIL_C)
    return load_equations(src)


def _previous_set(ab, out, writer="c"):
    run(AB_C, ab, outdir=out, name="ab", writer=writer)
    files = {k: (out / f"{k}.ab").read_bytes() for k in "bsd"}
    assert all(files.values())
    return files


def _same(out, before):
    assert {k: (out / f"{k}.ab").read_bytes() for k in "bsd"} == before
    assert sorted(p.name for p in out.iterdir()) == ["b.ab", "d.ab", "s.ab"]   # nothing hidden


CASES = {
    # (constants, which equations, $ABHV_TEST_START / $ABHV_TEST_CRASH, restart)
    "DSMIN > DSMAX": (AB_C + ", DSMIN=0.1", "ab", None, False),
    "no convergence at the start": (CRASHY_C + ", ITNW=5", "startfail", "noroot", False),
    "NaN at the start": (CRASHY_C, "startfail", "nan", False),
    "segfault in the first func call": (CRASHY_C + ", PAR={1: 0.1}", "crashy", "func:segv", False),
    # a record with fewer components than NDIM (one with more is AUTO's restart from a
    # curve point: its state part is taken): crashy's NDIM = 1 record for ab's NDIM = 2
    "start record of the wrong NDIM": (AB_C + ", IRS=1", "ab", None, True),
}


# A segfault in user code ends an in-process run's interpreter by design (that is what
# isolation is for), so that one case runs isolated only.
START_FAILURES = [pytest.param(case, isolate, id=f"{case}-{'isolated' if isolate else 'in-process'}")
                  for case in CASES for isolate in (True, False)
                  if isolate or CASES[case][2] != "func:segv"]


@pytest.mark.parametrize("case,isolate", START_FAILURES)
def test_a_rerun_refused_at_its_start_keeps_the_previous_files(ab, crashy, startfail, tmp_path,
                                                               monkeypatch, case, isolate):
    text, which, mode, restart = CASES[case]
    eq = {"ab": ab, "crashy": crashy, "startfail": startfail}[which]
    monkeypatch.setenv("ABHV_TEST_START", mode or "")
    monkeypatch.setenv("ABHV_TEST_CRASH", mode or "")
    for writer in ("c", "python"):
        out = tmp_path / writer
        before = _previous_set(ab, out, writer)
        record = None
        if restart:
            run(CRASHY_C, crashy, outdir=tmp_path / "ndim1", name="rec")
            record = tmp_path / "ndim1" / "s.rec"
        with pytest.raises(AbhvAutoError) as info:
            run(text, eq, outdir=out, name="ab", isolate=isolate, writer=writer, restart=record)
        assert info.value.result.points == []
        _same(out, before)
        if isinstance(info.value, KernelError):
            assert "previous b./s./d. files" in str(info.value) and "kept" in str(info.value)


@pytest.mark.parametrize("isolate", [True, False], ids=["isolated", "in-process"])
def test_a_rerun_that_accepts_points_replaces_the_set(ab, crashy, tmp_path, monkeypatch, isolate):
    """From the first accepted point on, the new run's files are the files: a crash
    after 7 points leaves those 7 (not the previous 29-point set, not a mixture)."""
    before = _previous_set(ab, tmp_path)
    monkeypatch.setenv("ABHV_TEST_CRASH", "func:exit3")
    with pytest.raises(AbhvAutoError) as info:
        run(CRASHY_C, crashy, outdir=tmp_path, name="ab", isolate=True)
    n = len(info.value.result.points)
    assert n == 7
    bif = aio.read_b(tmp_path / "b.ab")
    assert sum(len(br) for br in bif) == n
    assert bif[0].data[-1][0] == pytest.approx(info.value.result.points[-1].par[0], rel=1e-9)
    assert [r.lab for r in aio.read_s(tmp_path / "s.ab")] == [p.lab for p in info.value.result.labelled]
    assert (tmp_path / "b.ab").read_bytes() != before["b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.ab", "d.ab", "s.ab"]
    monkeypatch.delenv("ABHV_TEST_CRASH")
    res = run(AB_C, ab, outdir=tmp_path, name="ab", isolate=isolate)   # and a good run after it
    assert (tmp_path / "b.ab").read_bytes() == before["b"] and res.points


_FULL_DISK_SCRIPT = """
import resource, signal, sys
from pathlib import Path
from abhv_auto.engine.runner import run
from abhv_auto.engine.build import load_equations
from abhv_auto.engine.errors import KernelError
out, isolate, writer, limit = Path(sys.argv[1]), sys.argv[2] == "1", sys.argv[3], int(sys.argv[4])
eq = load_equations({ab!r})
if limit:   # a file size limit: every write past `limit` bytes fails (EFBIG)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
try:
    run({c!r}, eq, outdir=out, name="ab", isolate=isolate, writer=writer)
    print("NO ERROR")
except KernelError as exc:
    print("KERNELERROR", exc)
"""


def _full_disk_run(out, isolate, writer, limit=0):
    script = _FULL_DISK_SCRIPT.format(ab=str(AB), c=AB_C)
    p = subprocess.run([sys.executable, "-c", script, str(out), "1" if isolate else "0", writer,
                        str(limit)], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PYTHONPATH=str(REPO / "src")))
    assert "Traceback" not in p.stderr, p.stderr
    return p.stdout


@pytest.mark.parametrize("writer", ["c", "python"])
@pytest.mark.parametrize("isolate", [True, False], ids=["isolated", "in-process"])
def test_a_write_that_fails_puts_the_previous_files_back(ab, tmp_path, isolate, writer):
    """A file size limit of 3000 bytes: the new d. file fails a few points in (after
    the first accepted point, so the new files had taken the names)."""
    before = _previous_set(ab, tmp_path, writer)
    text = _full_disk_run(tmp_path, isolate, writer, limit=3000)
    assert text.startswith("KERNELERROR") and "File too large" in text, text
    assert "previous b./s./d. files" in text
    assert str(tmp_path / "d.ab") in text or writer == "python"   # names the file, not its hidden name
    _same(tmp_path, before)


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small tmpfs needs root")
@pytest.mark.parametrize("isolate", [True, False], ids=["isolated", "in-process"])
def test_a_full_disk_keeps_the_previous_files(ab, tmp_path, isolate):
    """A real ENOSPC: a 512 KiB tmpfs holding the previous set and a filler that leaves
    2 KiB free."""
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mnt)],
                      capture_output=True, timeout=30).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        before = _previous_set(ab, mnt)
        free = os.statvfs(mnt).f_bavail * os.statvfs(mnt).f_frsize
        (mnt / "filler").write_bytes(b"x" * (free - 2048))
        text = _full_disk_run(mnt, isolate, "c")
        assert text.startswith("KERNELERROR") and "No space left" in text, text
        (mnt / "filler").unlink()
        _same(mnt, before)
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True, timeout=30)


def test_symlinked_and_special_files(ab, tmp_path):
    """b. a link to a file elsewhere: a refused rerun keeps the target's content and the
    link, a good one replaces the content at the target (the link stays); d. a link to
    /dev/null: written in place, nothing hidden beside it."""
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    run(AB_C, ab, outdir=out, name="ab")
    target = elsewhere / "kept.b"
    target.write_bytes((out / "b.ab").read_bytes())
    (out / "b.ab").unlink()
    (out / "b.ab").symlink_to(target)
    (out / "d.ab").unlink()
    (out / "d.ab").symlink_to("/dev/null")
    before = target.read_bytes()
    with pytest.raises(KernelError):
        run(AB_C, ab, outdir=out, name="ab", DSMIN=0.1)
    assert target.read_bytes() == before and (out / "b.ab").is_symlink()
    res = run(AB_C, ab, outdir=out, name="ab", NMX=20)
    assert (out / "b.ab").is_symlink() and (out / "d.ab").is_symlink()
    assert sum(len(br) for br in aio.read_b(out / "b.ab")) == len(res.points) == 20
    assert sorted(p.name for p in out.iterdir()) == ["b.ab", "d.ab", "s.ab"]
    assert sorted(p.name for p in elsewhere.iterdir()) == ["kept.b"]
