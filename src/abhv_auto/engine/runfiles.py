"""The files of one run: streaming b./s./d. from Points (io.py's writers), the
rebuild after a crash, and how a failed write is told apart (runner.py's helpers).
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Optional

from . import io as aio
from .constants import Constants
from .errors import KernelError
from .kernel import KernelRun
from .results import Point


def active_icp(eff: dict) -> list:
    """The parameters the kernel actually frees: the principal one for
    equilibria (further ICP entries are only printed), principal + period for
    periodic orbits."""
    icp = list(eff["ICP"])
    if eff.get("LOCUS_ICP"):
        return list(eff["LOCUS_ICP"])   # LPC / PD / TR curves of cycles (IPS = 2, ISW = 2)
    if int(eff["ISW"]) == 3 and int(eff["IPS"]) in (0, 1):
        return icp[:3]   # BP curves of a generic problem: three free parameters
    if abs(int(eff["ISW"])) == 2 and int(eff["IPS"]) in (0, 1):
        return icp[:2]   # fold / Hopf / (non-generic) BP curves: two free parameters
    return icp[:2] if int(eff["IPS"]) == 2 else icp[:1]


class Files:
    def __init__(self, outdir: Optional[Path], name: str, constants: Constants, eff: dict,
                 paths: Optional[dict] = None):
        self.paths = paths or {k: outdir / f"{k}.{name}" for k in ("b", "s", "d")}
        self.constants, self.eff = constants, eff
        self.b = aio.BWriter(self.paths["b"], constants, eff, active_icp(eff))
        self.s = aio.SWriter(self.paths["s"], constants, eff)
        self.d = aio.DWriter(self.paths["d"], constants, eff)
        self.first = True

    def point(self, p: Point):
        if self.first or p.new_branch:
            self.b.start_section(p, first=self.first)
            self.first = False
        self.b.write_point(p)
        self.d.write_point(p)
        if p.lab > 0:
            self.s.write_point(p)
            self.b.flush()
            self.s.flush()

    def note(self, ibr, ntot, text):
        self.d.note(ibr, ntot, text)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for w in (self.b, self.s, self.d):
            w.close()
        return False




def name_real_files(outcome, swap) -> None:
    def real(text):
        for k, hidden in swap.write_paths.items():
            text = text.replace(str(hidden), str(swap.paths[k]))
        return text
    err = outcome.error
    if isinstance(err, KernelError):
        err.message = real(err.message)
        err.args = tuple(real(a) if isinstance(a, str) else a for a in err.args)
    kr = outcome.value
    if isinstance(kr, KernelRun) and kr.message:
        try:
            kr.message = real(kr.message)
        except AttributeError:
            pass


@contextlib.contextmanager
def write_errors():
    """A failed write of the Python writers as the kernel's writer reports one
    (KernelError ABK_ERR_IO): so it travels from the isolated child intact and the
    runner knows to keep the previous files."""
    try:
        yield
    except OSError as exc:
        what = f"'{exc.filename}'" if exc.filename else "the b./s./d. files"
        raise KernelError(-8, f"cannot write an output file: writing {what} failed: "
                              f"{exc.strerror or exc}") from None


#: errno values of a write that the disk refused (ENOSPC, EDQUOT, EFBIG, EIO)
_WRITE_ERRNOS = (28, 122, 27, 5)


def write_failed(outcome) -> bool:
    """Did writing the new files fail (a full disk, a quota, a file size limit)?  Then
    the previous files are put back."""
    if outcome is None:
        return False
    if outcome.kind == "done":
        return getattr(outcome.value, "status", 0) == -8   # ABK_ERR_IO
    err = outcome.error
    if isinstance(err, KernelError):
        return err.status == -8
    return isinstance(err, OSError) and err.errno in _WRITE_ERRNOS


def output_dir(outdir) -> Path:
    from .errors import OutputError
    out = Path(outdir)
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"output directory {str(out)!r} is not a directory")
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".abhv-write-test-{os.getpid()}"
        probe.touch()
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"cannot write in the output directory {str(out)!r}: "
                          f"{exc.strerror or exc}") from None
    return out


def rewrite_files(paths: dict, constants: Constants, eff: dict, events: list) -> None:
    """After the child died mid-write: the files again, from the points the
    parent received, each written beside its target and renamed into place."""
    tmp = {k: p.with_name(f".{p.name}.{os.getpid()}.tmp") for k, p in paths.items()}
    try:
        with Files(None, "", constants, eff, paths=tmp) as files:
            for tag, item in events:
                if tag == "P":
                    files.point(item)
                elif item[0] >= 1:   # notes only, as the streaming writers
                    files.note(*item[1:])
        for k, p in paths.items():
            os.replace(tmp[k], p)
    finally:
        for t in tmp.values():
            if t.exists():
                t.unlink()


