"""Fortran user files (AUTO's FUNC/STPNT/BCND/ICND/FOPT/PVLS in .f90, .f or .f77).

The file is compiled with gfortran to an object, then linked like a C user file with
csrc/fortran/user_f.c, which fills our `user` routine table from the Fortran symbols
(func_, stpnt_, ...), against the kernel library (build.kernel_library): the same
symbol hygiene as a C user file (only `user` exported, the kernel's internals hidden),
so a SUBROUTINE named like a kernel function replaces nothing.  The library is cached
under a content hash (the kernel library's key, the shim, the user source, flags, both
compiler versions, the link recipe), as C user files are (build.py).

A compile error becomes a one-line BuildError naming the file and line; the whole
compiler output is kept next to the cache as NAME.err for reading.
"""
from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path
from typing import Optional, Sequence

from .errors import BuildError

FORTRAN_SUFFIXES = (".f90", ".f", ".f77", ".F90", ".F")

_FC = "gfortran"
_FC_VERSION: Optional[str] = None
# gfortran's location line: FILE:LINE:COL: (the message follows a few lines later)
_FC_WHERE = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?:(?P<col>\d+):)?\s*$")
_FC_MESSAGE = re.compile(r"^(?P<kind>Error|Fatal Error):\s*(?P<text>.*)$")


def is_fortran(path) -> bool:
    return Path(path).suffix in FORTRAN_SUFFIXES


def shim_source() -> Path:
    from .build import csrc_dir
    return csrc_dir() / "fortran" / "user_f.c"


def _fc_version() -> str:
    global _FC_VERSION
    if _FC_VERSION is None:
        try:
            import subprocess   # only when a Fortran file is built
            r = subprocess.run([_FC, "--version"], capture_output=True, text=True, check=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            raise BuildError(f"cannot run the Fortran compiler {_FC!r} (needed for Fortran "
                             f"user files; Debian: apt-get install gfortran): {exc}") from exc
        _FC_VERSION = r.stdout.splitlines()[0]
    return _FC_VERSION


def compile_error_line(source: Path, stderr: str) -> str:
    """The first error of gfortran's output as 'FILE line N: message'."""
    where = None
    for line in stderr.splitlines():
        m = _FC_WHERE.match(line.strip())
        if m:
            where = (m.group("file"), m.group("line"))
            continue
        m = _FC_MESSAGE.match(line.strip())
        if m:
            if where:
                return f"{source} line {where[1]}: {m.group('kind')}: {m.group('text')}"
            return f"{source}: {m.group('kind')}: {m.group('text')}"
    first = stderr.strip().splitlines()
    return f"{source}: {first[0] if first else 'gfortran failed'}"


def fortran_flags(asan: bool) -> list:
    from .build import _ASAN_FLAGS, _OPT_FLAGS
    return ["-g", "-fPIC"] + list(_ASAN_FLAGS if asan else _OPT_FLAGS)


def build_fortran(source: Path, asan: bool, extra_cflags: Sequence[str], kernel: bool) -> Path:
    """Compile a Fortran user file and link it with the kernel (cached); the .so path."""
    from . import build as b
    _, headers = b._kernel_files(False)
    root = b.csrc_dir()
    shim = shim_source()
    if not shim.is_file():
        raise BuildError(f"the Fortran shim {shim} is missing")
    fflags = fortran_flags(asan)
    cflags = list(b._BASE_FLAGS) + list(b._ASAN_FLAGS if asan else b._OPT_FLAGS) \
        + list(extra_cflags)
    libs = ["-lgfortran"] + list(b._USER_LIBS)
    kernel_key = b._kernel_key(asan) if kernel else "no kernel"
    from .ffidecl import _sha256
    h = _sha256()
    h.update(json.dumps([b._gcc_version(), _fc_version(), fflags, cflags, libs,
                         kernel_key, b._USER_LINK_RECIPE]).encode())
    for f in headers + [shim]:
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    h.update(b"fortran user\0" + source.read_bytes())
    tag = ("-asan" if asan else "") + ("" if kernel else "-nokernel")
    so = b.cache_dir() / "lib" / f"{source.stem}-f{tag}-{h.hexdigest()[:24]}.so"
    if so.is_file():
        b.BUILD_STATS["cache_hits"] += 1
        return so
    so.parent.mkdir(parents=True, exist_ok=True)
    import subprocess
    with tempfile.TemporaryDirectory(dir=so.parent, prefix=".fbuild-") as tmp:
        obj = Path(tmp) / "user_f90.o"
        # -J: module files of the user's MODULEs stay in the temporary directory
        # gfortran knows .f/.f90 by their suffix; .f77 is fixed form named explicitly
        lang = ["-x", "f77"] if source.suffix.lower() == ".f77" else []
        fcmd = [_FC] + fflags + ["-J", tmp, "-c"] + lang + [str(source), "-o", str(obj)]
        # errors="replace": gfortran quotes source lines, which need not be UTF-8
        r = subprocess.run(fcmd, capture_output=True, text=True, errors="replace")
        b.BUILD_STATS["compiles"] += 1
        if r.returncode != 0:
            b.atomic_write(so.with_suffix(".err"), r.stderr)
            raise BuildError("compiling Fortran user file failed: "
                             + compile_error_line(source, r.stderr))
        out = Path(tmp) / "lib.so"
        klib = b.kernel_library(asan, kernel_key) if kernel else None
        cmd = ([b._CC] + cflags + [f"-I{root / 'include'}", f"-I{root}"]
               + [str(shim), str(obj), "-o", str(out)] + b.user_link_flags(klib) + libs)
        r2 = subprocess.run(cmd, capture_output=True, text=True)
        if r2.returncode != 0:
            missing = re.search(r"undefined reference to `(func_|stpnt_)'", r2.stderr)
            if missing:
                routine = missing.group(1).rstrip("_").upper()
                raise BuildError(f"{source}: no SUBROUTINE {routine} (AUTO's Fortran user "
                                 "interface needs FUNC and STPNT)")
            raise BuildError(f"linking Fortran user file {source} failed (gcc exit status "
                             f"{r2.returncode}):\n{r2.stderr.strip()}\ncommand: {' '.join(cmd)}")
        log = (r.stderr + r2.stderr).strip()
        if log:
            b.atomic_write(so.with_suffix(".log"), log)
        os.replace(out, so)
    return so
