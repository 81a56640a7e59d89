"""Timeouts and signals stop every kind of run, with the shell's exit statuses (issue 20).

`--in-process --timeout` is honoured (at the next accepted point, or by ending the
process when the run is stuck in user code, files saved first); SIGTERM stops an
in-process run stuck in user code; SIGTERM to the whole process group is a
'terminated' exit 143 (128 + 15; Ctrl-C stays 130), not a crash of the child; and a
process that user code forks does not outlive the run holding its stdout.
The user files: tests/models/crashy.c ($ABHV_TEST_CRASH=func:loop: stuck in func
after 7 points) and a forking one written here.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import pytest

from abhv_auto.engine import io as aio
from abhv_auto.engine.build import load_equations
from abhv_auto.engine.errors import FormatWarning, RunTimeout
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"
CRASHY = REPO / "tests" / "models" / "crashy.c"
CRASHY_C = "NDIM=1, IPS=1, ICP=[1], NMX=40, NPR=5, DS=0.01, DSMAX=0.01"
AB_C = "NDIM=2, IPS=1, ICP=[1], NMX=150, NPR=50, RL1=0.15, DS=0.01, DSMAX=0.05, UZR={1: 0.1}"

FORKER_C = textwrap.dedent("""
    #include "auto_f2c.h"
    #include <stdio.h>
    #include <stdlib.h>
    #include <unistd.h>
    /* u' = p - u; stpnt forks a process that sleeps for two minutes holding the
       run's stdout and stderr, and leaves its pid in $ABHV_TEST_PIDFILE */
    int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
             integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
    { (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp; f[0] = par[0] - u[0]; return 0; }
    int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
    {
        (void)ndim; (void)t;
        pid_t p = fork();
        if (p == 0) { sleep(120); _exit(0); }
        const char *where = getenv("ABHV_TEST_PIDFILE");
        if (where) { FILE *f = fopen(where, "w"); if (f) { fprintf(f, "%d\\n", (int)p); fclose(f); } }
        u[0] = 0.0; par[0] = 0.0;
        return 0;
    }
    int bcnd() { return 0; }
    int icnd() { return 0; }
    int fopt() { return 0; }
    int pvls() { return 0; }
""")


def _env(**extra):
    e = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    e.pop("ABHV_AUTO_DEBUG", None)
    e.update(extra)
    return e


def _points_in(b: Path) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        return sum(len(br) for br in aio.read_b(b))


def _start_stuck_run(tmp_path, *extra, new_session=False):
    """`abhv-auto run` of crashy stuck in func after 7 points; returns once b. holds them."""
    c = tmp_path / "c.cr"
    c.write_text(CRASHY_C + "\n")
    # crashy.c creates the mark on entering the loop; beside tmp_path, not in the output
    mark = tmp_path.parent / f"{tmp_path.name}.in-func-loop"
    p = subprocess.Popen([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(CRASHY),
                          "-o", str(tmp_path), *extra],
                         env=_env(ABHV_TEST_CRASH="func:loop", ABHV_TEST_LOOP_MARK=str(mark)),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=new_session)
    deadline = time.monotonic() + 120   # a safety limit, not a measured time
    while time.monotonic() < deadline and p.poll() is None and not mark.exists():
        time.sleep(0.05)
    return p


def test_in_process_timeout_stops_a_run_stuck_in_user_code(tmp_path):
    p = _start_stuck_run(tmp_path, "--in-process", "--timeout", "2")
    try:
        out, err = p.communicate(timeout=90)   # ignored, the run would loop for ever
    finally:
        p.kill()
        p.wait(timeout=30)
    assert p.returncode == 1, err
    lines = [ln for ln in err.splitlines() if not ln.startswith("abhv-auto: building")]
    assert len(lines) == 1 and lines[0].startswith("abhv-auto: error:"), err
    assert "did not finish in 2 s" in lines[0] and str(tmp_path / "b.cr") in lines[0]
    assert _points_in(tmp_path / "b.cr") == 7
    assert sorted(f.name for f in tmp_path.iterdir()) == ["b.cr", "c.cr", "d.cr", "s.cr"]


def test_in_process_sigterm_stops_a_run_stuck_in_user_code(tmp_path):
    p = _start_stuck_run(tmp_path, "--in-process")
    try:
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=90)   # before: only SIGKILL stopped it
    finally:
        p.kill()
        p.wait(timeout=30)
    assert p.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "Traceback" not in err
    assert _points_in(tmp_path / "b.cr") == 7


def test_sigterm_to_the_process_group_is_terminated_143(tmp_path):
    """`kill -TERM -PGID` (a service manager, a batch system) reaches the kernel's child
    too: that is the run being terminated, not user code being killed."""
    p = _start_stuck_run(tmp_path, new_session=True)
    try:
        os.killpg(p.pid, signal.SIGTERM)
        out, err = p.communicate(timeout=90)
    finally:
        p.kill()
        p.wait(timeout=30)
    assert p.returncode == 143, err
    assert "terminated (SIGTERM)" in err and "killed by" not in err
    assert _points_in(tmp_path / "b.cr") == 7


def test_in_process_api_timeout_raises_at_the_next_point(tmp_path):
    """run(isolate=False, timeout=...) stops at the first point after the time is up:
    RunTimeout with every accepted point, files complete (each point here takes 20 ms
    of a slow progress callback, 150 of them would take 3 s)."""
    ab = load_equations(AB)

    def slow(point):
        time.sleep(0.02)
    with pytest.raises(RunTimeout) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", isolate=False, timeout=0.5, progress=slow)
    n = len(info.value.result.points)
    assert 0 < n < 150
    assert _points_in(tmp_path / "b.ab") == n


def test_a_process_forked_by_user_code_ends_with_the_run(tmp_path):
    src = tmp_path / "forker.c"
    src.write_text(FORKER_C)
    c = tmp_path / "c.fk"
    c.write_text(CRASHY_C + "\n")
    pidfile = tmp_path / "grandchild.pid"
    p = subprocess.Popen([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(src),
                          "-o", str(tmp_path)], env=_env(ABHV_TEST_PIDFILE=str(pidfile)),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    grandchild = None
    try:
        # the pipes reach their end only when every holder is gone: before, the sleeper
        # held them for its two minutes
        out, err = p.communicate(timeout=90)
        grandchild = int(pidfile.read_text())
        assert p.returncode == 0, err
        assert "wrote" in out
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and _alive(grandchild):
            time.sleep(0.1)
        assert not _alive(grandchild)
    finally:
        p.kill()
        p.wait(timeout=30)
        if grandchild is None and pidfile.exists():
            grandchild = int(pidfile.read_text() or 0) or None
        if grandchild is not None and _alive(grandchild):
            os.kill(grandchild, signal.SIGKILL)


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for init to reap it counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"
