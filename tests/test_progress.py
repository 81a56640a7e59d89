"""A long run says what it does (issue 20): a status line on a terminal, a warning
before a run whose size takes minutes.

The status line (engine/progress.TerminalProgress) shows the points done, the
continuation parameter and a rate, only when stderr is a terminal (here: a pty);
the size estimate is engine/limits.step_seconds.
"""
from __future__ import annotations

import os
import re
import select
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from abhv_auto.engine import limits
from abhv_auto.engine.constants import effective, parse_constants
from abhv_auto.engine.errors import AbhvAutoError
from abhv_auto.engine.progress import TerminalProgress
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
AB = REPO / "examples" / "ab.c"

#: u' = p - u with a func that sleeps 3 ms: at least 2 calls a point, so 200 points take
#: over 1.2 s, past the status line's 1 s delay however fast the machine is
SLOW_C = textwrap.dedent("""
    #include "auto_f2c.h"
    #include <unistd.h>
    int func(integer ndim, const doublereal *u, const integer *icp, const doublereal *par,
             integer ijac, doublereal *f, doublereal *dfdu, doublereal *dfdp)
    { (void)ndim; (void)icp; (void)ijac; (void)dfdu; (void)dfdp;
      usleep(3000); f[0] = par[0] - u[0]; return 0; }
    int stpnt(integer ndim, doublereal t, doublereal *u, doublereal *par)
    { (void)ndim; (void)t; u[0] = 0.0; par[0] = 0.0; return 0; }
    int bcnd() { return 0; }
    int icnd() { return 0; }
    int fopt() { return 0; }
    int pvls() { return 0; }
""")


def _env():
    e = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    e.pop("ABHV_AUTO_DEBUG", None)
    return e


def test_progress_line_on_a_terminal(tmp_path):
    src = tmp_path / "slow.c"
    src.write_text(SLOW_C)
    c = tmp_path / "c.slow"
    c.write_text("NDIM=1, IPS=1, ICP=[1], NMX=200, NPR=0, DS=0.01, DSMAX=0.01\n")
    master, slave = os.openpty()
    p = subprocess.Popen([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(src), "-o",
                          str(tmp_path)], env=_env(), stdout=subprocess.PIPE, stderr=slave,
                         text=True)
    os.close(slave)
    seen = b""
    try:
        while True:
            r, _, _ = select.select([master], [], [], 120)
            if not r:
                break
            try:
                chunk = os.read(master, 4096)
            except OSError:   # EIO: the terminal's other end is closed
                break
            if not chunk:
                break
            seen += chunk
        p.communicate(timeout=120)
    finally:
        p.kill()
        p.wait(timeout=30)
        os.close(master)
    assert p.returncode == 0
    text = seen.decode(errors="replace")
    lines = re.findall(r"abhv-auto: (\d+) points \(BR 1 PT (\d+)\), PAR\(1\) = (\S+), (\S+) points/s",
                       text)
    assert lines, text
    from abhv_auto.engine import io as aio
    branch = aio.read_b(tmp_path / "b.slow")[0]
    par_at = dict(zip(map(abs, branch.pt), branch["PAR(1)"]))
    for n, pt, par, rate in lines:   # the line's PAR(1) is the b. file's at that point
        assert int(n) == int(pt) and float(par) == pytest.approx(par_at[int(pt)], rel=1e-5)
        assert float(rate) > 0
    assert text.endswith("\r\x1b[K")   # erased at the end


def test_no_progress_line_when_stderr_is_not_a_terminal(tmp_path):
    c = tmp_path / "c.ab"
    c.write_text("NDIM=2, IPS=1, ICP=[1], NMX=150, NPR=50, RL1=0.15, DS=0.01, DSMAX=0.05\n")
    p = subprocess.run([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(AB), "-o",
                        str(tmp_path)], env=_env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "points/s" not in p.stderr and "\r" not in p.stderr


def test_progress_redraws_at_most_four_times_a_second():
    class Clock:
        t = 0.0

        def __call__(self):
            return self.t

    class P:
        icp, ibr, ntot = [2], 1, 0
        par = [0.0, 0.0]

    class Out:
        text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    clock, out = Clock(), Out()
    prog = TerminalProgress(out, clock=clock)
    for k in range(1, 301):   # 300 points over 3 s, 100 a second
        clock.t = k * 0.01
        p = P()
        p.ntot, p.par = k, [0.0, k * 0.5]
        prog(p)
    draws = out.text.count("\r")
    assert draws == 9   # at 1.00, 1.25, ..., 3.00 s: nothing in the first second
    assert "abhv-auto: 300 points (BR 1 PT 300), PAR(2) = 150, 100 points/s" in out.text
    prog.close()
    assert out.text.endswith("\r\x1b[K")


@pytest.mark.parametrize("text, slow", [
    ("NDIM=2, IPS=2, NTST=100000, NCOL=4, NMX=150, ICP=[1, 11]", True),   # the runs
    ("NDIM=10000, IPS=1, NMX=10, ICP=[1]", True),
    ("NDIM=2000, IPS=1, NMX=20, ICP=[1]", True),
    ("NDIM=2, IPS=2, NTST=2000, NCOL=4, NMX=150, ICP=[1, 11]", False),   # seconds
    ("NDIM=400, IPS=1, NMX=100, ICP=[1]", False),
])
def test_the_size_estimate_tells_minutes_from_seconds(text, slow):
    c = parse_constants(text)
    line = limits.slow_run_text(c, effective(c))
    assert bool(line) == slow
    if slow:
        assert "minutes" in line or "hours" in line


def test_a_large_run_is_announced_before_it_starts(tmp_path):
    """NDIM = 2000 equilibria: the warning line comes first (CLI: one line on stderr,
    API: a LargeRunWarning); --timeout ends the run itself."""
    c = tmp_path / "c.big"
    c.write_text("NDIM=2000, IPS=1, ICP=[1], NMX=20, DS=0.01\n")
    p = subprocess.run([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(AB), "-o",
                        str(tmp_path), "--timeout", "2"], env=_env(), capture_output=True,
                       text=True, timeout=300)
    lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("abhv-auto: building")]
    assert lines[0].startswith("abhv-auto: warning: NDIM = 2000 is a large run"), p.stderr
    assert "minutes" in lines[0] and "Traceback" not in p.stderr
    with pytest.warns(limits.LargeRunWarning, match="NDIM = 2000"):
        try:
            run(c, AB, timeout=2)
        except AbhvAutoError:
            pass
