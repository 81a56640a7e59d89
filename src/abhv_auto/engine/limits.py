"""Limits checked before a run, so that nothing corrupts a file or fills a
disk or the memory first.  Each error names the key and the limit.

* labels: AUTO's b. rows give TY an I4 and LAB an I5 field, so a label past
  9999 runs into TY (a file no parser reads); NMX/NPR is checked here, the
  kernel refuses a label past 9999 at run time (events.c);
* parameter indices and NPAR: at most 9999 (constants.MAX_INDEX);
* U/THU indices within NDIM;
* every fixed-width integer field of the files that the constants decide: the s.
  header's NTST, NCOL, NDIM (I5), NTPL = NTST*NCOL+1 and NROWPR (I8), NAR = NDIM+1
  (I6), the b./d. rows' BR (I4, negated for periodic orbits); readers split on
  blanks, so a field but a line's first holds width - 1 digits (at NTST = 20000 the
  header ran together as "80001 3 16000620000").  The writers check every record
  again (io.check_fields, output.c), for what only the run decides;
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
#: problems on a mesh (NTST x NCOL): periodic orbits and boundary-value problems
BVP_IPS = (2, 4, 7, 9, 12, 14, 15, 16, 17)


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
    if int(eff["IPS"]) in BVP_IPS:
        ntst, ncol = int(eff["NTST"]), int(eff["NCOL"])
        rows = ncol * n
        # per interval: a (ncol n) x ((ncol+1) n) block and its condensed copies
        return 8 * ntst * (rows * (rows + n) * 4 + n * n * 8) + 8 * npar * ntst * rows * 4
    return 8 * (n * n * 8 + n * npar * 4)


def _check_file_fields(c: Constants, eff: dict, ibr: int) -> None:
    """The s./b. fields the constants fix, against their widths (io.S_HEADER_FIELDS)."""
    from .io import B_ROW_FIELDS, S_HEADER_FIELDS, field_fits
    from .results import record_rows
    width = dict(S_HEADER_FIELDS)
    ips = int(eff["IPS"])
    ndimu, ndim, npar = int(c.get("NDIM")), int(eff["NDIM"]), int(eff["NPAR"])
    bvp = ips in BVP_IPS
    ntst, ncol = (int(eff["NTST"]), int(eff["NCOL"])) if bvp else (1, 0)
    ntpl = ntst * ncol + 1 if bvp else 1
    nfpr = len(eff["ICP"]) + 2
    fields = [("NTST", "NTST", ntst, "the mesh intervals"), ("NCOL", "NCOL", ncol, "the collocation points"),
              ("NDIM", "NDIM", ndimu, "the dimension"),
              ("NTPL", "NTST" if bvp else "NDIM", ntpl, f"NTST*NCOL+1 = {ntst}*{ncol}+1"),
              ("NAR", "NDIM", ndim + 1, f"NDIM+1 = {ndim}+1"),
              ("NROWPR", "NTST" if bvp else "NDIM", record_rows(ndim, ntpl, npar, nfpr, True),
               "the lines of one record")]
    for field, key, value, what in fields:
        w = width[field]
        if not field_fits(value, w):
            raise _err(c, key if key in c else "NDIM",
                       f"{key} = {c.get(key)}: the s. file's header would hold {what} = {value} "
                       f"in its {w}-column field {field} (at most {10 ** (w - 1) - 1}), which "
                       f"no reader reads back; lower {key}")
    br = -abs(ibr) if ips in (2, 12) else abs(ibr)
    if not field_fits(br, dict(B_ROW_FIELDS)["BR"], first=True):
        raise _err(c, "IBR", f"branch number {abs(ibr)}: the b. file's 4-column BR field holds "
                             f"at most {999 if br < 0 else 9999}"
                             + (" (negated for periodic orbits)" if br < 0 else ""))


def check_run(c: Constants, eff: dict, *, lab0: int = 0, start=None, files: bool = True,
              ibr: int = 1) -> None:
    """Everything a run's constants can be refused for before it starts; `files`:
    the run writes b./s./d. files (their field widths are checked too)."""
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
        bvp = int(eff["IPS"]) in BVP_IPS
        keys = "NDIM/NTST/NCOL" if bvp else "NDIM"
        key = "NTST" if bvp and "NTST" in c else "NDIM"
        raise _err(c, key, f"NDIM = {eff['NDIM']}, NTST = {eff['NTST']}, NCOL = {eff['NCOL']} "
                           f"need about {need / 2**30:.1f} GiB for the kernel's arrays, more "
                           f"than the {budget / 2**30:.1f} GiB this machine allows a run; "
                           f"lower {keys}")
    if files:
        _check_file_fields(c, eff, ibr)


class LargeRunWarning(UserWarning):
    """A run whose size makes it take minutes (the CLI prints it as one line)."""


#: seconds per continuation step, measured on the 2-core reference machine (make bench's):
#: an equilibrium step of NDIM n ~ 1.6e-9 n^3 (LU and eigenvalues: Brusselator NDIM 400,
#: 0.1 s), a periodic step ~ 3e-5 s per mesh interval at NCOL*NDIM <= 8 (ab.2 at NTST
#: 2000: 0.06 s), growing as (NCOL*NDIM)^3 beyond
SLOW_RUN_SECONDS = 60.0


def step_seconds(eff: dict) -> float:
    """A rough time per continuation step (the order of magnitude is what counts)."""
    n = int(eff["NDIM"])
    if int(eff["IPS"]) in BVP_IPS:
        ntst, ncol = int(eff["NTST"]), int(eff["NCOL"])
        return ntst * 3e-5 * max(1.0, (ncol * n / 8.0) ** 3)
    return 1.6e-9 * float(n) ** 3 + 1e-5


def slow_run_text(c: Constants, eff: dict) -> str:
    """A warning line for a run that will take minutes, or '' (NMX steps at most)."""
    per = step_seconds(eff)
    nmx = int(eff["NMX"])
    steps = nmx if nmx > 0 else 1000
    total = per * steps
    if total < SLOW_RUN_SECONDS:
        return ""
    size = (f"NTST = {eff['NTST']} x NCOL = {eff['NCOL']} x NDIM = {eff['NDIM']}"
            if int(eff["IPS"]) in BVP_IPS else f"NDIM = {eff['NDIM']}")
    when = (f"about {total / 60:.0f} minutes" if total < 5400 else f"about {total / 3600:.0f} hours")
    return (f"{size} is a large run: roughly {per:.2g} s a step, so up to {steps} steps "
            f"(NMX{' not set' if nmx <= 0 else ''}) take {when} on a machine like the "
            f"reference one")
