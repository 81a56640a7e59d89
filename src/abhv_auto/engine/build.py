"""Compile and load model libraries: the bundled kernel plus one AUTO-style user file.

A model library is one shared object built from every csrc/*.c and one user
equations file, loaded with cffi in ABI mode.  Libraries are cached on disk under a
content hash (kernel sources and headers, user source, flags, compiler version), so
an unchanged model is never recompiled and a changed parameter always is; files
enter the cache by temp-file + rename, so concurrent processes never load a
half-written object.

`ffi` is the one cffi.FFI of the package; its declarations are read from
csrc/include/abk.h (which includes auto_f2c.h) by a small preprocessor pass, so the
header stays the single source of the C interface.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import cffi
import numpy as np

from .errors import AbhvAutoError, BuildError
from .constants import NPARX

__all__ = ["ffi", "csrc_dir", "cache_dir", "build_library", "load_equations", "load_source",
           "Equations", "UserRoutineError", "BUILD_STATS", "NPARX", "atomic_write", "sha",
           "set_build_progress"]

#: Counters of this process: 'compiles' (gcc runs), 'cache_hits' (library found in the
#: cache), 'generated' (model C files printed from sympy).
BUILD_STATS: Dict[str, int] = {"compiles": 0, "cache_hits": 0, "generated": 0}

# Told one line ("building kernel + ab.c ...") before each compile.  None, the default,
# keeps the library silent; the CLI installs a printer to stderr (a compile takes seconds).
_BUILD_PROGRESS: Optional[Callable[[str], None]] = None


def set_build_progress(callback: Optional[Callable[[str], None]]) -> Optional[Callable[[str], None]]:
    """Install `callback(line)`, called once before each compile (never on a cache hit);
    None silences it.  Returns the previous callback.

        build.set_build_progress(lambda line: print(line, file=sys.stderr))
    """
    global _BUILD_PROGRESS
    previous, _BUILD_PROGRESS = _BUILD_PROGRESS, callback
    return previous


_CC = "gcc"
# -z defs: an unresolved symbol is a link error naming its user, not a dlopen failure later
_BASE_FLAGS = ("-g", "-fPIC", "-shared", "-std=gnu17", "-Wall", "-Wl,-z,defs")
_OPT_FLAGS = ("-O2",)
_ASAN_FLAGS = ("-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer")
_KERNEL_LIBS = ("-llapack", "-lblas", "-lm")
_USER_LIBS = ("-lm",)


class UserRoutineError(AbhvAutoError):
    """A user routine (func, stpnt, pvls) returned a non-zero status."""


def csrc_dir() -> Path:
    """The kernel sources: $ABHV_AUTO_CSRC, else <repo>/csrc."""
    env = os.environ.get("ABHV_AUTO_CSRC")
    return Path(env) if env else Path(__file__).resolve().parents[3] / "csrc"


def cache_dir() -> Path:
    """The build cache: $ABHV_AUTO_CACHE, else ~/.cache/abhv_auto."""
    env = os.environ.get("ABHV_AUTO_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "abhv_auto"


# ---------------------------------------------------------------------------
# cdef from the headers

_DEFINE = re.compile(r"#\s*define\s+(\w+)(\(.*?\))?\s*(.*)")


def _header_declarations(path: Path, defined: Dict[str, str], out: List[str]) -> None:
    """Append the C declarations of `path` that a compiler would see, preprocessor gone.

    Handles what our headers use: #ifdef/#ifndef/#else/#endif, object-like #define
    (kept for substitution), quoted #include (followed), system #include (skipped).
    """
    text = re.sub(r"/\*.*?\*/", " ", path.read_text(), flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"\\\n", " ", text)
    active: List[bool] = []
    for line in text.splitlines():
        stripped = line.strip()
        on = all(active)
        if stripped.startswith("#"):
            directive = stripped[1:].strip()
            word = directive.split()[0] if directive else ""
            arg = directive[len(word):].strip()
            if word in ("ifdef", "ifndef"):
                active.append((arg in defined) == (word == "ifdef"))
            elif word == "else":
                active[-1] = not active[-1]
            elif word == "endif":
                active.pop()
            elif word in ("if", "elif"):
                raise BuildError(f"{path}: '#{word}' is not supported by the cdef extraction")
            elif on and word == "define":
                m = _DEFINE.match(stripped)
                if m:
                    defined[m.group(1)] = "" if m.group(2) else m.group(3).strip()
            elif on and word == "include" and arg.startswith('"'):
                _header_declarations(path.parent / arg.strip('"'), defined, out)
            continue
        if on and stripped:
            out.append(line)


def _cdef_source(include_dir: Path) -> str:
    defined: Dict[str, str] = {}
    lines: List[str] = []
    _header_declarations(include_dir / "abk.h", defined, lines)
    text = "\n".join(lines)
    for name, value in defined.items():  # numeric macros used in array sizes (ABK_MAXLIST)
        if re.fullmatch(r"\(?-?\d+\)?", value):
            text = re.sub(rf"\b{name}\b", value.strip("()"), text)
    # declared without const: cffi's ABI mode reads const globals as constants and
    # refuses non-integer ones; the table is only read through its address
    return text + "\nextern user_function_list user;\n"


def _make_ffi() -> cffi.FFI:
    ffi_ = cffi.FFI()
    ffi_.cdef(_cdef_source(csrc_dir() / "include"))
    return ffi_


#: The package's cffi.FFI: abk.h + auto_f2c.h types + `extern user_function_list user`.
ffi = _make_ffi()


# ---------------------------------------------------------------------------
# compilation

_GCC_VERSION: Optional[str] = None


def _gcc_version() -> str:
    global _GCC_VERSION
    if _GCC_VERSION is None:
        try:
            r = subprocess.run([_CC, "--version"], capture_output=True, text=True, check=True)
            m = subprocess.run([_CC, "-dumpmachine"], capture_output=True, text=True, check=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            raise BuildError(f"cannot run the C compiler {_CC!r}: {exc}") from exc
        _GCC_VERSION = r.stdout.splitlines()[0] + " " + m.stdout.strip()
    return _GCC_VERSION


def _kernel_files(kernel: bool) -> Tuple[List[Path], List[Path]]:
    """(C sources, headers) of the kernel; sources empty without the kernel."""
    root = csrc_dir()
    headers = sorted(root.glob("*.h")) + sorted((root / "include").glob("*.h"))
    sources = sorted(root.glob("*.c")) if kernel else []
    if kernel and not sources:
        raise BuildError(f"no kernel sources (*.c) in {root}; set ABHV_AUTO_CSRC or build "
                         "with kernel=False")
    return sources, headers


def sha(data: Union[bytes, str]) -> str:
    return hashlib.sha256(data.encode() if isinstance(data, str) else data).hexdigest()


def atomic_write(path: Path, data: Union[str, bytes]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _user_source(equations_c: Union[str, os.PathLike]) -> Path:
    """The user file as a path: a path (a PathLike, or a str without a newline) is used
    as is; C source text goes into the cache."""
    if isinstance(equations_c, os.PathLike) or "\n" not in str(equations_c):
        path = Path(equations_c)
        if not path.is_file():
            raise BuildError(f"equations file not found: {path}")
        return path.resolve()
    text = str(equations_c)
    path = cache_dir() / "src" / f"user-{sha(text)[:20]}.c"
    if not path.is_file():
        atomic_write(path, text)
    return path


def _env_asan() -> bool:
    return os.environ.get("ABHV_AUTO_ASAN", "") == "1"


def _build(source: Path, asan: Optional[bool], extra_cflags: Sequence[str],
           kernel: bool) -> Path:
    asan = _env_asan() if asan is None else bool(asan)
    from . import fortran   # Fortran user files: their own recipe (fortran.py)
    if fortran.is_fortran(source):
        return fortran.build_fortran(source, asan, extra_cflags, kernel)
    sources, headers = _kernel_files(kernel)
    root = csrc_dir()
    flags = list(_BASE_FLAGS) + list(_ASAN_FLAGS if asan else _OPT_FLAGS) + list(extra_cflags)
    libs = list(_KERNEL_LIBS if kernel else _USER_LIBS)
    h = hashlib.sha256()
    h.update(json.dumps([_gcc_version(), flags, libs, kernel]).encode())
    for f in sources + headers:
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    h.update(b"user\0" + source.read_bytes())
    tag = ("-asan" if asan else "") + ("" if kernel else "-nokernel")
    so = cache_dir() / "lib" / f"{source.stem}{tag}-{h.hexdigest()[:24]}.so"
    if so.is_file() and _verified(so):
        BUILD_STATS["cache_hits"] += 1
        return so
    try:
        so.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=so.parent, prefix="." + so.stem, suffix=".so.tmp")
    except OSError as exc:
        raise BuildError(f"cannot write the build cache {so.parent}: {exc.strerror or exc} "
                         f"(set ABHV_AUTO_CACHE to a writable directory)") from None
    os.close(fd)
    if _BUILD_PROGRESS is not None:
        _BUILD_PROGRESS(f"building {'kernel + ' if kernel else ''}{source.name}"
                        f"{' (ASan)' if asan else ''} ...")
    cmd = ([_CC] + flags + [f"-I{root / 'include'}", f"-I{root}"]
           + [str(s) for s in sources] + [str(source), "-o", tmp] + libs)
    try:
        r = subprocess.run(cmd, capture_output=True, text=True)
        BUILD_STATS["compiles"] += 1
        if r.returncode != 0:
            raise BuildError(f"compiling {source} failed (gcc exit status {r.returncode}):\n"
                             f"{r.stderr.strip()}\ncommand: {' '.join(cmd)}")
        if r.stderr.strip():  # keep warnings next to the library for later inspection
            atomic_write(so.with_suffix(".log"), r.stderr)
        # the digest first: a library is never in place without the means to check it
        atomic_write(so.with_suffix(".sha256"), sha(Path(tmp).read_bytes()) + "\n")
        os.replace(tmp, so)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return so


def _elf_complete(data: bytes) -> bool:
    """A 64-bit ELF whose section header table (at the end of the file) is all there."""
    if len(data) < 64 or data[:4] != b"\x7fELF" or data[4] != 2:
        return False
    e_shoff = int.from_bytes(data[40:48], "little")
    e_shentsize = int.from_bytes(data[58:60], "little")
    e_shnum = int.from_bytes(data[60:62], "little")
    return 0 < e_shoff and e_shoff + e_shentsize * e_shnum <= len(data)


def _verified(so: Path) -> bool:
    """Is the cached library the one that was built (its SHA-256 as recorded)?
    A truncated or damaged entry (a full disk, a crash, a stray write) would
    crash dlopen or the first call (SIGBUS); it is removed and rebuilt.  An
    entry from before digests were recorded is checked for a complete ELF
    image and gets its digest now."""
    digest = so.with_suffix(".sha256")
    try:
        data = so.read_bytes()
    except OSError:
        return False
    try:
        want = digest.read_text().strip()
    except FileNotFoundError:
        want = None
    except OSError:
        want = ""
    if want is None and _elf_complete(data):
        try:
            atomic_write(digest, sha(data) + "\n")
        except OSError:
            pass   # a read-only cache: still usable
        return True
    if want == sha(data):
        return True
    for f in (so, digest):
        try:
            f.unlink()
        except OSError:
            pass
    return False


def build_library(equations_c: Union[str, os.PathLike], *, asan: Optional[bool] = None,
                  extra_cflags: Sequence[str] = (), kernel: bool = True) -> Path:
    """Compile the kernel (csrc/*.c) and one user file into a cached shared object.

    equations_c: a path to an AUTO-style C file, or its source text.
    asan: AddressSanitizer + UBSan build (-O1); None reads $ABHV_AUTO_ASAN == "1".
    Loading an ASan library into python needs LD_PRELOAD of libasan
    (`gcc -print-file-name=libasan.so`).
    kernel: False compiles the user file alone (enough for func/stpnt/pvls).
    The cache key covers the kernel sources and headers, the user source (not
    headers it includes from its own folder), flags and compiler version.
    Raises BuildError with the compiler's messages on failure.
    """
    return _build(_user_source(equations_c), asan, tuple(extra_cflags), kernel)


# ---------------------------------------------------------------------------
# loading

_LOADED: Dict[str, object] = {}
_LOAD_LOCK = threading.Lock()


def _dlopen(so: Path):
    key = str(so)
    with _LOAD_LOCK:
        lib = _LOADED.get(key)
        if lib is None:
            try:
                lib = ffi.dlopen(key)
            except OSError as exc:
                hint = ""
                if "asan" in str(exc).lower() or "-asan" in so.name:
                    hint = ("\nan ASan build must run with the sanitizer runtime preloaded: "
                            "LD_PRELOAD=$(gcc -print-file-name=libasan.so) python ...")
                raise BuildError(f"cannot load {so}: {exc}{hint}") from exc
            _LOADED[key] = lib
    return lib


@dataclass
class _Buffers:
    """Per-NDIM C buffers backing Equations' calls (reused: one call costs microseconds)."""

    u: np.ndarray
    par: np.ndarray
    f: np.ndarray
    dfdu: np.ndarray
    dfdp: np.ndarray
    icp: np.ndarray
    pu: object
    ppar: object
    pf: object
    pdfdu: object
    pdfdp: object
    picp: object

    @classmethod
    def make(cls, ndim: int) -> "_Buffers":
        arrays = dict(u=np.zeros(ndim), par=np.zeros(NPARX), f=np.zeros(ndim),
                      dfdu=np.zeros(ndim * ndim), dfdp=np.zeros(ndim * NPARX))
        ptrs = {"p" + k: ffi.cast("double *", ffi.from_buffer(a)) for k, a in arrays.items()}
        icp = np.ones(1, dtype=np.intc)  # AUTO's default ICP = [1]
        return cls(icp=icp, picp=ffi.cast("int *", ffi.from_buffer(icp)), **arrays, **ptrs)


class Equations:
    """A loaded model library: the `user` routine table plus numpy wrappers.

    Attributes: lib (cffi dlopen handle; kernel functions abk_* when built with
    the kernel), user (``user_function_list *``), so_path, source_path, ndim (None
    when unknown), params and schedule (set by a model provider such as the
    generated ABHV model, else None; `params` set means the file serves several NDIM).
    The wrappers reuse internal buffers: not thread-safe, one instance per thread.
    """

    def __init__(self, lib, so_path: Path, source_path: Path, ndim: Optional[int] = None,
                 params=None, schedule=None):
        self.lib = lib
        try:
            self.user = ffi.addressof(lib, "user")
        except (AttributeError, KeyError) as exc:
            raise BuildError(f"{source_path}: no user routine table ('user'): an equations file "
                             f"must #include \"auto_f2c.h\" and define func, stpnt, bcnd, icnd, "
                             f"fopt and pvls ({exc})") from None
        self.so_path = Path(so_path)
        self.source_path = Path(source_path)
        self.ndim = ndim
        self.params = params
        self.schedule = schedule
        self._cfunc = self.user.func
        self._buffers: Dict[int, _Buffers] = {}

    def __repr__(self) -> str:
        return (f"Equations(source={self.source_path.name!r}, ndim={self.ndim}, "
                f"so={str(self.so_path)!r})")

    def _buf(self, ndim: int) -> _Buffers:
        b = self._buffers.get(ndim)
        if b is None:
            b = self._buffers[ndim] = _Buffers.make(ndim)
        return b

    def _ndim(self, ndim: Optional[int]) -> int:
        n = self.ndim if ndim is None else ndim
        if n is None:
            raise ValueError(f"NDIM is not known for {self.source_path.name}: pass ndim=")
        return int(n)

    def _load_par(self, b: _Buffers, par) -> None:
        par = np.asarray(par, dtype=float).ravel()
        if par.size > NPARX:
            raise ValueError(f"par has {par.size} entries, at most NPARX = {NPARX} are allowed")
        b.par[:par.size] = par
        b.par[par.size:] = 0.0

    def _check(self, rc: int, routine: str, ndim: int) -> None:
        if rc != 0:
            raise UserRoutineError(f"{routine}() of {self.source_path.name} returned {rc} "
                                   f"(NDIM = {ndim})")

    def func(self, u, par, ijac: int = 0, icp: Optional[Sequence[int]] = None):
        """(f, dfdu, dfdp) at (u, par): f (ndim,); dfdu (ndim, ndim) when ijac >= 1, else
        None; dfdp (ndim, 36), dfdp[i, j] = dF_i/dPAR(j+1), when ijac >= 2, else None.

        ndim = len(u); par is zero-padded to 36; icp (1-based, default [1]) is passed
        through to func for user files that read it.
        """
        u = np.asarray(u, dtype=float)
        n = u.shape[0]
        if self.ndim is not None and n != self.ndim and self.params is None:
            raise ValueError(f"u has {n} entries, {self.source_path.name} has NDIM = {self.ndim}")
        b = self._buf(n)
        b.u[:] = u
        self._load_par(b, par)
        picp = b.picp if icp is None else ffi.new("int[]", [int(i) for i in icp] or [0])
        if ijac >= 1:
            b.dfdu[:] = 0.0
        if ijac >= 2:
            b.dfdp[:] = 0.0
        rc = self._cfunc(n, b.pu, picp, b.ppar, ijac, b.pf, b.pdfdu, b.pdfdp)
        self._check(rc, "func", n)
        dfdu = b.dfdu.reshape((n, n), order="F").copy() if ijac >= 1 else None
        dfdp = b.dfdp.reshape((n, NPARX), order="F").copy() if ijac >= 2 else None
        return b.f.copy(), dfdu, dfdp

    def rhs_batch(self, U, par) -> np.ndarray:
        """F for every row of U (n, ndim) at one par."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        return np.array([self.func(row, par)[0] for row in U]).reshape(U.shape)

    def stpnt(self, t: float = 0.0, ndim: Optional[int] = None, par=None):
        """(u, par) from the user's stpnt at time t; par has 36 entries: zeros, or the
        given `par` (e.g. PAR(11) preset by a dat= start), unless stpnt sets them."""
        n = self._ndim(ndim)
        b = self._buf(n)
        b.u[:] = 0.0
        if par is None:
            b.par[:] = 0.0
        else:
            self._load_par(b, par)
        self._check(self.user.stpnt(n, float(t), b.pu, b.ppar), "stpnt", n)
        return b.u.copy(), b.par.copy()

    def pvls(self, u, par) -> np.ndarray:
        """PAR (36 entries) after the user's pvls at state u."""
        u = np.asarray(u, dtype=float)
        n = u.shape[0]
        b = self._buf(n)
        b.u[:] = u
        self._load_par(b, par)
        self._check(self.user.pvls(n, b.pu, b.ppar), "pvls", n)
        return b.par.copy()


def load_equations(equations_c: Union[str, os.PathLike, None] = None, *,
                   ndim: Optional[int] = None, asan: Optional[bool] = None, kernel: bool = True,
                   extra_cflags: Sequence[str] = (), provider: Optional[str] = None,
                   **provider_args) -> Equations:
    """Build (or fetch from the cache) and load a model library.

    equations_c: a path to (or the text of) an AUTO-style C file; ndim is recorded as
    given.  None: the model of a registered provider (`provider`, default the first
    registered: the generated ABHV model once abhv_auto.vehicle is imported), which
    receives `provider_args` (e.g. params=, schedule=) and ndim.
    """
    if equations_c is None:
        from .models import get_provider
        return get_provider(provider)(ndim=ndim, asan=asan, kernel=kernel,
                                      extra_cflags=extra_cflags, **provider_args)
    for k, v in provider_args.items():
        if v is not None:
            raise ValueError(f"{k}= applies to a generated model only, not to a user "
                             "equations file")
    return load_source(_user_source(equations_c), ndim=ndim, asan=asan, kernel=kernel,
                       extra_cflags=extra_cflags)


def load_source(source: Path, *, ndim: Optional[int] = None, asan: Optional[bool] = None,
                kernel: bool = True, extra_cflags: Sequence[str] = (), params=None,
                schedule=None) -> Equations:
    """Compile (cached) and load one C file already on disk."""
    so = _build(Path(source), asan, tuple(extra_cflags), kernel)
    return Equations(_dlopen(so), so, Path(source), ndim=ndim, params=params, schedule=schedule)
