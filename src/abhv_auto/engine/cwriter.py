"""The kernel's own b./s./d. writer (csrc/output.c), described from Python.

The C side only formats numbers and streams lines; everything that decides
WHAT the files hold comes from io.py's rules, reused here: the first-section
header (``io.b_header_lines``), the columns (``io._Columns``), the stability
sign (``io._shows_stability``), the TY letters (``constants.ty_name``).  The
files are byte-identical to ``BWriter``/``SWriter``/``DWriter`` output, and
much cheaper: no per-point Python formatting.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, Optional, Sequence

from . import io as aio
from .build import ffi
from .constants import AE_IPS, Constants, ty_name

#: abk_col_kind values (abk.h)
_KINDS = {"par": 0, "measure": 1, "u": 2}
_MAXCOLS = 64


class COutput:
    """An ``abk_output`` struct and the C strings it points to (kept alive here)."""

    def __init__(self, paths: Dict[str, Path], constants: Constants, eff: Dict[str, Any],
                 active_icp: Sequence[int], ndim: Optional[int] = None):
        ndim = int(ndim if ndim is not None else constants.get("NDIM"))
        cols = aio._Columns(constants, eff, ndim)
        if len(cols.specs) > _MAXCOLS:
            raise ValueError(f"the b. file would have {len(cols.specs)} columns; the C writer "
                             f"supports {_MAXCOLS} (use writer='python')")
        header = aio.b_header_lines(constants, eff, list(active_icp), cols.b_title())
        ips, isw = int(eff["IPS"]), int(eff["ISW"])
        self._keep = []
        o = ffi.new("abk_output *")
        o.b_path = self._str(paths.get("b"))
        o.s_path = self._str(paths.get("s"))
        o.d_path = self._str(paths.get("d"))
        o.b_header = self._str("".join(ln + "\n" for ln in header))
        o.b_titles = self._str("   0\n" + cols.b_title() + "\n")
        o.d_title = self._str(cols.screen_title() + "\n")
        o.ncols = len(cols.specs)
        for k, (kind, index) in enumerate(cols.specs):
            o.col_kind[k] = _KINDS[kind]
            o.col_index[k] = int(index)
        o.show_stability = 1 if aio._shows_stability(ips, isw) else 0
        o.negate_br = 1 if ips in (2, 12) else 0
        o.ae = 1 if ips in AE_IPS else 0
        o.iis = int(eff["IIS"])
        o.isw = isw
        o.npar = int(eff["NPAR"])
        o.ndimu = int(constants.get("NDIM"))
        o.npari = int(eff.get("NPARI", 0))
        for itp in range(-99, 100):
            o.ty_names[itp + 99] = ty_name(itp).encode()[:3]
        self.c = o

    def _str(self, text) -> Any:
        if text is None:
            return ffi.NULL
        buf = ffi.new("char[]", str(text).encode("utf-8"))
        self._keep.append(buf)
        return buf


def available(lib) -> bool:
    """Does this library carry the kernel (and with it the C writer, output.c)?
    Libraries built with ``kernel=False`` hold only the user routines."""
    return hasattr(lib, "abk_setup")
