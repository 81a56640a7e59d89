"""Child processes for the fuzz: `abhv-auto ...` in a session of its own, with a
timeout, the whole process group killed in a `finally` (a process forked by user
code dies with it), and the outcome classified as tests/fuzzing.py counts it."""
from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Optional, Sequence

from fuzzing import short, unreadable_files

SRC = Path(__file__).resolve().parents[1] / "src"
#: the CLI's documented exit statuses (docs/guide.md): 0 done, 1 an error (one line), 2 a
#: usage error; after a signal 128 + its number: 130 Ctrl-C, 143 SIGTERM (130 before
#: issue 20), 141 a closed stdout - none of which these inputs send
DOCUMENTED = (0, 1, 2)
AFTER_SIGTERM = (130, 143)
START_WAIT = 120.0   # seconds a child may take to get its run going (see abhv_auto)


@dataclass
class Child:
    argv: list
    cwd: Path
    rc: Optional[int]
    out: str
    err: str
    seconds: float
    hung: bool

    def repro(self) -> str:
        tail = self.err.strip().splitlines()[-1:] or ["(nothing on stderr)"]
        return (f"cd {self.cwd} && abhv-auto {' '.join(shlex.quote(a) for a in self.argv)}"
                f" -> exit {self.rc}{' (killed: hang)' if self.hung else ''}: {tail[0][:300]}")


def _kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def abhv_auto(args: Sequence, cwd: Path, timeout: float, env: Optional[dict] = None,
              started: Optional[Callable[[], bool]] = None, term: bool = False) -> Child:
    """`python -m abhv_auto ARGS` in cwd, `timeout` seconds to end.  started: the clock
    starts only once started() holds (the run is under way: a loaded machine may take
    seconds to start Python), checked for at most START_WAIT s; term: then SIGTERM to the
    child (as `kill PID` does)."""
    argv = [str(a) for a in args]
    e = dict(os.environ)
    e["PYTHONPATH"] = str(SRC) + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    e.pop("ABHV_AUTO_DEBUG", None)
    e.update(env or {})
    t0 = time.monotonic()
    p = subprocess.Popen([sys.executable, "-m", "abhv_auto"] + argv, cwd=cwd, env=e,
                         stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True)
    hung = False
    out = err = b""
    try:
        if started is not None:
            while p.poll() is None and not started() and time.monotonic() - t0 < START_WAIT:
                time.sleep(0.05)
            if term and p.poll() is None:
                time.sleep(0.3)   # into the endless loop
                p.send_signal(signal.SIGTERM)
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            hung = True
            _kill_group(p.pid)
            out, err = p.communicate(timeout=30)
    finally:
        _kill_group(p.pid)   # also whatever the child forked and left behind
        if p.poll() is None:
            p.kill()
            p.wait()
    return Child(argv, cwd, p.returncode, out.decode("utf-8", "replace"),
                 err.decode("utf-8", "replace"), time.monotonic() - t0, hung)


def classify(child: Child, *, outdirs: Iterable[Path] = (), allowed=DOCUMENTED) -> tuple:
    """(kind, reproducer) of one finished child."""
    note = child.repro()
    if child.hung:
        return "hang", note
    if "Traceback (most recent call last)" in child.err or "internal error" in child.err:
        return "traceback", note + " | " + short(child.err[-600:], 700)
    if child.rc not in allowed:
        return "traceback", note + " (an exit status cli.py does not document)"
    for d in outdirs:
        bad = unreadable_files(Path(d))
        if bad:
            return "unreadable", f"{note} | {bad[:3]}"
    if child.rc in (1, 2) and not child.err.strip():   # (a signal's death is silent)
        return "wrong", note + " (a failure without its one line on stderr)"
    return ("ok" if child.rc == 0 else "error"), note


def forked(fn, timeout: float):
    """fn() in a forked child of this process (an in-process API call that might not
    end: a serial sweep), killed after `timeout`.  Returns ("ok", value) with fn's
    picklable value, ("raised", (type name, is a project error, message, traceback))
    or ("hang", seconds)."""
    import pickle
    import traceback

    from abhv_auto.engine.errors import AbhvAutoError
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:   # the child: never returns into pytest
        os.close(r)
        os.setpgid(0, 0)   # its own group: whatever it forks is killed with it
        try:
            try:
                msg = ("ok", fn())
            except BaseException as exc:  # noqa: BLE001 - reported to the parent
                msg = ("raised", (type(exc).__name__, isinstance(exc, AbhvAutoError),
                                  str(exc)[:500], "".join(traceback.format_exception(exc))[-1200:]))
            data = pickle.dumps(msg)
        except BaseException:  # noqa: BLE001 - an unpicklable value
            data = pickle.dumps(("raised", ("PicklingError", False, "", "")))
        try:
            os.write(w, data)
        finally:
            os._exit(0)
    os.close(w)
    t0 = time.monotonic()
    chunks = []
    try:
        import select
        while True:
            left = timeout - (time.monotonic() - t0)
            if left <= 0:
                return ("hang", time.monotonic() - t0)
            ready, _, _ = select.select([r], [], [], left)
            if not ready:
                continue
            chunk = os.read(r, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
        try:
            return pickle.loads(b"".join(chunks))
        except Exception:  # noqa: BLE001 - the child died before it reported
            return ("raised", ("ChildDied", False, "the forked child died without a report", ""))
    finally:
        os.close(r)
        _kill_group(pid)
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        os.waitpid(pid, 0)
