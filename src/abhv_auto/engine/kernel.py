"""The Python face of the C kernel: fill abk_settings, hand over the start
record, receive every accepted point through a callback.

This module knows the C structs (abk.h) and nothing about files: the runner
decides what to do with each `Point` (write b./s./d. rows, keep objects).
"""
from __future__ import annotations

import math
import time
from typing import Callable, Iterable, Optional

from .lazynp import np

from .build import ffi
from .errors import KernelError
from .record import Factory, Record
from .packed import PackedPoint
from .results import Point

# abk_status values (abk.h)
STATUS_NAMES = {
    0: "ok", 1: "MX (no convergence at the minimum step size)",
    -1: "bad settings", -2: "out of memory", -3: "non-finite value from the model",
    -4: "cannot start", -5: "aborted by a user routine or callback",
    -6: "not supported", -7: "LAPACK failure", -8: "cannot write an output file",
}
ABK_OK, ABK_MX = 0, 1
MAXLIST = 64


class KernelRun(Record):
    """What one abk_solve returned."""
    status: int
    message: str
    npoints: int
    nlabels: int
    nbranches: int
    solve_seconds: float
    wall_seconds: float
    notes: list   # (level, ibr, ntot, text)
    FIELDS = ('status', 'message', 'npoints', 'nlabels', 'nbranches', 'solve_seconds', 'wall_seconds', 'notes')
    DEFAULTS = {'notes': Factory(list)}

    @property
    def ok(self) -> bool:
        return self.status in (ABK_OK, ABK_MX)


def _fill_list(arr, nfield, items, what):
    if len(items) > MAXLIST:
        raise KernelError(-1, f"{what}: at most {MAXLIST} entries are supported, got {len(items)}")
    for k, it in enumerate(items):
        arr[k] = it
    return len(items)


def _indexed(items) -> list:
    """{i: v} or [(i, v)] -> [(i, v)] with int index and float value."""
    if items is None:
        return []
    if isinstance(items, dict):
        items = items.items()
    out = []
    for i, v in items:
        if isinstance(v, (list, tuple)):
            out.extend((int(i), float(x)) for x in v)
        else:
            out.append((int(i), float(v)))
    return out


def settings_struct(eff: dict, *, ibr: int, ibr_next: int, lab0: int,
                    start_type: int, start_labelled: bool):
    """An abk_settings filled from AUTO's effective constants."""
    s = ffi.new("abk_settings *")
    ints = ["NDIM", "IPS", "ILP", "ISW", "ISP", "IPLT", "NBC", "NINT", "NTST", "NCOL", "IAD",
            "NMX", "NPR", "MXBF", "IIS", "IID", "ITMX", "ITNW", "NWTN", "JAC", "IADS", "NPAR"]
    for k in ints:
        setattr(s, k.lower(), int(eff[k]))
    for k in ["RL0", "RL1", "A0", "A1", "EPSL", "EPSU", "EPSS", "DS", "DSMIN", "DSMAX"]:
        setattr(s, k.lower(), float(eff[k]))
    icp = [int(i) for i in eff["ICP"]]
    s.nicp = _fill_list(s.icp, "icp", icp, "ICP")
    for key, cname in [("THL", "thl"), ("THU", "thu"), ("UZR", "uzr"), ("UZSTOP", "uzstop")]:
        items = _indexed(eff.get(key))
        arr = getattr(s, cname)
        if len(items) > MAXLIST:
            raise KernelError(-1, f"{key}: at most {MAXLIST} entries are supported")
        for k, (i, v) in enumerate(items):
            arr[k].index = i
            arr[k].value = v
        setattr(s, "n" + cname, len(items))
    for key, cname in [("SP", "sp"), ("STOP", "stop")]:
        items = list(eff.get(key) or [])
        arr = getattr(s, cname)
        if len(items) > MAXLIST:
            raise KernelError(-1, f"{key}: at most {MAXLIST} entries are supported")
        for k, (ty, count) in enumerate(items):
            arr[k].type = int(ty)
            arr[k].count = int(count)
        setattr(s, "n" + cname, len(items))
    s.ibr = int(ibr)
    s.ibr_next = int(ibr_next)
    s.lab0 = int(lab0)
    s.start_type = int(start_type)
    s.start_labelled = 1 if start_labelled else 0
    return s


def _doubles(x):
    """A C double[] holding x (a numpy array or nested lists of numbers), flattened."""
    if hasattr(x, "dtype"):
        flat = np.ascontiguousarray(x, dtype=float).ravel()
        c = ffi.new("double[]", max(flat.size, 1))
        ffi.buffer(c, 8 * flat.size)[:] = flat.tobytes()
        return c, flat.size
    flat = []
    stack = [x]
    while stack:   # depth-first, in order
        v = stack.pop()
        if isinstance(v, (list, tuple)):
            stack.extend(reversed(v))
        else:
            flat.append(float(v))
    return ffi.new("double[]", flat or [0.0]), len(flat)


def _rows(u) -> tuple:
    """(rows, values per row) of a start's u: numpy (ntpl, ndim) / (ndim,) or lists."""
    if hasattr(u, "shape"):
        return (1, u.shape[0]) if len(u.shape) == 1 else (u.shape[0], u.shape[1])
    if u and isinstance(u[0], (list, tuple)):
        return len(u), len(u[0])
    return 1, len(u)


class _StartRecord:
    """Keeps the C buffers of an abk_solution alive for the C side (numpy-free for
    starts given as lists, such as stpnt's)."""

    def __init__(self, sol, ndim: int):
        self.keep = []
        c = ffi.new("abk_solution *")
        c.itp = int(sol.itp)
        c.ibr = int(sol.ibr)
        c.lab = int(sol.lab)
        c.ntst = int(sol.ntst)
        c.ncol = int(sol.ncol)
        c.ntpl, c.ndim = _rows(sol.u)
        c.t = self._ptr(sol.t)
        c.u = self._ptr(sol.u)
        c.par, c.npar = self._ptr(sol.par, count=True)
        icp = getattr(sol, "icp", None)
        rldot = getattr(sol, "rldot", None)
        udot = getattr(sol, "udot", None)
        if icp is not None and rldot is not None and udot is not None and len(icp) > 0:
            icp_c = ffi.new("int[]", [int(i) for i in icp])
            self.keep.append(icp_c)
            c.nfpr = len(icp_c)
            c.icp = icp_c
            c.rldot = self._ptr(rldot)
            c.udot = self._ptr(udot)
        else:
            c.nfpr = 0
        self.c = c

    def _ptr(self, x, count: bool = False):
        buf, n = _doubles(x)
        self.keep.append(buf)
        return (buf, n) if count else buf


#: bytes left free before a point record in the buffer handed to a point sink
RECORD_OFFSET = 8

def solve(equations, eff: dict, *, start=None, ibr: int = 1, ibr_next: int = 2, lab0: int = 0,
          start_type: int = 0, start_labelled: bool = True,
          on_point: Optional[Callable[[Point], None]] = None,
          on_message: Optional[Callable[[int, int, int, str], None]] = None,
          output=None, labelled_only: bool = False, user_routine=None,
          point_sink: Optional[Callable[[object], None]] = None,
          point_pipe=None) -> KernelRun:
    """Run the kernel once.  `on_point` gets every accepted point as a Point
    (only the labelled ones with `labelled_only`); an exception raised there
    aborts the run (status ABK_ERR_USER) and is re-raised here after the
    kernel has cleaned up.  `output`: a cwriter.COutput (or abk_output cdata)
    for the kernel's own b./s./d. writer; None writes no files.  `user_routine`:
    an ``int *`` cdata the kernel sets to the abk_routine running (isolation.py
    reads it after a crash).  `point_sink`, instead of `on_point`: gets every point as
    the kernel's flat byte record (a cffi buffer, valid during the call only; bytes
    RECORD_OFFSET.. of it, the head is left free for the caller's frame header), for a
    caller that ships the bytes elsewhere rather than building a Point here:
    `packed.PackedPoint(record)` is the same Point as on_point's.  `point_pipe`, instead
    of both: the kernel itself writes every point to a file descriptor as one frame
    (abk_record_pipe_cb: uint32 length, tag byte, record), with no Python call per point;
    an object with `fd`, `tag`, `stop` (an ``int *`` cdata, or None) and
    `ended(stopped, err)`, called after the run (it may raise)."""
    lib = equations.lib
    settings = settings_struct(eff, ibr=ibr, ibr_next=ibr_next, lab0=lab0,
                               start_type=start_type, start_labelled=start_labelled)
    prob = ffi.new("abk_problem *")
    prob.user = equations.user
    start_rec = _StartRecord(start, int(eff["NDIM"])) if start is not None else None

    notes: list = []
    pending: list = []   # exception raised inside a callback
    rec = [ffi.new("char[]", 1 << 14)] if (point_sink or on_point) is not None else None

    def _point_cb(ctx, p):
        if pending:
            return 1
        try:
            if point_sink is not None or on_point is not None:
                n = lib.abk_point_record(p, rec[0] + RECORD_OFFSET, len(rec[0]) - RECORD_OFFSET)
                if n > len(rec[0]) - RECORD_OFFSET:   # grown once to the biggest point
                    rec[0] = ffi.new("char[]", RECORD_OFFSET + 2 * n)
                    lib.abk_point_record(p, rec[0] + RECORD_OFFSET, n)
                if point_sink is not None:
                    point_sink(ffi.buffer(rec[0], RECORD_OFFSET + n))
                else:   # the record kept as bytes; the Point's arrays are built when read
                    on_point(PackedPoint(ffi.buffer(rec[0] + RECORD_OFFSET, n)[:]))
        except BaseException as exc:  # noqa: BLE001 - re-raised after solve
            pending.append(exc)
            return 1
        return 0

    def _msg_cb(ctx, level, ibr_, ntot, msg):
        text = ffi.string(msg).decode("utf-8", "replace")
        notes.append((level, ibr_, ntot, text))
        if on_message is not None:
            try:
                on_message(level, ibr_, ntot, text)
            except BaseException as exc:  # noqa: BLE001
                pending.append(exc)

    msg_cb = ffi.callback("abk_msg_cb", _msg_cb)
    cb = ffi.new("abk_callbacks *")
    pipe = pipe_buf = None
    if point_pipe is not None:
        pipe = ffi.new("abk_record_pipe *")
        pipe_buf = ffi.new("char[]", 1 << 14)
        pipe.fd = int(point_pipe.fd)
        pipe.tag = int(point_pipe.tag)
        pipe.stop = ffi.NULL if point_pipe.stop is None else point_pipe.stop
        pipe.buf = pipe_buf
        pipe.cap = len(pipe_buf)
        cb.ctx = pipe
        cb.point = ffi.addressof(lib, "abk_record_pipe_cb")
    else:
        point_cb = ffi.callback("abk_point_cb", _point_cb)
        cb.ctx = ffi.NULL
        cb.point = point_cb
    cb.message = msg_cb
    cb.output = ffi.NULL if output is None else getattr(output, "c", output)
    cb.point_cb_labelled_only = 1 if labelled_only else 0
    cb.user_routine = ffi.NULL if user_routine is None else user_routine

    work = ffi.new("abk_work **")
    t0 = time.perf_counter()
    rc = lib.abk_setup(work, prob, settings, start_rec.c if start_rec else ffi.NULL, cb)
    if rc == ABK_OK:
        rc = lib.abk_solve(work[0])
    info = lib.abk_get_info(work[0]) if work[0] != ffi.NULL else ffi.NULL
    wall = time.perf_counter() - t0
    if info != ffi.NULL:
        run = KernelRun(status=rc,
                        message=ffi.string(info.message).decode("utf-8", "replace"),
                        npoints=info.npoints, nlabels=info.nlabels, nbranches=info.nbranches,
                        solve_seconds=info.solve_seconds, wall_seconds=wall, notes=notes)
    else:
        run = KernelRun(status=rc, message=STATUS_NAMES.get(rc, "kernel setup failed"),
                        npoints=0, nlabels=0, nbranches=0, solve_seconds=0.0,
                        wall_seconds=wall, notes=notes)
    if work[0] != ffi.NULL:
        lib.abk_cleanup(work[0])
    if pipe is not None:
        stopped, err = bool(pipe.stopped), int(pipe.err)
        lib.abk_record_pipe_release(pipe)
        point_pipe.ended(stopped, err)
    if pending:
        raise pending[0]
    return run


def status_text(status: int, message: str) -> str:
    base = STATUS_NAMES.get(status, f"status {status}")
    return f"{base}: {message}" if message else base
