"""Limits checked before a run, so that nothing corrupts a file or fills a
disk or the memory first.  Each error names the key and the limit.

* labels: AUTO's b. rows give TY an I4 and LAB an I5 field, so a label past
  9999 runs into TY (a file no parser reads); NMX/NPR is checked here, the
  kernel refuses a label past 9999 at run time (events.c);
* parameter indices and NPAR: at most 9999 (constants.MAX_INDEX);
* U/THU indices within NDIM;
* memory: the kernel's arrays for NDIM/NTST/NCOL must fit (a rough upper
  estimate of its largest allocations against the machine's memory);
* an end: NMX = 0 means "no limit" in AUTO; without NMX and without any
  stopping bound (RL0/RL1/A0/A1, UZSTOP or a negative UZR, STOP) a run only
  ends when the disk is full, so it is refused.
"""
from __future__ import annotations

import os
from .constants import HUGE, MAX_INDEX, Constants
from .errors import ConstantsError

MAX_LABEL = 9999


def _err(c: Constants, key: str, why: str) -> ConstantsError:
    return ConstantsError(why, key=key, line=c.line_of(key), path=getattr(c, "path", None))


def memory_budget() -> int:
    """Bytes a run may plan for: half the physical memory, at most 16 GiB."""
    try:
        phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        phys = 8 << 30
    return min(phys // 2, 16 << 30)


def kernel_bytes(eff: dict) -> int:
    """A generous upper estimate of the kernel's largest allocations."""
    n = int(eff["NDIM"]) + 2
    npar = int(eff["NPAR"])
    if int(eff["IPS"]) in (2, 4, 7, 9, 12, 14, 15, 16, 17):
        ntst, ncol = int(eff["NTST"]), int(eff["NCOL"])
        rows = ncol * n
        # per interval: a (ncol n) x ((ncol+1) n) block and its condensed copies
        return 8 * ntst * (rows * (rows + n) * 4 + n * n * 8) + 8 * npar * ntst * rows * 4
    return 8 * (n * n * 8 + n * npar * 4)


def check_run(c: Constants, eff: dict, *, lab0: int = 0, start=None) -> None:
    ndim = int(c.get("NDIM"))
    for key in ("U", "THU"):
        if c.get(key):
            for i in c.resolved(key):
                if not 1 <= abs(int(i)) <= ndim:
                    raise _err(c, key, f"{key} index {i} is beyond NDIM = {ndim}")
    npar = int(eff["NPAR"])
    if npar > MAX_INDEX:
        raise _err(c, "NPAR", f"NPAR = {npar}: AUTO's files hold at most {MAX_INDEX} parameters")
    nmx, npr = int(eff["NMX"]), int(eff["NPR"])
    if lab0 >= MAX_LABEL:
        raise _err(c, "LAB", f"labels would start at {lab0 + 1}, beyond {MAX_LABEL} (the widest "
                             "label AUTO's b. files hold)")
    if npr > 0 and nmx > 0 and lab0 + nmx // npr > MAX_LABEL - 1:
        raise _err(c, "NPR", f"NMX = {nmx} with NPR = {npr} gives {nmx // npr} labels after "
                             f"label {lab0}: more than {MAX_LABEL}, the widest label AUTO's b. "
                             f"files hold; raise NPR or lower NMX")
    if nmx == 0:
        bounded = (eff["RL0"] > -HUGE or eff["RL1"] < HUGE or eff["A0"] > -HUGE
                   or eff["A1"] < HUGE or eff["UZSTOP"] or eff["STOP"]
                   or any(int(i) < 0 for i, _ in eff["UZR"]))
        if not bounded:
            raise _err(c, "NMX", "NMX is not set (0: no limit) and no stopping bound is given "
                                 "(RL0, RL1, A0, A1, UZSTOP, STOP or a negative UZR index): the "
                                 "run would end only when the disk is full; set NMX")
    need, budget = kernel_bytes(eff), memory_budget()
    if need > budget:
        bvp = int(eff["IPS"]) in (2, 4, 7, 9, 12, 14, 15, 16, 17)
        keys = "NDIM/NTST/NCOL" if bvp else "NDIM"
        key = "NTST" if bvp and "NTST" in c else "NDIM"
        raise _err(c, key, f"NDIM = {eff['NDIM']}, NTST = {eff['NTST']}, NCOL = {eff['NCOL']} "
                           f"need about {need / 2**30:.1f} GiB for the kernel's arrays, more "
                           f"than the {budget / 2**30:.1f} GiB this machine allows a run; "
                           f"lower {keys}")
