"""Points as one bytes record: how an accepted point travels from the kernel to a `Result`.

The kernel hands over each point in a callback (an ``abk_point *`` valid only during
the call).  We copy it at once into one bytes record - a fixed header of the scalars
and one block of every array - and keep that record.  It pickles as plain bytes
(the forked child of an isolated run sends it down a pipe unchanged) and it needs no
numpy: `PackedPoint` is a `Point` whose arrays are made from the record the first
time one of them is read.  A run that only writes files and prints the screen table
(``abhv-auto run``) never builds an array, so it never imports numpy.
"""
from __future__ import annotations

import math
import struct
from typing import Optional

from .lazynp import np
from .results import Point

# ints: ibr ntot stable itp lab new_branch ips ndim ntst ncol ntpl npar nfpr nev
#       nins niter locus, the presence flags of the 9 _ARRAYS, then the ICP count
_INTS = 27
# doubles: measure ds_next and the test functions in _FN order
_FN = ("LP", "BP", "HB", "PD", "TR", "BT", "CP", "ZH", "HH", "L1")
_C_FN = ("fn_lp", "fn_bp", "fn_hb", "fn_pd", "fn_tr", "fn_bt", "fn_cp", "fn_zh", "fn_hh", "l1")
_HDR = struct.Struct(f"<{_INTS}i{2 + len(_FN)}d")
_ARRAYS = ("t", "u", "rldot", "udot", "umax", "umin", "ev_re", "ev_im", "ev_logabs")


def pack_c_point(ffi, p) -> bytes:
    """The record of a kernel ``abk_point *`` (call inside the point callback)."""
    null = ffi.NULL
    ndim, ntpl, npar, nfpr, nev = p.ndim, p.ntpl, p.npar, p.nfpr, p.nev
    nu = ntpl * ndim
    has_ev = nev > 0 and p.ev_re != null and p.ev_im != null
    parts = ((p.t, ntpl), (p.u, nu), (p.rldot, nfpr), (p.udot, nu), (p.umax, ndim),
             (p.umin, ndim), (p.ev_re if has_ev else null, nev),
             (p.ev_im if has_ev else null, nev), (p.ev_logabs if has_ev else null, nev))
    flags = []
    chunks = [b""]
    for ptr, n in parts:
        ok = n > 0 and ptr != null
        flags.append(1 if ok else 0)
        if ok:
            chunks.append(ffi.buffer(ptr, 8 * n))
    if npar > 0 and p.par != null:
        chunks.append(ffi.buffer(p.par, 8 * npar))
    else:
        npar = 0
    if nfpr > 0 and p.icp != null:
        chunks.append(ffi.buffer(p.icp, 4 * nfpr))
        nicp = nfpr
    else:
        nicp = 0
    chunks[0] = _HDR.pack(p.ibr, p.ntot, p.stable, p.itp, p.lab, p.new_branch, p.ips, ndim,
                          p.ntst, p.ncol, ntpl, npar, nfpr, nev, p.nins, p.niter, p.locus,
                          *flags, nicp, p.measure, p.ds_next,
                          *(getattr(p, f) for f in _C_FN))
    return b"".join(chunks)


class PackedPoint(Point):
    """A `Point` kept as its kernel record; the arrays are built on first access.

    Behaves as a `Point` in every way (fields, properties, pickling, dataclass
    helpers).  ``lite(name)`` gives 'par' or 'umax' as a tuple without numpy."""

    _ARRAY_FIELDS = ("t", "u", "par", "icp", "rldot", "udot", "umax", "umin", "ev", "ev_logabs")

    def __init__(self, record=None, **fields):
        d = self.__dict__
        d["_a"] = None
        if record is None:              # dataclasses.replace & co: a plain Point's fields
            d["_record"] = None
            d["_a"] = {}
            Point.__init__(self, **fields)
            return
        record = bytes(record)
        d["_record"] = record
        h = _HDR.unpack_from(record, 0)
        (ibr, ntot, stable, itp, lab, new_branch, ips, ndim, ntst, ncol, ntpl, npar, nfpr, nev,
         nins, niter, locus) = h[:17]
        d.update(ibr=ibr, ntot=ntot, stable=None if stable < 0 else bool(stable), itp=itp,
                 lab=lab, new_branch=bool(new_branch), ips=ips, ndim=ndim, ntst=ntst,
                 ncol=ncol, nins=nins, niter=niter, locus=locus, measure=h[_INTS],
                 ds_next=h[_INTS + 1], fn=dict(zip(_FN, h[_INTS + 2:])))

    # --- the record's layout
    def _layout(self):
        h = _HDR.unpack_from(self._record, 0)
        ndim, ntpl, npar, nfpr, nev = h[7], h[10], h[11], h[12], h[13]
        flags = h[17:26]
        nicp = h[26]
        nu = ntpl * ndim
        sizes = (ntpl, nu, nfpr, nu, ndim, ndim, nev, nev, nev)
        off = _HDR.size
        where = {}
        for name, n, ok in zip(_ARRAYS, sizes, flags):
            if ok:
                where[name] = (off, n)
                off += 8 * n
        where["par"] = (off, npar)
        off += 8 * npar
        where["icp"] = (off, nicp)
        return where, ntpl, ndim, nfpr

    def lite(self, name: str) -> tuple:
        """'par' or 'umax' (or any array of the record) as a tuple of floats, no numpy."""
        if self._record is None or self._a:
            return tuple(float(v) for v in getattr(self, name))
        where = self._layout()[0]
        if name not in where:
            return ()
        off, n = where[name]
        return struct.unpack_from(f"<{n}d", self._record, off)

    def _arrays(self) -> dict:
        a = self.__dict__["_a"]
        if a is not None:
            return a
        where, ntpl, ndim, nfpr = self._layout()
        buf = bytearray(self._record)    # one writable copy; the arrays are views of it

        def view(name, dtype=np.float64):
            if name not in where:
                return None
            off, n = where[name]
            return np.frombuffer(buf, dtype=dtype, count=n, offset=off)

        t, u, udot = view("t"), view("u"), view("udot")
        re, im = view("ev_re"), view("ev_im")
        if re is None:
            ev = np.zeros(0, dtype=complex)
        elif math.isfinite(float(np.sum(im))):
            ev = np.empty(re.size, dtype=complex)
            ev.real = re
            ev.imag = im
        else:
            ev = re + 1j * im   # an infinite imaginary part makes the real part nan, as always
        icp = view("icp", np.int32)
        a = {"t": t if t is not None else np.zeros(ntpl),
             "u": u.reshape(ntpl, ndim) if u is not None else None,
             "par": view("par"),
             "icp": icp.astype(int) if icp is not None and icp.size else np.zeros(0, dtype=int),
             "rldot": view("rldot") if nfpr > 0 else None,
             "udot": udot.reshape(ntpl, ndim) if udot is not None else None,
             "umax": view("umax"), "umin": view("umin"), "ev": ev,
             "ev_logabs": view("ev_logabs")}
        self.__dict__["_a"] = a
        return a

    def __reduce__(self):
        # pickles as its record (and any array assigned since): small and numpy-free
        a = self.__dict__["_a"]
        return (_rebuild, (self._record, None if self._record is not None and a is None else
                           {k: getattr(self, k) for k in self._ARRAY_FIELDS},
                           {k: v for k, v in self.__dict__.items() if k not in ("_a", "_record")}))


def _rebuild(record, arrays: Optional[dict], scalars: dict) -> PackedPoint:
    p = PackedPoint.__new__(PackedPoint)
    p.__dict__.update(_a=None, _record=record)
    p.__dict__.update(scalars)
    if arrays is not None:
        p.__dict__["_a"] = dict(arrays)
    return p


def _array_property(name):
    def get(self):
        return self._arrays()[name]

    def set_(self, value):
        self._arrays()[name] = value
    return property(get, set_, doc=f"Point.{name}, built from the kernel record on first use")


for _name in PackedPoint._ARRAY_FIELDS:
    setattr(PackedPoint, _name, _array_property(_name))
del _name
