"""Points as one bytes record: how an accepted point travels from the kernel to a `Result`.

The kernel hands over each point in a callback (an ``abk_point *`` valid only during
the call).  One kernel call, abk_point_record (csrc/record.c), copies it into one flat
record - the struct, then every array - and we keep that record as bytes.  The forked
child of an isolated run sends it down the pipe unchanged, it pickles as bytes, and it
needs no numpy: `PackedPoint` is a `Point` whose arrays are made from the record the first
time one of them is read.  A run that only writes files and prints the screen table
(``abhv-auto run``) never builds an array, so it never imports numpy.
"""
from __future__ import annotations

import math
import struct
from typing import Optional

from .ffidecl import ffi
from .lazynp import np
from .results import Point

# The record is abk_point_record's (csrc/record.c): the abk_point struct itself, then
# _NARRAYS int32 element counts, then the arrays in _ARRAYS order (icp int32, the
# rest doubles).  Same process image on both ends of the pipe: native layout.
_FN = ("LP", "BP", "HB", "PD", "TR", "BT", "CP", "ZH", "HH", "L1")
_C_FN = ("fn_lp", "fn_bp", "fn_hb", "fn_pd", "fn_tr", "fn_bt", "fn_cp", "fn_zh", "fn_hh", "l1")
_ARRAYS = ("t", "u", "par", "icp", "rldot", "udot", "umax", "umin", "ev_re", "ev_im",
           "ev_logabs")
_NARRAYS = len(_ARRAYS)
_STRUCT = ffi.sizeof("abk_point")
_COUNTS = struct.Struct(f"={_NARRAYS}i")
_INT_FIELDS = ("ibr", "ntot", "stable", "itp", "lab", "new_branch", "ips", "ndim", "ntst",
               "ncol", "ntpl", "npar", "nfpr", "nev", "nins", "niter", "locus")
_DOUBLE_FIELDS = ("measure", "ds_next") + _C_FN


def _scalar_layout():
    """One struct format reading every scalar of the abk_point at the head of a record
    (offsets from the FFI, the pointers skipped): one unpack per point instead of a
    cffi cast and thirty attribute reads."""
    items = sorted([(ffi.offsetof("abk_point", n), n, "i") for n in _INT_FIELDS]
                   + [(ffi.offsetof("abk_point", n), n, "d") for n in _DOUBLE_FIELDS])
    fmt, pos, names = "=", 0, []
    for off, name, code in items:
        if off > pos:
            fmt += f"{off - pos}x"
        fmt += code
        names.append(name)
        pos = off + (4 if code == "i" else 8)
    return struct.Struct(fmt), tuple(names)


_SCALARS, _SCALAR_NAMES = _scalar_layout()


class PackedPoint(Point):
    """A `Point` kept as its kernel record; the arrays are built on first access.

    Behaves as a `Point` in every way (fields, properties, pickling, replace
    helpers).  ``lite(name)`` gives 'par' or 'umax' as a tuple without numpy."""

    _ARRAY_FIELDS = ("t", "u", "par", "icp", "rldot", "udot", "umax", "umin", "ev", "ev_logabs")

    def __init__(self, record=None, **fields):
        d = self.__dict__
        d["_a"] = None
        if record is None:              # Point.replace & co: a plain Point's fields
            d["_record"] = None
            d["_a"] = {}
            Point.__init__(self, **fields)
            return
        record = bytes(record)
        d["_record"] = record
        q = dict(zip(_SCALAR_NAMES, _SCALARS.unpack_from(record, 0)))
        stable = q["stable"]
        d.update(ibr=q["ibr"], ntot=q["ntot"], stable=None if stable < 0 else bool(stable),
                 itp=q["itp"], lab=q["lab"], new_branch=bool(q["new_branch"]), ips=q["ips"],
                 ndim=q["ndim"], ntst=q["ntst"], ncol=q["ncol"], nins=q["nins"],
                 niter=q["niter"], locus=q["locus"], measure=q["measure"],
                 ds_next=q["ds_next"], fn={k: q[c] for k, c in zip(_FN, _C_FN)})
        d["_shape"] = (q["ntpl"], q["ndim"], q["nfpr"])

    # --- the record's layout
    def _layout(self):
        """{array name: (byte offset, element count)} of the record's non-empty arrays."""
        counts = _COUNTS.unpack_from(self._record, _STRUCT)
        off = _STRUCT + _COUNTS.size
        where = {}
        for name, n in zip(_ARRAYS, counts):
            if n > 0:
                where[name] = (off, n)
                off += (4 if name == "icp" else 8) * n
        return where

    def lite(self, name: str) -> tuple:
        """'par' or 'umax' (or any array of the record) as a tuple of floats, no numpy."""
        if self._record is None or self._a:
            return tuple(float(v) for v in getattr(self, name))
        where = self._layout()
        if name not in where:
            return ()
        off, n = where[name]
        return struct.unpack_from(f"={n}{'i' if name == 'icp' else 'd'}", self._record, off)

    def _arrays(self) -> dict:
        a = self.__dict__["_a"]
        if a is not None:
            return a
        where = self._layout()
        ntpl, ndim, nfpr = self._shape
        buf = bytearray(self._record)    # one writable copy; the arrays are views of it

        def view(name, dtype=np.float64):
            if name not in where:
                return None
            off, n = where[name]
            return np.frombuffer(buf, dtype=dtype, count=n, offset=off)

        t, u, udot = view("t"), view("u"), view("udot")
        re, im = view("ev_re"), view("ev_im")
        if re is None or im is None:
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
        arrays = None if self._record is not None and a is None else \
            {k: getattr(self, k) for k in self._ARRAY_FIELDS}
        return (_rebuild, (self._record, arrays,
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
