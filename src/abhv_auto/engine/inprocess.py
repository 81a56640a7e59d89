"""Runs without a child (isolate=False): the same Link protocol as isolation.py's
forked runs, events straight to the caller, stops honoured at the next accepted point
-- and a watchdog for the run that never reaches one, stuck in user code.
"""
from __future__ import annotations

import os
import select
import signal
import threading
import time
from typing import Callable, List, Optional

from .isolation import Cancelled, Link, Outcome, StopSignals
from .record import Factory, Record


#: in-process: how long a stop (timeout, SIGTERM) waits for the next accepted point before
#: the run is taken for stuck in user code and the process ends (InProcess.on_stuck)
STUCK_GRACE = 1.0


class InProcess(Record):
    """The same Link protocol without a child (isolate=False): events go to
    `on_event` directly; a stop request (Ctrl-C, SIGTERM, `timeout` seconds) is
    honoured at the next accepted point.  C code cannot be interrupted in-process, so
    a watchdog thread (it runs while the kernel holds no GIL) learns of signals from
    Python's wakeup fd and of the timeout from its clock; when no point comes within
    `grace` of a SIGTERM, the timeout or a second Ctrl-C, the run is stuck in user
    code and `on_stuck(reason)` is called there ('timeout', 'SIGTERM', 'SIGINT'): the
    runner saves the files and ends the process (the signal's default, in effect)."""
    on_event: Callable[[tuple], None]
    stop: Optional[StopSignals]
    events: List[tuple]
    timeout: Optional[float]
    on_stuck: Optional[Callable[[str], None]]
    grace: float
    FIELDS = ('on_event', 'stop', 'events', 'timeout', 'on_stuck', 'grace')
    DEFAULTS = {"stop": None, "events": Factory(list), "timeout": None, "on_stuck": None,
                "grace": STUCK_GRACE}

    def run(self, compute: Callable[[Link], object]) -> Outcome:
        timed_out = threading.Event()
        done = threading.Event()
        finishing = threading.Lock()

        def stopped() -> bool:
            return timed_out.is_set() or (self.stop is not None
                                          and self.stop.signal_name is not None)

        link = Link(None, self.on_event, stopped)
        watchdog = _Watchdog(self, timed_out, done, finishing)
        watchdog.start()
        try:
            try:
                value = compute(link)
            finally:
                with finishing:   # the watchdog is not ending the process meanwhile
                    done.set()
                watchdog.join()
        except Cancelled:
            return Outcome(kind="timeout" if timed_out.is_set() else "interrupted",
                           files_closed=True)
        except Exception as exc:  # noqa: BLE001 - raised again with the partial result
            return Outcome(kind="error", error=exc, files_closed=True)
        if link.cancelled:
            return Outcome(kind="timeout" if timed_out.is_set() else "interrupted",
                           value=value, files_closed=True)
        return Outcome(kind="done", value=value, files_closed=True)


class _Watchdog:
    """InProcess's thread: the timeout, and signals that arrive while the main thread
    is inside C (Python runs its handlers only when the kernel calls back)."""

    def __init__(self, owner: "InProcess", timed_out, done, finishing):
        self.owner, self.timed_out, self.done, self.finishing = owner, timed_out, done, finishing
        self.thread: Optional[threading.Thread] = None
        # only a run in the main thread may end the process (a worker thread's caller,
        # a Dask worker's, keeps its process: its run stops at its next point)
        self.may_end = threading.current_thread() is threading.main_thread()
        self._fds = None
        self._old_wakeup = None

    def start(self) -> None:
        o = self.owner
        if o.timeout is None and (o.on_stuck is None or o.stop is None):
            return
        if o.on_stuck is not None and o.stop is not None \
                and threading.current_thread() is threading.main_thread():
            try:   # Python's C-level handler writes each signal's number here
                r, w = os.pipe()
                os.set_blocking(w, False)
                self._old_wakeup = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
                self._fds = (r, w)
            except (ValueError, OSError):
                self._fds = None
        self.thread = threading.Thread(target=self._watch, name="abhv-auto watchdog",
                                       daemon=True)
        self.thread.start()

    def join(self) -> None:
        if self.thread is not None:
            if self._fds is not None:
                os.write(self._fds[1], b"\0")   # wake it
            self.thread.join()
        if self._fds is not None:
            try:
                signal.set_wakeup_fd(self._old_wakeup if self._old_wakeup is not None else -1)
            except (ValueError, OSError):
                pass
            for fd in self._fds:
                os.close(fd)
            self._fds = None

    def _watch(self) -> None:
        o = self.owner
        deadline = None if o.timeout is None else time.monotonic() + float(o.timeout)
        stuck_at: Optional[float] = None
        reason = ""
        sigints = 0
        while not self.done.is_set():
            now = time.monotonic()
            if deadline is not None and now >= deadline and not self.timed_out.is_set():
                self.timed_out.set()
                if stuck_at is None:
                    stuck_at, reason = now + o.grace, "timeout"
            if stuck_at is not None and now >= stuck_at:
                if o.on_stuck is None or not self.may_end:
                    return   # nobody to end the run: it stops at its next point
                with self.finishing:
                    if not self.done.is_set():
                        o.on_stuck(reason)
                return
            wait = min(t for t in (deadline if not self.timed_out.is_set() else None,
                                   stuck_at, now + 0.5) if t is not None) - now
            if self._fds is None:
                self.done.wait(max(wait, 0.0))
                continue
            r, _, _ = select.select([self._fds[0]], [], [], max(wait, 0.0))
            if not r:
                continue
            taken = getattr(o.stop, "_old", {})   # the signals StopSignals handles here
            for b in os.read(self._fds[0], 64):
                if b not in taken:
                    continue   # the caller's own handler decides
                if b == signal.SIGTERM and stuck_at is None:
                    stuck_at, reason = time.monotonic() + o.grace, "SIGTERM"
                elif b == signal.SIGINT:
                    sigints += 1
                    if sigints >= 2:   # a second Ctrl-C: no more waiting
                        stuck_at, reason = time.monotonic(), "SIGINT"
