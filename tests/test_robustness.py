"""Nothing kills the run or the interpreter, nothing is lost (issue 12).

One test per finding of the campaign of bad inputs: crashes in user code end
the child only (UserCodeCrash naming signal, routine, last point and files),
Ctrl-C and SIGTERM stop within a second with complete files, files are never
spliced or cut unreadably, AUTO's format limits are enforced before a run,
and every bad input is one line (CLI) or one project exception (API).
The broken user file is tests/models/crashy.c: $ABHV_TEST_CRASH picks how
and where it fails, a few points into the run.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from pathlib import Path

import pytest

from abhv_auto import cli
from abhv_auto.engine import io as aio
from abhv_auto.engine.build import load_equations
from abhv_auto.engine.errors import (AbhvAutoError, BuildError, ConstantsError, FormatWarning,
                                     KernelError, OutputBusy, OutputError, RunInterrupted,
                                     RunTimeout, UserCodeCrash)
from abhv_auto.engine.outlock import OutputLock
from abhv_auto.engine.runner import run

REPO = Path(__file__).resolve().parents[1]
CRASHY = REPO / "tests" / "models" / "crashy.c"
AB = REPO / "examples" / "ab.c"
AB8 = REPO / "examples" / "ab8.c"
#: u' = p - u from p = 0 in steps of 0.01: PAR(1) passes 0.05 at the 7th point
CRASHY_C = "NDIM=1, IPS=1, ICP=[1], NMX=40, NPR=5, DS=0.01, DSMAX=0.01"
AB_C = "NDIM=2, IPS=1, ICP=[1], NMX=150, NPR=50, RL1=0.15, DS=0.01, DSMAX=0.05, UZR={1: 0.1}"


@pytest.fixture
def crash_mode(monkeypatch):
    def set_mode(mode):
        monkeypatch.setenv("ABHV_TEST_CRASH", mode)
    return set_mode


def default_sigint():
    """preexec_fn of every child a signal test starts: SIGINT back to its default, so
    that the child's Python installs its KeyboardInterrupt handler even when the suite
    itself was started with SIGINT ignored (`make test &` from a script, issue 21)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def stop(proc):
    """Kill a child a test started, if it still runs, and reap it (for a `finally`)."""
    if proc.poll() is None:
        proc.kill()
    proc.communicate(timeout=60)


def cli_run(*args, env=None, timeout=120, **kw):
    e = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    e.pop("ABHV_AUTO_DEBUG", None)
    e.update(env or {})
    if "stdout" not in kw:
        kw["capture_output"] = True
    return subprocess.run([sys.executable, "-m", "abhv_auto", *map(str, args)], env=e,
                          text=True, timeout=timeout, **kw)


def one_line_error(proc):
    """CLI exit 1 with one line on stderr naming the cause, no traceback."""
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    # the progress line of a first compile ("abhv-auto: building ...") is not an error line
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("abhv-auto: building ")]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("abhv-auto: error:"), lines[0]
    return lines[0]


def main_error(capsys, *argv):
    """The same through cli.main in this process (cheaper than a subprocess)."""
    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def readable(files: dict) -> int:
    """Every b./s. file present reads without error (cut last rows warn); points in b."""
    n = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FormatWarning)
        if files.get("b") and Path(files["b"]).exists() and Path(files["b"]).stat().st_size:
            n = sum(len(br) for br in aio.read_b(files["b"]))
        if files.get("s") and Path(files["s"]).exists():
            aio.read_s(files["s"])
    return n


# ------------------------------------------------------------ crash isolation
@pytest.mark.parametrize("mode, signame, routine", [
    ("func:segv", "SIGSEGV", "func"),          # NULL dereference
    ("func:abort", "SIGABRT", "func"),
    ("func:fpe", "SIGFPE", "func"),            # integer division by zero
    ("func:stack", "SIGSEGV", "func"),         # stack overflow
    ("pvls:segv", "SIGSEGV", "pvls"),
    ("stpnt:abort", "SIGABRT", "stpnt"),
])
def test_user_code_signal_is_a_usercodecrash(crashy, crash_mode, tmp_path, mode, signame, routine):
    crash_mode(mode)
    with pytest.raises(UserCodeCrash) as info:
        run(CRASHY_C, crashy, outdir=tmp_path, name="cr")
    e = info.value
    assert e.signal_name == signame and e.routine == routine
    assert signame in str(e) and routine in str(e) and "crashy.c" in str(e)
    if routine == "stpnt":
        assert e.last_point is None and e.result.points == []
        return
    # the last good point is the one before PAR(1) passed 0.05 (steps of 0.01 along u = p)
    assert e.last_point is e.result.points[-1]
    assert 0.04 < e.last_point.par[0] <= 0.05 + 1e-9
    assert f"PAR(1) = {e.last_point.par[0]:.10g}" in str(e)
    assert str(e.files["b"]) in str(e)
    # the files hold exactly the points received, complete
    assert readable(e.files) == len(e.result.points) == e.last_point.ntot


@pytest.mark.parametrize("code", [0, 3])
def test_exit_in_user_code_is_a_crash_not_success(crashy, crash_mode, tmp_path, code):
    crash_mode(f"func:exit{code}")
    with pytest.raises(UserCodeCrash) as info:
        run(CRASHY_C, crashy, outdir=tmp_path, name="cr")
    assert info.value.exitcode == code and f"exit({code})" in str(info.value)
    assert readable(info.value.files) == len(info.value.result.points) > 0


def test_stuck_user_code_times_out(crashy, crash_mode, tmp_path):
    crash_mode("func:loop")
    with pytest.raises(RunTimeout) as info:
        run(CRASHY_C, crashy, outdir=tmp_path, name="cr", timeout=1.5)
    # (how soon it stops is for make bench; here: that it stops, and where)
    assert info.value.routine == "func" and len(info.value.result.points) > 0
    assert readable(info.value.files) == len(info.value.result.points)


def test_crash_via_cli_is_one_line(tmp_path):
    c = tmp_path / "c.cr"
    c.write_text(CRASHY_C + "\n")
    p = cli_run("run", c, "-e", CRASHY, "-o", tmp_path, env={"ABHV_TEST_CRASH": "func:segv"})
    line = one_line_error(p)
    assert "SIGSEGV" in line and "func" in line and "b.cr" in line


def test_in_process_mode_gives_the_same_answers(ab, tmp_path):
    a = run(AB_C, ab, outdir=tmp_path / "a", name="ab")
    b = run(AB_C, ab, outdir=tmp_path / "b", name="ab", isolate=False)
    assert [p.type_name for p in a.labelled] == [p.type_name for p in b.labelled]
    assert [p.par[0] for p in a.points] == [p.par[0] for p in b.points]
    for k in "bsd":
        assert (tmp_path / "a" / f"{k}.ab").read_bytes() == (tmp_path / "b" / f"{k}.ab").read_bytes()


def _same_points(a, b):
    import math
    import numpy as np
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points):
        for name in p.FIELDS:
            x, y = getattr(p, name), getattr(q, name)
            if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
                assert x.dtype == y.dtype and x.shape == y.shape, name
                assert np.array_equal(x, y, equal_nan=True), name
            elif isinstance(x, dict):
                assert x.keys() == y.keys(), name
                assert all(x[k] == y[k] or (math.isnan(x[k]) and math.isnan(y[k])) for k in x)
            elif isinstance(x, float) and math.isnan(x):
                assert math.isnan(y), name
            else:
                assert x == y and type(x) is type(y), name


def test_isolated_points_are_the_in_process_points(ab, tmp_path):
    """The isolated child ships each point as the kernel's flat record
    (abk_point_record) and the parent rebuilds it: every field of every Point is the
    one an in-process run builds from the live abk_point, periodic orbits included
    (t, udot, Floquet multipliers with log|mu|)."""
    data = REPO / "tests" / "data" / "auto07p" / "ab"
    runs = {}
    for isolate in (True, False):
        out = tmp_path / str(isolate)
        one = run(data / "c.ab.1", ab, outdir=out, name="ab.1", isolate=isolate)
        two = run(data / "c.ab.2", ab, restart=out / "s.ab.1", outdir=out, name="ab.2",
                  isolate=isolate, NMX=30)
        runs[isolate] = (one, two)
    for a, b in zip(runs[True], runs[False]):
        _same_points(a, b)
    assert any(p.ev.size for p in runs[True][1].points)


def test_ab8_without_ndim_is_clean(tmp_path):
    """NDIM deleted from the ab8 file: the 8-dimensional func writes past NDIM = 2;
    the run ends cleanly (any project error or a finished run), the files stay
    readable and small."""
    c = "IPS=1, IRS=0, ILP=1, ICP=[1], RL1=0.15\nDS=0.01, DSMIN=0.005, DSMAX=0.05, NMX=100\n"
    try:
        res = run(c, AB8, outdir=tmp_path, name="ab8")
        files = res.files
    except AbhvAutoError as exc:
        files = getattr(exc, "files", None) or getattr(getattr(exc, "result", None), "files", {})
    readable(files or {})
    assert sum(f.stat().st_size for f in tmp_path.iterdir()) < 5_000_000


# ------------------------------------------------------------ Ctrl-C and SIGTERM
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_cli_run_in_a_second_with_complete_files(tmp_path, sig):
    """A run stuck in func: SIGINT/SIGTERM -> exit 130/143 (128 + the signal, as a shell
    reports it; issue 20 asked for SIGTERM's own status), the message says where the files
    are, and they hold every accepted point (how soon: make bench)."""
    c = tmp_path / "c.cr"
    c.write_text(CRASHY_C + "\n")
    mark = tmp_path / "in-func-loop"
    e = dict(os.environ, PYTHONPATH=str(REPO / "src"), ABHV_TEST_CRASH="func:loop",
             ABHV_TEST_LOOP_MARK=str(mark))
    p = subprocess.Popen([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(CRASHY),
                          "-o", str(tmp_path)], env=e, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    b = tmp_path / "b.cr"
    try:
        wait_for_file(mark)     # the run is stuck in func
        p.send_signal(sig)
        out, err = p.communicate(timeout=60)
    finally:
        stop(p)
    assert p.returncode == (130 if sig == signal.SIGINT else 143), err
    assert "Traceback" not in err and str(b) in err
    assert ("interrupted (SIGINT)" if sig == signal.SIGINT else "terminated (SIGTERM)") in err
    assert readable({"b": b, "s": tmp_path / "s.cr"}) == 7


def wait_for_file(path, limit=120.0):
    """Until ``path`` exists (a safety limit, not a measured time)."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline and not path.exists():
        time.sleep(0.05)
    if not path.exists():
        raise AssertionError(f"{path} did not appear within {limit:g} s")


def test_sigint_api_raises_keyboardinterrupt_with_partial_result(crashy, crash_mode, tmp_path):
    crash_mode("func:loop")
    # the handler this test needs, whatever the suite was started with (issue 21 item 9);
    # the SIGINT goes out once the run is stuck in func (the model's mark file), not after
    # a fixed time; timeout: a backstop should the signal be lost
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    done = threading.Event()

    mark = tmp_path / "in-func-loop"
    os.environ["ABHV_TEST_LOOP_MARK"] = str(mark)

    def interrupt():
        try:
            wait_for_file(mark)
        finally:
            if not done.is_set():
                os.kill(os.getpid(), signal.SIGINT)

    watcher = threading.Thread(target=interrupt, daemon=True)
    try:
        watcher.start()
        with pytest.raises(KeyboardInterrupt) as info:
            run(CRASHY_C, crashy, outdir=tmp_path, name="cr", timeout=300)
    finally:
        done.set()
        watcher.join(timeout=130)
        signal.signal(signal.SIGINT, previous)
        os.environ.pop("ABHV_TEST_LOOP_MARK", None)
    e = info.value
    assert isinstance(e, RunInterrupted) and e.signal_name == "SIGINT"
    assert len(e.result.points) == 7
    assert readable(e.result.files) == 7


def test_sigint_on_a_fast_run_never_gives_a_traceback(tmp_path):
    """The race of the campaign (exit 0 one time, a traceback the next): a
    SIGINT at any moment of a short in-process run gives a finished run or
    a clean KeyboardInterrupt, never a cffi 'Exception ignored'."""
    script = textwrap.dedent(f"""
        import os, signal
        from abhv_auto.engine.runner import run
        from abhv_auto.engine.build import load_equations
        eq = load_equations({str(AB)!r})
        for k in range(10):
            def progress(p, at=1 + 13 * k):   # SIGINT at point `at` (past the end: never)
                if p.ntot == at and p.ibr == 1:
                    os.kill(os.getpid(), signal.SIGINT)
            try:
                run({AB_C!r}, eq, outdir={str(tmp_path)!r}, name="ab", isolate=(k % 2 == 0),
                    progress=progress)
                print("done")
            except KeyboardInterrupt as e:
                print("interrupted", len(e.result.points))
    """)
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=300, env=dict(os.environ, PYTHONPATH=str(REPO / "src")),
                       preexec_fn=default_sigint)
    assert p.returncode == 0, p.stderr
    assert "Exception ignored" not in p.stderr and "Traceback" not in p.stderr
    lines = p.stdout.split("\n")
    assert "done" in lines and any(ln.startswith("interrupted") for ln in lines)
    # in-process the run stops at the point the signal came with; isolated, the
    # child may have computed (and streamed) a few more before it saw the request
    for k, ln in enumerate(lines[:10]):
        if ln.startswith("interrupted"):
            n = int(ln.split()[1])
            assert n >= 1 + 13 * k and (k % 2 == 0 or n == 1 + 13 * k)


# ------------------------------------------------------------ files
def test_second_run_into_the_same_files_fails_naming_the_first(ab, tmp_path):
    with OutputLock(tmp_path, "ab", "c.first, "):
        with pytest.raises(OutputBusy) as info:
            run(AB_C, ab, outdir=tmp_path, name="ab")
    assert "c.first" in str(info.value) and f"pid {os.getpid()}" in str(info.value)
    assert not (tmp_path / "b.ab").exists()
    run(AB_C, ab, outdir=tmp_path, name="ab")   # the lock is gone with its holder
    assert not list(tmp_path.glob(".*lock"))


def test_concurrent_cli_runs_never_splice(tmp_path):
    c = tmp_path / "c.cr"
    c.write_text(CRASHY_C + "\n")
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"), ABHV_TEST_CRASH="func:loop")
    first = subprocess.Popen([sys.executable, "-m", "abhv_auto", "run", str(c), "-e", str(CRASHY),
                              "-o", str(tmp_path)], env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not list(tmp_path.glob(".cr.abhv-lock")):
            time.sleep(0.1)
        second = cli_run("run", c, "-e", CRASHY, "-o", tmp_path)
        line = one_line_error(second)
        assert "being written by" in line and str(first.pid) in line
    finally:
        first.send_signal(signal.SIGINT)
        try:
            first.communicate(timeout=60)
        finally:
            stop(first)
    assert readable({"b": tmp_path / "b.cr"}) == 7


def test_cut_last_b_row_is_dropped_with_a_warning(ab, tmp_path):
    res = run(AB_C, ab, outdir=tmp_path, name="ab")
    b = res.files["b"]
    text = b.read_text()
    b.write_text(text[:-30])   # SIGKILL / a full disk in the middle of the last row
    with pytest.warns(FormatWarning, match="cut"):
        bif = aio.read_b(b)
    assert sum(len(br) for br in bif) == len(res.points) - 1


def test_cut_last_s_record_is_dropped_with_a_warning(ab, tmp_path):
    res = run(AB_C, ab, outdir=tmp_path, name="ab")
    s = res.files["s"]
    s.write_text(s.read_text()[:-100])
    with pytest.warns(FormatWarning, match="cut"):
        sols = aio.read_s(s)
    assert [r.lab for r in sols] == [p.lab for p in res.labelled][:-1]


# ------------------------------------------------------------ limits before a run
def test_more_than_9999_labels_refused_before_the_run(ab, tmp_path):
    with pytest.raises(ConstantsError) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", NPR=1, NMX=12000)
    assert info.value.key == "NPR" and "9999" in str(info.value)
    assert not (tmp_path / "b.ab").exists()


def test_label_past_9999_stops_the_kernel_with_readable_files(ab, tmp_path):
    """Labels from special points cannot be counted ahead: the kernel refuses
    label 10000 before it reaches a file."""
    with pytest.raises(KernelError) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", LAB=9998, NPR=0)
    assert "9999" in str(info.value)
    bif = aio.read_b(tmp_path / "b.ab")
    labs = [lab for br in bif for lab in br.lab if lab]
    assert labs == [9998, 9999]
    assert [r.lab for r in aio.read_s(tmp_path / "s.ab")] == [9998, 9999]


@pytest.mark.parametrize("text, key", [
    ("ICP=[10000]", "ICP"),
    ("UZR={10000: 1}", "UZR"),
    ("THL={12000: 1}", "THL"),
    ("NPAR=10000", "NPAR"),
])
def test_parameter_indices_beyond_the_s_header_are_refused(ab, tmp_path, text, key):
    with pytest.raises(ConstantsError) as info:
        run(AB_C + ", " + text, ab, outdir=tmp_path, name="ab")
    assert info.value.key == key and "9999" in str(info.value)


def test_empty_constants_file_refused_not_filling_the_disk(ab, tmp_path, capsys):
    c = tmp_path / "c.empty"
    c.write_text("")
    line = main_error(capsys, "run", c, "-e", AB, "-o", tmp_path)
    assert "NMX" in line and "stopping bound" in line
    assert not (tmp_path / "b.empty").exists()


def test_run_with_a_bound_but_no_nmx_is_allowed(ab, tmp_path):
    res = run("NDIM=2, ICP=[1], RL1=0.05, DS=0.01", ab, outdir=tmp_path, name="ab")
    assert res.points[-1].type_name == "EP" and 0.05 <= res.points[-1].par[0] < 0.06
    assert len(res.points) < 50


@pytest.mark.parametrize("text, key", [
    ("NDIM=2147483647, NMX=10", "NDIM"),
    ("NDIM=100000, NMX=10", "NDIM"),
    ("NDIM=2, IPS=2, NTST=100000000, NMX=10", "NTST"),
])
def test_sizes_beyond_memory_are_refused(ab, tmp_path, text, key):
    with pytest.raises(ConstantsError) as info:
        run(text + ", ICP=[1]", ab, outdir=tmp_path, name="ab")
    assert info.value.key == key and "GiB" in str(info.value)


def test_u_index_beyond_ndim(ab, tmp_path):
    with pytest.raises(ConstantsError) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", U={3: 1})
    assert info.value.key == "U" and "NDIM = 2" in str(info.value)


# ------------------------------------------------------------ one line, never a traceback
@pytest.mark.parametrize("text, key, what", [
    ("NMX=2147483648", "NMX", "2**31"),
    ("NPAR=99999999999", "NPAR", "2**31"),
    ("NPR=2147483648", "NPR", "2**31"),
    ("ITMX=4294967296", "ITMX", "2**31"),
    ("ICP=[2147483648]", "ICP", "9999"),
    ("UZR={2147483648: 1}", "UZR", "9999"),
    ("STOP=['HB2147483648']", "STOP", "2**31"),
    ("NDIM=2147483648", "NDIM", "2**31"),
    ("IRS='HB0'", "IRS", "HB1"),
    ("UZR={1: nan}", "UZR", "finite"),
    ("RL1=inf", "RL1", "finite"),
    ("DS=1e999", "DS", "finite"),
    ("PAR={1: -inf}", "PAR", "finite"),
    ("ICP=" + "[" * 2000 + "1" + "]" * 2000, "ICP", "nested"),
])
def test_bad_values_name_file_line_and_key(tmp_path, capsys, text, key, what):
    c = tmp_path / "c.bad"
    c.write_text("NDIM=2, IPS=1\n" + text + "\n")
    with pytest.raises(ConstantsError) as info:
        run(c, AB, outdir=tmp_path)
    assert info.value.key == key and info.value.line == 2 and info.value.path == str(c)
    assert what in str(info.value)
    line = main_error(capsys, "run", c, "-e", AB, "-o", tmp_path)
    assert key in line and "line 2" in line and str(c) in line


def test_old_style_huge_repeat_count(tmp_path, capsys):
    c = tmp_path / "c.old"
    c.write_text("2 1 0 1\n1000000000*15\n")
    line = main_error(capsys, "run", c, "-e", AB, "-o", tmp_path)
    assert "repeat count" in line and "line 2" in line


def test_non_utf8_names_file_and_line(tmp_path, capsys):
    c = tmp_path / "c.latin"
    c.write_bytes(b"NDIM=2, NMX=5\n# caf\xe9\n")
    line = main_error(capsys, "run", c, "-e", AB, "-o", tmp_path)
    assert "UTF-8" in line and "line 2" in line and str(c) in line


def test_utf8_bom_is_accepted(ab, tmp_path):
    c = tmp_path / "c.bom"
    c.write_bytes(b"\xef\xbb\xbf" + AB_C.encode() + b"\n")
    res = run(c, ab, outdir=tmp_path)
    assert int(res.constants["NDIM"]) == 2 and res.labelled


@pytest.mark.parametrize("make_out", [
    lambda d: d / "afile",                       # -o an existing file
    lambda d: d / "afile" / "sub",               # -o under a file
    lambda d: Path("/proc/abhv-auto-no-such/x"),  # a place nobody can create (root included)
    lambda d: d / ("x" * 300),                   # a name too long
])
def test_bad_output_directory_is_one_line(tmp_path, capsys, make_out):
    (tmp_path / "afile").write_text("x")
    c = tmp_path / "c.ab"
    c.write_text(AB_C + "\n")
    line = main_error(capsys, "run", c, "-e", AB, "-o", make_out(tmp_path))
    assert line.startswith("abhv-auto: error:") and "output directory" in line
    with pytest.raises(OutputError):
        run(c, AB, outdir=make_out(tmp_path))


def test_constants_path_a_directory(tmp_path, capsys):
    line = main_error(capsys, "run", tmp_path, "-e", AB, "-o", tmp_path)
    assert str(tmp_path) in line


def _unreadable_file(tmp_path):
    """A file this process cannot read: mode 0 for a normal user; for root (which reads
    any mode) a write-only procfs file, which refuses reading even to root."""
    c = tmp_path / "c.ab"
    c.write_text(AB_C)
    c.chmod(0)
    if os.geteuid() == 0:
        c = Path("/proc/sys/vm/compact_memory")
    try:
        c.read_bytes()
    except PermissionError:
        return c
    raise AssertionError(f"{c} is readable: no unreadable file for this test")


def test_constants_unreadable(tmp_path, capsys):
    c = _unreadable_file(tmp_path)
    line = main_error(capsys, "run", c, "-e", AB, "-o", tmp_path)
    assert str(c) in line


def test_restart_path_a_directory(tmp_path, capsys):
    c = tmp_path / "c.ab"
    c.write_text(AB_C + ", IRS=2\n")
    line = main_error(capsys, "run", c, "-e", AB, "-s", tmp_path, "-o", tmp_path)
    assert str(tmp_path) in line


@pytest.mark.parametrize("cache", ["file", "proc"])
def test_unusable_cache_directory_is_one_line(tmp_path, cache):
    where = tmp_path / "cachefile" if cache == "file" else Path("/proc/abhv-auto-cache")
    if cache == "file":
        where.write_text("x")
    src = tmp_path / "fresh.c"   # a file never built, so the cache must be written
    src.write_text(AB.read_text() + f"\n/* {tmp_path} */\n")
    c = tmp_path / "c.ab"
    c.write_text(AB_C + "\n")
    p = cli_run("run", c, "-e", src, "-o", tmp_path, env={"ABHV_AUTO_CACHE": str(where)})
    assert "build cache" in one_line_error(p)


def test_empty_equations_file(tmp_path):
    e = tmp_path / "empty.c"
    e.write_text("")
    with pytest.raises(BuildError, match="auto_f2c.h"):
        load_equations(e, kernel=False)


def test_empty_equations_file_in_a_fresh_cache(tmp_path):
    """The first process after abk.h changed (or on an empty cache) parses the header with
    cffi in-line; its FFI has no .error: the same one-line BuildError there too."""
    e = tmp_path / "empty.c"
    e.write_text("")
    code = ("from abhv_auto.engine.build import load_equations\n"
            "from abhv_auto.engine.errors import BuildError\n"
            f"try:\n    load_equations({str(e)!r}, kernel=False)\n"
            "except BuildError as exc:\n    print('BUILDERROR', exc)\n")
    env = dict(os.environ, ABHV_AUTO_CACHE=str(tmp_path / "cache"),
               PYTHONPATH=str(REPO / "src"))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=300)
    assert "BUILDERROR" in r.stdout and "auto_f2c.h" in r.stdout, r.stdout + r.stderr
    assert not (tmp_path / "cache" / "py").exists() or any((tmp_path / "cache" / "py").iterdir())


def test_truncated_cached_library_is_rebuilt(tmp_path, monkeypatch):
    from abhv_auto.engine import build
    monkeypatch.setenv("ABHV_AUTO_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "u.c"
    src.write_text(AB.read_text())
    so = build.build_library(src, kernel=False)
    data = so.read_bytes()
    so.write_bytes(data[: len(data) // 2])    # a crash or a full disk while it was written
    def builds():   # a rebuild recompiles the object or relinks the library (or both)
        return build.BUILD_STATS["compiles"] + build.BUILD_STATS["links"]
    n = builds()
    so2 = build.build_library(src, kernel=False)
    assert so2 == so and builds() >= n + 1
    assert so.read_bytes() == data or build._verified(so)
    # a flipped byte (same size) is caught by the digest
    bad = bytearray(so.read_bytes())
    bad[len(bad) // 2] ^= 0xFF
    so.write_bytes(bytes(bad))
    m = builds()
    build.build_library(src, kernel=False)
    assert builds() >= m + 1 and build._verified(so)


def test_stdout_closed_pipe_and_full_device(tmp_path):
    c = tmp_path / "c.ab"
    c.write_text(AB_C + "\n")
    with open("/dev/full", "w") as full:
        p = cli_run("run", c, "-e", AB, "-o", tmp_path, stdout=full, stderr=subprocess.PIPE)
    assert p.returncode == 1 and "Traceback" not in p.stderr and "Exception ignored" not in p.stderr
    e = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    # a reader that goes away at once: `abhv-auto run ... | true`
    sh = subprocess.run(f"{sys.executable} -m abhv_auto run {c} -e {AB} -o {tmp_path} | true",
                        shell=True, capture_output=True, text=True, env=e, timeout=120)
    assert "Traceback" not in sh.stderr and "Exception ignored" not in sh.stderr


@pytest.mark.parametrize("isolate", [True, False])
def test_failing_progress_callback_stops_the_run_with_readable_files(ab, tmp_path, isolate):
    class Enough(Exception):
        pass

    def progress(p):
        if p.ntot == 20:
            raise Enough("stop here")
    with pytest.raises(Enough) as info:
        run(AB_C, ab, outdir=tmp_path, name="ab", progress=progress, isolate=isolate)
    res = info.value.result
    assert res.points[19].ntot == 20
    assert readable(res.files) >= 20


def test_a_deferring_parent_drains_more_than_a_pipe_holds_in_order():
    """With defer (the CLI's runs) the parent reads the pipe on a timer, not on every
    write, and learns of the child's end from a second pipe: a child that sends three
    times the pipe's capacity must neither block for good nor lose or reorder a frame,
    and its result must still arrive."""
    from abhv_auto.engine import isolation

    n = 3 * isolation.PIPE_BYTES // 200

    def compute(link):
        for i in range(n):
            link.message(1, 1, i, f"note {i:08d} " + "x" * 150)
        return "done"

    seen = []
    out = isolation.run_isolated(compute, seen.append, defer=True)
    assert out.kind == "done" and out.value == "done"
    assert [ev[1][2] for ev in seen] == list(range(n))
    assert all(ev[0] == "M" and ev[1][3].startswith(f"note {k:08d}") for k, ev in enumerate(seen))
