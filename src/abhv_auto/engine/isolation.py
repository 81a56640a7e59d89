"""Crash isolation: the kernel and the user's routines run in a forked child.

A segfault, abort(), SIGFPE or exit() in a user's C file then ends the child
only; the parent (the user's interpreter) keeps every point already accepted
and turns the death into a `UserCodeCrash`.  The child streams each accepted
point back over a pipe as it is accepted (length-prefixed frames: the kernel's
own flat record of the point, abk_point_record, when the kernel writes the
files; a pickled Point when Python writes them; pickles for notes and the
result), so the parent's Result is never behind by more than the point being
computed.  With records the child's per-point work, which is inside the
kernel's clock, is one C call and one write: the Point is built in the parent.

One anonymous shared page links the two processes without signals:
int 0 is the stop request (the parent sets it on Ctrl-C/SIGTERM; the child's
point callback sees it and stops the kernel cleanly, files closed), int 1 is
the user routine running (the kernel sets it around each call, see
abk_callbacks.user_routine), read by the parent after a crash.

fork() after the library is loaded keeps the cost to the fork itself (a few
ms for a big interpreter; `make bench` measures it): nothing is rebuilt,
reloaded or pickled on the way in.  Linux/POSIX only; `isolate=False` in
`run()` runs in-process (no fork, but a crash in user code kills the caller).
"""
from __future__ import annotations

import fcntl
import gc
import math
import mmap
import os
import pickle
import select
import signal
import struct
import threading
import time
from typing import Callable, List, Optional

from .lazynp import np

from .build import ffi
from .record import Record
from .kernel import RECORD_OFFSET
from .packed import PackedPoint

#: abk_routine values (abk.h), as the messages name them
ROUTINES = {0: "the kernel", 1: "func", 2: "stpnt", 3: "pvls"}
ROUTINE_STPNT = 2

#: How long a stop request waits for the child to finish its files before SIGKILL.
STOP_GRACE = 0.4

_HDR = struct.Struct("<I")
_HDR_TAG = struct.Struct("<IB")   # a frame header followed by a record frame's tag
_F_SETPIPE_SZ = 1031
#: pipe capacity asked for, and how long the parent lets points accumulate per read
PIPE_BYTES = 1 << 20
BATCH_SECONDS = 0.001
#: how often a deferring parent drains the pipe while the child runs (and checks stops)
DRAIN_SECONDS = 0.02
_PR_SET_PDEATHSIG = 1


class Cancelled(Exception):
    """Raised inside a point callback to stop the kernel on a stop request."""


# ---------------------------------------------------------------- before the fork
#: C types the kernel call parses; parsed once here, in the parent, so that
#: every child inherits cffi's cache instead of re-running pycparser (~50 ms).
_C_TYPES = ("abk_settings *", "abk_problem *", "abk_solution *", "abk_callbacks *",
            "abk_work **", "abk_point_cb", "abk_msg_cb", "abk_output *", "double *", "int *",
            "int[]", "char[]", "abk_point *")


def _warm_cffi() -> None:
    for t in _C_TYPES:
        ffi.typeof(t)


# ---------------------------------------------------------------- point records
def _point_fields():
    from .results import Point
    return list(Point.FIELDS)


_FIELDS: Optional[List[str]] = None


def pack_point(p) -> tuple:
    """A Point as (scalars, array layout, one bytes block): pickles ~10x faster
    than the Point with its numpy arrays."""
    global _FIELDS
    if _FIELDS is None:
        _FIELDS = _point_fields()
    scalars, layout, chunks = [], [], []
    for name in _FIELDS:
        v = getattr(p, name)
        if isinstance(v, np.ndarray):
            a = np.ascontiguousarray(v)
            layout.append((name, a.dtype.str, a.shape))
            chunks.append(a.tobytes())
        else:
            scalars.append((name, v))
    return tuple(scalars), tuple(layout), b"".join(chunks)


def unpack_point(rec):
    from .results import Point
    scalars, layout, block = rec
    kw = dict(scalars)
    buf = bytearray(block)   # one writable copy; the arrays are disjoint views of it
    off = 0
    for name, dt, shape in layout:
        dtype = np.dtype(dt)
        n = math.prod(shape)
        kw[name] = np.frombuffer(buf, dtype=dtype, count=n, offset=off).reshape(shape)
        off += n * dtype.itemsize
    return Point(**kw)


#: a point-record frame starts with this byte (a pickle frame starts with PROTO, 0x80)
_RECORD_TAG = ord("Q")


# ---------------------------------------------------------------- signals
class StopSignals:
    """While active (main thread only): SIGINT, and SIGTERM when nobody else
    handles it, set `signal_name` instead of raising inside C callbacks
    (cffi would print "Exception ignored" and the run would go on).  A second
    signal sets `urgent` (no grace period).  Restores the old handlers."""

    def __init__(self, on_signal: Optional[Callable[[], None]] = None):
        self.signal_name: Optional[str] = None
        self.urgent = False
        self._on_signal = on_signal
        self._old = {}

    def _handler(self, signum, frame):
        if self.signal_name is not None:
            self.urgent = True
        self.signal_name = signal.Signals(signum).name
        if self._on_signal is not None:
            self._on_signal()

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in (signal.SIGINT, signal.SIGTERM):
            old = signal.getsignal(sig)
            if sig == signal.SIGTERM and old not in (signal.SIG_DFL, None) \
                    and not getattr(old, "as_interrupt", False):
                continue   # the caller handles SIGTERM itself
            if sig == signal.SIGINT and old not in (signal.default_int_handler, signal.SIG_DFL):
                continue
            self._old[sig] = old
            signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
        return False


# ---------------------------------------------------------------- shared page
class _Shared:
    def __init__(self):
        self.mm = mmap.mmap(-1, mmap.PAGESIZE)   # MAP_SHARED | MAP_ANONYMOUS: survives fork
        self._view = ffi.from_buffer(self.mm)
        self.stop_ptr = ffi.cast("int *", self._view)
        self.routine_ptr = self.stop_ptr + 1

    def release(self):
        self.routine_ptr = self.stop_ptr = None
        ffi.release(self._view)

    @property
    def stop(self) -> bool:
        return struct.unpack_from("<i", self.mm, 0)[0] != 0

    def request_stop(self):
        struct.pack_into("<i", self.mm, 0, 1)

    @property
    def routine(self) -> int:
        return struct.unpack_from("<i", self.mm, 4)[0]

    def set_routine(self, code: int):
        struct.pack_into("<i", self.mm, 4, int(code))


class Link:
    """What the computation sees: `point(p)` / `message(...)` after its own
    file writes, `routine_ptr` for kernel.solve, `marking(code)` around user
    routines called from Python (stpnt).  In-process, a Link forwards to the
    parent's callbacks directly."""

    def __init__(self, shared: Optional[_Shared], send: Callable, stop: Callable[[], bool]):
        self._shared, self._send, self._stop = shared, send, stop
        self._send_raw: Callable[[bytes], None] = lambda data: None
        self.routine_ptr = shared.routine_ptr if shared is not None else None
        self.cancelled = False

    def point(self, p) -> None:
        if self._shared is None:
            self._send(("P", p))
        elif getattr(p, "_record", None) is not None and p.__dict__.get("_a") is None:
            self._send(("b", p._record))   # the kernel record as it came: no numpy here
        else:
            self._send(("p", pack_point(p)))
        if self._stop():
            self.cancelled = True
            raise Cancelled()

    @property
    def point_pipe(self) -> Optional["Link"]:
        """In the isolated child: kernel.solve's `point_pipe` -- the kernel writes each
        point's record frame to the pipe itself (no Python per point); None in-process."""
        return self if self._shared is not None and self.fd is not None else None

    #: the pipe to the parent (set in the child), the record frames' tag, the stop flag
    fd: Optional[int] = None
    tag = _RECORD_TAG

    @property
    def stop(self):
        return self._shared.stop_ptr

    def ended(self, stopped: bool, err: int) -> None:
        """After a run with point_pipe: a stop request ends it as Cancelled."""
        if stopped or self._stop():
            self.cancelled = True
            raise Cancelled()
        if err:
            raise OSError(err, os.strerror(err))

    @property
    def point_sink(self) -> Optional[Callable]:
        """In the isolated child: kernel.solve's `point_sink`, which ships each point's
        record (abk_point_record) to the parent as it is, without building a Point here.
        None in-process, where the caller gets Points directly."""
        return self._point_record if self._shared is not None else None

    def _point_record(self, buf) -> None:
        _HDR_TAG.pack_into(buf, RECORD_OFFSET - _HDR_TAG.size,
                           len(buf) - RECORD_OFFSET + 1, _RECORD_TAG)
        self._send_raw(memoryview(buf)[RECORD_OFFSET - _HDR_TAG.size:])
        if self._stop():
            self.cancelled = True
            raise Cancelled()

    def message(self, level, ibr, ntot, text) -> None:
        self._send(("M", (level, ibr, ntot, text)))

    def marking(self, code: int):
        link = self

        class _Mark:
            def __enter__(self):
                if link._shared is not None:
                    link._shared.set_routine(code)

            def __exit__(self, *exc):
                if link._shared is not None:
                    link._shared.set_routine(0)
                return False
        return _Mark()


# ---------------------------------------------------------------- outcome
class Outcome(Record):
    """How an isolated computation ended.  kind: 'done' (value set), 'error'
    (a Python exception in the child, re-created in `error`), 'crash' (signal
    or exit status), 'interrupted' (a stop request), 'timeout'."""
    kind: str
    value: object
    error: Optional[BaseException]
    signal: Optional[int]
    exitcode: Optional[int]
    routine: Optional[str]
    files_closed: bool
    fork_seconds: float
    child_traceback: str
    FIELDS = ('kind', 'value', 'error', 'signal', 'exitcode', 'routine', 'files_closed', 'fork_seconds', 'child_traceback')
    DEFAULTS = {"value": None, "error": None, "signal": None, "exitcode": None, "routine": None,
                "files_closed": False, "fork_seconds": 0.0, "child_traceback": ""}

    @property
    def signal_name(self) -> Optional[str]:
        if self.signal is None:
            return None
        try:
            return signal.Signals(self.signal).name
        except ValueError:
            return f"signal {self.signal}"


def _exc_record(exc: BaseException):
    state = {}
    for k, v in vars(exc).items():
        try:
            pickle.dumps(v)
            state[k] = v
        except Exception:  # noqa: BLE001 - an attribute that cannot travel stays behind
            pass
    return (type(exc).__module__, type(exc).__qualname__, exc.args, state, str(exc),
            "".join(__import__("traceback").format_exception(type(exc), exc, exc.__traceback__)))


def _exc_from_record(rec) -> BaseException:
    module, qualname, args, state, text, _tb = rec
    from .errors import AbhvAutoError
    try:
        import importlib
        cls = importlib.import_module(module)
        for part in qualname.split("."):
            cls = getattr(cls, part)
        exc = cls.__new__(cls)
        exc.args = args
        exc.__dict__.update(state)
        return exc
    except Exception:  # noqa: BLE001
        return AbhvAutoError(f"{qualname}: {text}")


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _child_main(compute, shared: _Shared, wfd: int) -> None:
    """In the child: run compute(link), report, never return."""
    code = 0
    try:
        gc.disable()   # a collection would touch (copy) every page of the parent's heap
        # the parent decides what Ctrl-C and SIGTERM do: a signal to the whole process
        # group (a terminal's Ctrl-C, `kill -TERM -PGID`) must not kill the child first,
        # which the parent would report as a crash ("killed by SIGTERM in func")
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        try:   # a group of its own: processes user code forks are ended with the run
            os.setpgid(0, 0)
            signal.signal(signal.SIGTTOU, signal.SIG_IGN)   # user code may print to the tty
        except OSError:
            pass
        try:
            import faulthandler
            faulthandler.disable()   # a crash is reported by the parent, not dumped here
        except Exception:  # noqa: BLE001
            pass
        try:   # die with the parent, even when stuck in user code
            ffi.dlopen(None).prctl(_PR_SET_PDEATHSIG, ffi.cast("unsigned long", int(signal.SIGKILL)))
        except Exception:  # noqa: BLE001
            pass

        def send(msg):
            data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(wfd, _HDR.pack(len(data)) + data)

        link = Link(shared, send, lambda: shared.stop)
        link._send_raw = lambda data: _write_all(wfd, data)
        link.fd = wfd
        try:
            value = compute(link)
            send(("I" if link.cancelled else "R", value))
        except Cancelled:
            send(("I", None))
        except BaseException as exc:  # noqa: BLE001 - everything goes to the parent
            if link.cancelled:
                send(("I", None))
            else:
                send(("E", _exc_record(exc)))
    except BaseException:  # noqa: BLE001 - the pipe is gone: the parent is gone
        code = 1
    finally:
        os._exit(code)


#: how often the parent checks whether the child has died without closing the pipe
REAP_CHECK_SECONDS = 0.25


def _kill_group(pid: int) -> None:
    """SIGKILL the child's process group (the child and whatever its user code forked)."""
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError, OSError):
        pass


#: children that had sent their result and were still exiting when their run returned
_EXITING: List[int] = []


def _reap_exited() -> None:
    """Collect the exit of earlier runs' children, so that no zombies pile up in a long
    session (at the interpreter's exit the system collects them)."""
    for pid in list(_EXITING):
        try:
            done = os.waitpid(pid, os.WNOHANG)[0] == pid
        except ChildProcessError:
            done = True
        if done:
            _EXITING.remove(pid)


def _is_point_frame(frame: bytes) -> bool:
    """A pickled ("P"/"b"/"p", ...) frame: a point (notes and the result are not)."""
    try:
        return pickle.loads(frame)[0] in ("P", "b", "p")
    except Exception:  # noqa: BLE001 - not a point frame then
        return False


def run_isolated(compute: Callable[[Link], object], on_event: Callable[[tuple], None], *,
                 timeout: Optional[float] = None, stop: Optional[StopSignals] = None,
                 grace: float = STOP_GRACE, defer: bool = False,
                 on_first_point: Optional[Callable[[], None]] = None) -> Outcome:
    """Run `compute(link)` in a forked child; `on_event(("P", point))` and
    `on_event(("M", note))` run here, in the parent, as the child streams them.
    An exception from on_event stops the child (outcome 'callback_error').

    `defer`: the frames are still read as they come (the pipe never fills), but
    turned into Points and handed to on_event, in order, only once the child has
    ended (also after a crash) -- for a caller that looks at nothing before the run
    returns.  On a busy machine the decoding then does not take CPU from the
    child, whose solve is what the kernel's clock measures.  Nor do the wake-ups:
    the pipe is drained every DRAIN_SECONDS, and the child's exit is seen on a
    second pipe that only it holds open, so its writes wake nobody.  Woken on
    every point, the parent was pulled onto the child's CPU by the scheduler and
    preempted it there (lor.2: 75 involuntary switches, a quarter more time).

    `on_first_point()` runs here as soon as the first point's frame arrives, deferred
    or not (the runner puts the new files in place then, outlock.OutputSet)."""
    _warm_cffi()
    _reap_exited()
    shared = _Shared()
    rfd, wfd = os.pipe()
    try:   # room for many points: the child never waits for a busy parent
        fcntl.fcntl(wfd, _F_SETPIPE_SZ, PIPE_BYTES)
    except OSError:
        pass
    xfd_r, xfd_w = os.pipe() if defer else (-1, -1)   # EOF when the child is gone
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        os.close(rfd)
        if defer:
            os.close(xfd_r)
        _child_main(compute, shared, wfd)
    fork_seconds = time.perf_counter() - t0
    try:
        os.setpgid(pid, pid)   # as the child does itself: whichever runs first
    except OSError:
        pass
    os.close(wfd)
    if defer:
        os.close(xfd_w)
        os.set_blocking(rfd, False)
    child_running = defer
    buf = bytearray()
    deferred: list = []   # with `defer`: record frames and events, in order
    final: Optional[tuple] = None
    stop_deadline: Optional[float] = None
    deadline = None if timeout is None else time.monotonic() + float(timeout)
    kind_forced: Optional[str] = None
    callback_error: Optional[BaseException] = None
    reaped = False
    status = 0
    next_reap_check = time.monotonic() + REAP_CHECK_SECONDS
    try:
        eof = False
        while not eof:
            now = time.monotonic()
            if not reaped and final is None and now >= next_reap_check:
                # a process forked by user code may hold the pipe after the child died:
                # its death then shows here, not as the pipe's end
                next_reap_check = now + REAP_CHECK_SECONDS
                done_pid, st = os.waitpid(pid, os.WNOHANG)
                if done_pid == pid:
                    reaped, status = True, st
                    _kill_group(pid)   # the stragglers: the pipe's end follows
                    if child_running:
                        child_running = False
                        os.set_blocking(rfd, True)
            if stop is not None and stop.signal_name is not None and stop_deadline is None:
                shared.request_stop()
                stop_deadline = now + (0.0 if stop.urgent else grace)
            if stop is not None and stop.urgent and stop_deadline is not None:
                stop_deadline = min(stop_deadline, now)
            if stop_deadline is not None and now >= stop_deadline:
                kind_forced = "interrupted" if callback_error is None else "callback_error"
                break
            if deadline is not None and now >= deadline:
                kind_forced = "timeout"
                break
            if child_running:
                # a timer, not the writes, wakes the parent (see above)
                r, _, _ = select.select([xfd_r], [], [], DRAIN_SECONDS)
                if r:
                    child_running = False
                    os.set_blocking(rfd, True)
                try:
                    data = os.read(rfd, 1 << 20)
                except (BlockingIOError, InterruptedError):
                    continue
            else:
                r, _, _ = select.select([rfd], [], [], 0.05)
                if not r:
                    continue
                if not defer:   # let points pile up: one wake-up and one read for many of them
                    time.sleep(BATCH_SECONDS)
                try:
                    data = os.read(rfd, 1 << 20)
                except (BlockingIOError, InterruptedError):
                    continue
            if not data:
                eof = True
            buf += data
            while len(buf) >= _HDR.size:
                (n,) = _HDR.unpack_from(buf, 0)
                if len(buf) < _HDR.size + n:
                    break
                frame = bytes(buf[_HDR.size:_HDR.size + n])
                del buf[:_HDR.size + n]
                if on_first_point is not None and (frame[0] == _RECORD_TAG
                                                   or _is_point_frame(frame)):
                    first, on_first_point = on_first_point, None
                    first()
                if defer and frame[0] == _RECORD_TAG:
                    deferred.append(frame)
                    continue
                if frame[0] == _RECORD_TAG:   # the kernel's record: kept as it came
                    msg = ("P", PackedPoint(frame[1:]))
                else:
                    msg = pickle.loads(frame)
                if msg[0] == "b":
                    msg = ("P", PackedPoint(msg[1]))
                elif msg[0] == "p":
                    msg = ("P", unpack_point(msg[1]))
                if defer and msg[0] in ("P", "M"):
                    deferred.append(msg)
                    continue
                if msg[0] in ("P", "M"):
                    if callback_error is not None:
                        continue
                    try:
                        on_event(msg)
                    except BaseException as exc:  # noqa: BLE001 - re-raised by the caller
                        # stop the child as the kernel stops on a failing callback
                        callback_error = exc
                        shared.request_stop()
                        stop_deadline = time.monotonic() + grace
                else:
                    final = msg
            if final is not None:   # the child has said all; it is only exiting now
                eof = True
        if kind_forced is not None and not reaped:
            os.kill(pid, signal.SIGKILL)
        _kill_group(pid)   # what user code forked ends with the run (its output with it)
        if reaped:
            pass
        elif final is not None and kind_forced is None:
            # its exit status does not matter any more: reap it now if it is gone, else
            # later (its address space takes a millisecond or two to tear down)
            reaped = os.waitpid(pid, os.WNOHANG)[0] == pid
            if not reaped:
                _EXITING.append(pid)
                reaped = True
        else:
            _, status = os.waitpid(pid, 0)
            reaped = True
        for item in deferred:   # the child is gone: the events in their order
            msg = ("P", PackedPoint(item[1:])) if isinstance(item, bytes) else item
            try:
                on_event(msg)
            except BaseException as exc:  # noqa: BLE001 - re-raised by the caller
                callback_error = exc
                break
    finally:
        os.close(rfd)
        if defer:
            os.close(xfd_r)
        if not reaped:
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
        shared.release()
    routine = ROUTINES.get(shared.routine)
    out = Outcome(kind="done", fork_seconds=fork_seconds, routine=routine)
    if callback_error is not None:   # the caller's own callback failed: its error wins
        out.kind, out.error, out.files_closed = "callback_error", callback_error, final is not None
        return out
    if kind_forced is not None and final is None:
        out.kind = kind_forced
        return out
    if final is not None:
        tag, payload = final
        out.files_closed = True
        if tag == "R":
            out.value = payload
        elif tag == "I":
            out.kind, out.value = "interrupted", payload
        else:
            out.kind, out.error = "error", _exc_from_record(payload)
            out.child_traceback = payload[5]
        return out
    out.kind = "crash"
    if os.WIFSIGNALED(status):
        out.signal = os.WTERMSIG(status)
    elif os.WIFEXITED(status):
        out.exitcode = os.WEXITSTATUS(status)
    return out
