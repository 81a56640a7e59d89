"""The Python face of the C kernel: fill abk_settings, hand over the start
record, receive every accepted point through a callback.

This module knows the C structs (abk.h) and nothing about files: the runner
decides what to do with each `Point` (write b./s./d. rows, keep objects).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Optional

import numpy as np

from .build import ffi
from .errors import KernelError
from .results import Point

# abk_status values (abk.h)
STATUS_NAMES = {
    0: "ok", 1: "MX (no convergence at the minimum step size)",
    -1: "bad settings", -2: "out of memory", -3: "non-finite value from the model",
    -4: "the starting point does not converge", -5: "aborted by a user routine or callback",
    -6: "not supported", -7: "LAPACK failure", -8: "cannot write an output file",
}
ABK_OK, ABK_MX = 0, 1
MAXLIST = 64


@dataclass
class KernelRun:
    """What one abk_solve returned."""
    status: int
    message: str
    npoints: int
    nlabels: int
    nbranches: int
    solve_seconds: float
    wall_seconds: float
    notes: list = field(default_factory=list)   # (level, ibr, ntot, text)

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


class _StartRecord:
    """Keeps the numpy buffers of an abk_solution alive for the C side."""

    def __init__(self, sol, ndim: int):
        self.keep = []
        c = ffi.new("abk_solution *")
        c.itp = int(sol.itp)
        c.ibr = int(sol.ibr)
        c.lab = int(sol.lab)
        c.ntst = int(sol.ntst)
        c.ncol = int(sol.ncol)
        t = np.ascontiguousarray(sol.t, dtype=float)
        u = np.ascontiguousarray(sol.u, dtype=float)
        if u.ndim == 1:
            u = u.reshape(1, -1)
        c.ntpl = u.shape[0]
        c.ndim = u.shape[1]
        c.t = self._ptr(t, "double *")
        c.u = self._ptr(u, "double *")
        par = np.ascontiguousarray(sol.par, dtype=float)
        c.npar = par.size
        c.par = self._ptr(par, "double *")
        icp = getattr(sol, "icp", None)
        rldot = getattr(sol, "rldot", None)
        udot = getattr(sol, "udot", None)
        if icp is not None and rldot is not None and udot is not None and len(icp) > 0:
            icp_a = np.ascontiguousarray(icp, dtype=np.int32)
            c.nfpr = icp_a.size
            c.icp = self._ptr(icp_a, "int *")
            c.rldot = self._ptr(np.ascontiguousarray(rldot, dtype=float), "double *")
            ud = np.ascontiguousarray(udot, dtype=float).reshape(c.ntpl, c.ndim)
            c.udot = self._ptr(ud, "double *")
        else:
            c.nfpr = 0
        self.c = c

    def _ptr(self, arr, ctype):
        self.keep.append(arr)
        return ffi.cast(ctype, ffi.from_buffer(arr))


_NULL = ffi.NULL
#: bytes left free before a point record in the buffer handed to a point sink
RECORD_OFFSET = 8
_RECORD_NARRAYS = 11   # ABK_RECORD_NARRAYS
#: the arrays of a record in order (csrc/record.c), with their C types
_RECORD_ARRAYS = (("t", "double *"), ("u", "double *"), ("par", "double *"), ("icp", "int *"),
                  ("rldot", "double *"), ("udot", "double *"), ("umax", "double *"),
                  ("umin", "double *"), ("ev_re", "double *"), ("ev_im", "double *"),
                  ("ev_logabs", "double *"))


def point_from_record(record) -> Point:
    """The Point of a record made by abk_point_record (bytes-like): the struct is copied
    back, its pointers set into a copy of the record's arrays, and point_from_c reads it
    as it reads a live point, so both paths give the same Point."""
    size = ffi.sizeof("abk_point")
    q = ffi.new("abk_point *")
    ffi.memmove(q, record, size)
    counts = ffi.new("int32_t[]", _RECORD_NARRAYS)
    ffi.memmove(counts, record[size:size + 4 * _RECORD_NARRAYS], 4 * _RECORD_NARRAYS)
    data = ffi.new("char[]", bytes(record[size + 4 * _RECORD_NARRAYS:]) or b"\0")
    off = 0
    for (name, ctype), n in zip(_RECORD_ARRAYS, counts):
        if n > 0:
            setattr(q, name, ffi.cast(ctype, data + off))
            off += (4 if name == "icp" else 8) * n
        else:
            setattr(q, name, _NULL)
    return point_from_c(q)   # copies everything out of `data`


def point_from_c(p) -> Point:
    """A Point holding copies of the kernel's arrays (which live only during the callback).

    Called once per accepted point, so it is kept cheap: all arrays are copied in one go
    into a single block per point, and the Point's arrays are disjoint views of that
    block (one numpy allocation instead of one per field)."""
    ndim, ntpl, npar, nfpr, nev = p.ndim, p.ntpl, p.npar, p.nfpr, p.nev
    nu = ntpl * ndim
    ev_p = p.ev_re if nev > 0 else _NULL
    # (source, length) in block order; a NULL source or a length <= 0 gives None
    parts = [(p.t, ntpl), (p.u, nu), (p.par, npar), (p.rldot, nfpr), (p.udot, nu),
             (p.umax, ndim), (p.umin, ndim), (ev_p, nev), (p.ev_im if ev_p != _NULL else _NULL, nev),
             (p.ev_logabs, nev)]
    chunks = []
    views = []
    off = 0
    for ptr, n in parts:
        if n > 0 and ptr != _NULL:
            chunks.append(ffi.buffer(ptr, 8 * n))
            views.append((off, off + n))
            off += n
        else:
            views.append(None)
    # one copy of everything (a writable block), then disjoint views of it
    block = np.frombuffer(bytearray().join(chunks), dtype=np.float64)
    views = [block[v[0]:v[1]] if v else None for v in views]
    t, u, par, rldot, udot, umax, umin, re, im, logabs = views
    if u is not None:
        u = u.reshape(ntpl, ndim)
    if udot is not None:
        udot = udot.reshape(ntpl, ndim)
    if re is None:
        ev = np.zeros(0, dtype=complex)
    elif math.isfinite(sum(ffi.unpack(p.ev_im, nev))):
        ev = np.empty(nev, dtype=complex)
        ev.real = re
        ev.imag = im
    else:
        ev = re + 1j * im   # an infinite imaginary part makes the real part nan, as always
    icp = np.array(ffi.unpack(p.icp, nfpr), dtype=int) if nfpr > 0 and p.icp != _NULL \
        else np.zeros(0, dtype=int)
    stable = p.stable
    return Point(
        ibr=p.ibr, ntot=p.ntot,
        stable=None if stable < 0 else bool(stable),
        itp=p.itp, lab=p.lab, new_branch=bool(p.new_branch), ips=p.ips,
        ndim=ndim, ntst=p.ntst, ncol=p.ncol,
        t=t if t is not None else np.zeros(ntpl),
        u=u, par=par, icp=icp,
        rldot=rldot if nfpr > 0 else None,
        udot=udot,
        measure=p.measure,
        umax=umax, umin=umin,
        ev=ev, ev_logabs=logabs,
        nins=p.nins, niter=p.niter, ds_next=p.ds_next,
        fn={"LP": p.fn_lp, "BP": p.fn_bp, "HB": p.fn_hb, "PD": p.fn_pd, "TR": p.fn_tr,
            "BT": p.fn_bt, "CP": p.fn_cp, "ZH": p.fn_zh, "HH": p.fn_hh, "L1": p.l1},
        locus=p.locus,
    )


def solve(equations, eff: dict, *, start=None, ibr: int = 1, ibr_next: int = 2, lab0: int = 0,
          start_type: int = 0, start_labelled: bool = True,
          on_point: Optional[Callable[[Point], None]] = None,
          on_message: Optional[Callable[[int, int, int, str], None]] = None,
          output=None, labelled_only: bool = False, user_routine=None,
          point_sink: Optional[Callable[[object], None]] = None) -> KernelRun:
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
    `point_from_record` turns a record back into the same Point."""
    lib = equations.lib
    settings = settings_struct(eff, ibr=ibr, ibr_next=ibr_next, lab0=lab0,
                               start_type=start_type, start_labelled=start_labelled)
    prob = ffi.new("abk_problem *")
    prob.user = equations.user
    start_rec = _StartRecord(start, int(eff["NDIM"])) if start is not None else None

    notes: list = []
    pending: list = []   # exception raised inside a callback
    rec = [ffi.new("char[]", 1 << 14)] if point_sink is not None else None

    def _point_cb(ctx, p):
        if pending:
            return 1
        try:
            if point_sink is not None:
                n = lib.abk_point_record(p, rec[0] + RECORD_OFFSET, len(rec[0]) - RECORD_OFFSET)
                if n > len(rec[0]) - RECORD_OFFSET:   # grown once to the biggest point
                    rec[0] = ffi.new("char[]", RECORD_OFFSET + 2 * n)
                    lib.abk_point_record(p, rec[0] + RECORD_OFFSET, n)
                point_sink(ffi.buffer(rec[0], RECORD_OFFSET + n))
            elif on_point is not None:
                on_point(point_from_c(p))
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

    point_cb = ffi.callback("abk_point_cb", _point_cb)
    msg_cb = ffi.callback("abk_msg_cb", _msg_cb)
    cb = ffi.new("abk_callbacks *")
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
    if pending:
        raise pending[0]
    return run


def status_text(status: int, message: str) -> str:
    base = STATUS_NAMES.get(status, f"status {status}")
    return f"{base}: {message}" if message else base
