"""Compile and load model libraries: one AUTO-style user file against the bundled kernel.

The kernel (csrc/*.c) is built once per content into its own shared library; a user
equations file is compiled alone and linked against it into a small shared object,
loaded with cffi in ABI mode.  Everything is cached on disk under content hashes
(kernel sources and headers, user source, flags, compiler version), so an unchanged
model is never recompiled, a changed parameter always is, and a new model costs one
small compile and one link; files enter the cache by temp-file + rename, so
concurrent processes never load a half-written object.

`ffi` is the one cffi.FFI of the package; its declarations are read from
csrc/include/abk.h (which includes auto_f2c.h) by a small preprocessor pass, so the
header stays the single source of the C interface.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import threading
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from .lazynp import np

from .errors import AbhvAutoError, BuildError
from .record import Record
from .ffidecl import _sha256, _cdef_source, atomic_write, cache_dir, csrc_dir, ffi, sha  # noqa: F401
from .constants import NPARX

__all__ = ["ffi", "csrc_dir", "cache_dir", "build_library", "kernel_library",
           "compile_user_object", "link_user_library", "load_equations", "load_source",
           "Equations", "UserRoutineError", "BUILD_STATS", "NPARX", "atomic_write", "sha",
           "set_build_progress"]

#: Counters of this process: 'compiles' (user files compiled), 'links' (user libraries
#: linked), 'kernel_builds' (kernel libraries compiled), 'cache_hits' (user library found
#: in the cache), 'generated' (model C files printed from sympy).
BUILD_STATS: Dict[str, int] = {"compiles": 0, "links": 0, "kernel_builds": 0, "cache_hits": 0,
                               "generated": 0}

from .buildlog import set_build_progress  # noqa: E402,F401 (re-exported)
from . import buildlog as _buildlog  # noqa: E402


class UserRoutineError(AbhvAutoError):
    """A user routine (func, stpnt, pvls) returned a non-zero status."""


# ---------------------------------------------------------------------------
# compilation
#
# The kernel (csrc/*.c) is compiled once per content into its own library,
# lib/libabk-<hash>.so.  A user file is compiled alone into an object
# (obj/<stem>-<hash>.o) and linked into a small library lib/<stem>-<hash>.so that
# names libabk as a dependency, found beside it (rpath $ORIGIN); cffi's dlopen of
# the user library brings libabk in, and the handle sees both the `user` table and
# the abk_* functions.  A new equations file therefore costs one small compile and
# one link, not a kernel build.

_CC = "gcc"
_CFLAGS = ("-g", "-fPIC", "-std=gnu17", "-Wall")
# -z defs: an unresolved symbol is a link error naming its user, not a dlopen failure later
_SHARED = ("-shared", "-Wl,-z,defs")
_OPT_FLAGS = ("-O2",)
_ASAN_FLAGS = ("-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer")
_KERNEL_LIBS = ("-llapack", "-lblas", "-lm")
_USER_LIBS = ("-lm",)
# the flags of a one-step build (compile + link in one gcc run), as fortran.py uses them
_BASE_FLAGS = _CFLAGS + _SHARED
# Symbol hygiene.  The kernel exports only what csrc/include/abk.h declares (the abk_*
# API and getp(): the header sets their visibility to default, everything else is
# hidden) and binds its own references to those at link time (-Bsymbolic), so a user
# function named like a kernel function -- internal (ae_eval) or exported (abk_version)
# -- cannot replace the kernel's.  A user library exports only its `user` table
# (version script): its own functions stay local, so neither the kernel, nor LAPACK,
# nor anything else in the process can capture them, and the abk_* names looked up
# through the user library's handle are always the kernel's.
_KERNEL_VISIBILITY = ("-fvisibility=hidden", "-Wl,-Bsymbolic")
_USER_EXPORTS = "{\n  global: user;\n  local: *;\n};\n"


def _stat_signature(files: Sequence[Path]) -> list:
    sig = []
    for f in files:
        name = os.fspath(f)
        st = os.stat(name)
        sig.append([name, st.st_size, st.st_mtime_ns])
    return sig


def _listing(folder: Path, suffix: str) -> List[Path]:
    """The files *suffix of folder, sorted (os.scandir: pathlib's glob costs ms per run)."""
    try:
        with os.scandir(folder) as it:
            names = sorted(e.name for e in it if e.name.endswith(suffix) and e.is_file())
    except FileNotFoundError:
        return []
    return [folder / n for n in names]


_STAMPS: Dict[str, Tuple[list, str]] = {}


def _stamped(key: str, files: Sequence[Path], compute) -> str:
    """compute() (a content hash, a compiler version), remembered on disk while the
    (path, size, mtime) of `files` stay the same: an unchanged kernel is not re-read and
    gcc is not asked its version on every run.  The signature is taken before compute(),
    so a file edited meanwhile is seen as changed next time."""
    sig = _stat_signature(files)
    mem = _STAMPS.get(key)
    if mem is not None and mem[0] == sig:
        return mem[1]
    path = cache_dir() / "lib" / "stamps.json"
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            data = {}
    except (OSError, ValueError):
        data = {}
    entry = data.get(key)
    if isinstance(entry, dict) and entry.get("sig") == sig and isinstance(entry.get("value"), str):
        value = entry["value"]
    else:
        value = compute()
        data[key] = {"sig": sig, "value": value}
        try:  # concurrent writers: the last one wins; every entry is recomputable
            atomic_write(path, json.dumps(data, indent=0))
        except OSError:
            pass
    _STAMPS[key] = (sig, value)
    return value


def _gcc_version() -> str:
    exe = shutil.which(_CC)
    if exe is None:
        raise BuildError(f"cannot run the C compiler {_CC!r}: not found on PATH")
    exe_path = Path(os.path.realpath(exe))

    def ask() -> str:
        import subprocess   # here: a warm run never starts a compiler
        try:
            r = subprocess.run([_CC, "--version"], capture_output=True, text=True, check=True)
            m = subprocess.run([_CC, "-dumpmachine"], capture_output=True, text=True, check=True)
        except (OSError, subprocess.CalledProcessError) as exc:
            raise BuildError(f"cannot run the C compiler {_CC!r}: {exc}") from exc
        return r.stdout.splitlines()[0] + " " + m.stdout.strip()

    return _stamped(f"cc:{exe}", [exe_path], ask)


def _kernel_files(kernel: bool) -> Tuple[List[Path], List[Path]]:
    """(C sources, headers) of the kernel; sources empty without the kernel."""
    root = csrc_dir()
    headers = _listing(root, ".h") + _listing(root / "include", ".h")
    sources = _listing(root, ".c") if kernel else []
    if kernel and not sources:
        raise BuildError(f"no kernel sources (*.c) in {root}; set ABHV_AUTO_CSRC or build "
                         "with kernel=False")
    return sources, headers


def _content_hash(files: Sequence[Path]) -> str:
    root = csrc_dir()
    h = _sha256()
    for f in files:
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _files_hash(what: str, files: Sequence[Path]) -> str:
    return _stamped(f"{what}:{csrc_dir()}", files, lambda: _content_hash(files))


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


def _mode_flags(asan: bool) -> List[str]:
    return list(_ASAN_FLAGS if asan else _OPT_FLAGS)


def _run_compiler(cmd: List[str], target: Path, what: str) -> None:
    """Run `cmd`, whose output argument is the placeholder "TMP" (a temp file beside
    `target`), then move the result to `target` atomically; BuildError with the
    compiler's messages on failure."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix="." + target.stem,
                                   suffix=target.suffix + ".tmp")
    except OSError as exc:
        raise BuildError(f"cannot write the build cache {target.parent}: {exc.strerror or exc} "
                         f"(set ABHV_AUTO_CACHE to a writable directory)") from None
    os.close(fd)
    cmd = [tmp if a == "TMP" else a for a in cmd]
    try:
        import subprocess
        # errors="replace": the compiler quotes source lines, which need not be UTF-8
        r = subprocess.run(cmd, capture_output=True, text=True, errors="replace")
        if r.returncode != 0:
            raise BuildError(f"{what} failed (gcc exit status {r.returncode}):\n"
                             f"{r.stderr.strip()}\ncommand: {' '.join(cmd)}")
        if r.stderr.strip():  # keep warnings next to the file for later inspection
            atomic_write(target.with_suffix(".log"), r.stderr)
        # the digest first: a cached file is never in place without the means to check it
        atomic_write(target.with_suffix(".sha256"), sha(Path(tmp).read_bytes()) + "\n")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _kernel_key(asan: bool) -> str:
    sources, headers = _kernel_files(True)
    return sha(json.dumps([_gcc_version(), _CFLAGS, _SHARED, _KERNEL_VISIBILITY,
                           _mode_flags(asan), _KERNEL_LIBS,
                           _files_hash("kernel", sources + headers)]))


def kernel_library(asan: Optional[bool] = None, key: Optional[str] = None) -> Path:
    """The kernel alone as a shared library, lib/libabk[-asan]-<hash>.so in the cache,
    compiled when its sources, headers, flags or compiler change (minutes of gcc once per
    checkout, not per model).  Its soname is its file name, so user libraries that link
    it find it beside them."""
    asan = _env_asan() if asan is None else bool(asan)
    key = key or _kernel_key(asan)
    sources, _ = _kernel_files(True)
    root = csrc_dir()
    lib = cache_dir() / "lib" / f"libabk{'-asan' if asan else ''}-{key[:24]}.so"
    if lib.is_file() and _verified(lib):
        return lib
    cmd = ([_CC] + list(_CFLAGS) + list(_SHARED) + list(_KERNEL_VISIBILITY) + _mode_flags(asan)
           + [f"-Wl,-soname,{lib.name}", f"-I{root / 'include'}", f"-I{root}"]
           + [str(s) for s in sources] + ["-o", "TMP"] + list(_KERNEL_LIBS))
    _run_compiler(cmd, lib, f"compiling the kernel library from {root}")
    BUILD_STATS["kernel_builds"] += 1
    return lib


def _user_object_key(source: Path, asan: bool, extra_cflags: Sequence[str]) -> str:
    """What the user object depends on: the compiler, flags, the kernel's headers (the user
    file includes auto_f2c.h) and the user source (not headers it includes itself)."""
    _, headers = _kernel_files(False)
    return sha(json.dumps([_gcc_version(), _CFLAGS, _mode_flags(asan), list(extra_cflags),
                           _files_hash("headers", headers), sha(source.read_bytes())]))


def compile_user_object(source: Path, *, asan: bool, extra_cflags: Sequence[str] = (),
                        key: Optional[str] = None) -> Path:
    """One user equations file compiled alone into obj/<stem>[-asan]-<hash>.o (cached)."""
    key = key or _user_object_key(source, asan, extra_cflags)
    obj = cache_dir() / "obj" / f"{source.stem}{'-asan' if asan else ''}-{key[:24]}.o"
    if obj.is_file() and _verified(obj):
        return obj
    root = csrc_dir()
    cmd = ([_CC] + list(_CFLAGS) + _mode_flags(asan) + list(extra_cflags)
           + [f"-I{root / 'include'}", f"-I{root}", "-c", str(source), "-o", "TMP"])
    _run_compiler(cmd, obj, f"compiling {source}")
    BUILD_STATS["compiles"] += 1
    return obj


def user_exports_map() -> Path:
    """The linker version script of every user library: only `user` is exported."""
    path = cache_dir() / "lib" / f"user-exports-{sha(_USER_EXPORTS)[:12]}.map"
    try:
        if path.read_text() == _USER_EXPORTS:
            return path
    except OSError:
        pass
    try:
        atomic_write(path, _USER_EXPORTS)
    except OSError as exc:
        raise BuildError(f"cannot write the build cache {path.parent}: {exc.strerror or exc} "
                         f"(set ABHV_AUTO_CACHE to a writable directory)") from None
    return path


#: Part of every user library's cache key: a change of the link recipe relinks.
_USER_LINK_RECIPE = sha(json.dumps([_SHARED, _USER_EXPORTS]))


def user_link_flags(kernel_lib: Optional[Path]) -> List[str]:
    """The link flags of a user library (C or Fortran) beyond its objects: the export
    map, and `kernel_lib` as a dependency found beside it at run time."""
    return ([f"-Wl,--version-script={user_exports_map()}"]
            # --no-as-needed: the user file rarely calls the kernel, but the handle cffi
            # opens must carry the abk_* functions, so libabk is always a dependency
            + (["-Wl,--no-as-needed", str(kernel_lib), "-Wl,--as-needed", "-Wl,-rpath,$ORIGIN"]
               if kernel_lib is not None else []))


def link_user_library(objects: Sequence[Path], target: Path, *, asan: bool,
                      kernel_lib: Optional[Path] = None, libs: Sequence[str] = ()) -> Path:
    """User objects into the shared library `target`, against `kernel_lib` (found at run
    time beside `target`: both live in the cache's lib/) or, without it, the user routines
    alone.  `libs`: further link libraries (e.g. a Fortran runtime).  The library exports
    its `user` table only (user_link_flags)."""
    if kernel_lib is not None and kernel_lib.parent != target.parent:
        raise BuildError(f"the kernel library {kernel_lib} must sit beside {target}")
    cmd = ([_CC] + list(_SHARED) + (list(_ASAN_FLAGS) if asan else [])
           + [str(o) for o in objects] + ["-o", "TMP"] + user_link_flags(kernel_lib)
           + list(libs) + list(_USER_LIBS))
    _run_compiler(cmd, target, f"linking {', '.join(str(o) for o in objects)}")
    BUILD_STATS["links"] += 1
    return target


def _build(source: Path, asan: Optional[bool], extra_cflags: Sequence[str],
           kernel: bool) -> Path:
    asan = _env_asan() if asan is None else bool(asan)
    if source.suffix not in (".c", ".h"):   # a C file never loads the Fortran recipe
        from . import fortran   # Fortran user files: their own recipe (fortran.py)
        if fortran.is_fortran(source):
            return fortran.build_fortran(source, asan, extra_cflags, kernel)
    obj_key = _user_object_key(source, asan, extra_cflags)
    kernel_key = _kernel_key(asan) if kernel else "no kernel"
    tag = ("-asan" if asan else "") + ("" if kernel else "-nokernel")
    so = cache_dir() / "lib" / f"{source.stem}{tag}-{sha(obj_key + kernel_key + _USER_LINK_RECIPE)[:24]}.so"
    if so.is_file() and _verified(so):
        BUILD_STATS["cache_hits"] += 1
        return so
    if _buildlog.progress is not None:
        fresh_kernel = kernel and not (cache_dir() / "lib" /
                                       f"libabk{'-asan' if asan else ''}-{kernel_key[:24]}.so").is_file()
        _buildlog.progress(f"building {'kernel + ' if fresh_kernel else ''}{source.name}"
                        f"{' (ASan)' if asan else ''} ...")
    obj = compile_user_object(source, asan=asan, extra_cflags=extra_cflags, key=obj_key)
    klib = kernel_library(asan, kernel_key) if kernel else None
    return link_user_library([obj], so, asan=asan, kernel_lib=klib)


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
    """One user file compiled alone and linked against the kernel library into a cached
    shared object (the kernel library is built first if it is not in the cache yet).

    equations_c: a path to an AUTO-style C file, or its source text.
    asan: AddressSanitizer + UBSan build (-O1, kernel library too); None reads
    $ABHV_AUTO_ASAN == "1".  Loading an ASan library into python needs LD_PRELOAD of
    libasan (`gcc -print-file-name=libasan.so`).
    kernel: False links the user routines alone (enough for func/stpnt/pvls).
    extra_cflags apply to the user file only.
    The cache keys cover the kernel sources and headers, the user source (not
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


class _Buffers(Record):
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
    FIELDS = ('u', 'par', 'f', 'dfdu', 'dfdp', 'icp', 'pu', 'ppar', 'pf', 'pdfdu', 'pdfdp', 'picp')

    @classmethod
    def make(cls, ndim: int) -> "_Buffers":
        arrays = dict(u=np.zeros(ndim), par=np.zeros(NPARX), f=np.zeros(ndim),
                      dfdu=np.zeros(ndim * ndim), dfdp=np.zeros(ndim * NPARX))
        ptrs = {"p" + k: ffi.cast("double *", ffi.from_buffer(a)) for k, a in arrays.items()}
        icp = np.ones(1, dtype=np.intc)  # AUTO's default ICP = [1]
        return cls(icp=icp, picp=ffi.cast("int *", ffi.from_buffer(icp)), **arrays, **ptrs)


# A wrong NDIM shows as a user routine writing past the arrays it is given (a heap
# corruption abort, or silently wrong numbers) or leaving entries unset (a "singular
# Jacobian").  The start of a run probes stpnt and func once with arrays followed by a
# guard of _GUARD entries holding _CANARY, and names NDIM when the guard was written.
_GUARD = 64
_CANARY = float.fromhex("-0x1.5a5a5a5a5a5a5p+77")   # about -1.6e23 with a bit pattern no
#                                                     model computes by chance


def _guarded(n: int, fill: float = 0.0):
    """A C double array of n entries (set to `fill`) followed by _GUARD canaries."""
    a = ffi.new("double[]", n + _GUARD)   # zeroed
    if fill != 0.0 and n:
        a[0:n] = [fill] * n
    a[n:n + _GUARD] = _GUARD_FILL
    return a


_GUARD_FILL = [_CANARY] * _GUARD


def _written_past(a, n: int) -> int:
    """How many entries the routine used: n, or 1 + the last guard entry it wrote."""
    guard = ffi.unpack(a + n, _GUARD)
    if guard == _GUARD_FILL:
        return n
    return n + max(i for i, v in enumerate(guard) if v != _CANARY) + 1


# the FFI's own error: the out-of-line module's FFI has .error; the in-line cffi.FFI of a
# first process after a header change does not (there a missing symbol is AttributeError)
_FFI_ERROR = getattr(ffi, "error", AttributeError)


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
        except (AttributeError, KeyError, _FFI_ERROR) as exc:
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
        #: (NDIM, entries stpnt wrote) when the last stpnt wrote past NDIM, else None
        self.stpnt_overrun: Optional[Tuple[int, int]] = None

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
        if par is None:
            b.par[:] = 0.0
        else:
            self._load_par(b, par)
        u = _guarded(n)
        self._check(self.user.stpnt(n, float(t), u, b.ppar), "stpnt", n)
        self._note_overrun(u, n)
        return np.array(ffi.unpack(u, n), dtype=float), b.par.copy()

    def stpnt_values(self, t: float = 0.0, ndim: Optional[int] = None) -> tuple:
        """stpnt as plain lists (u, par of 36), without numpy: the start of a run that
        never needs an array (``abhv-auto run``) does not pay for importing it."""
        n = self._ndim(ndim)
        u = _guarded(n)
        par = ffi.new("double[]", NPARX)
        self._check(self.user.stpnt(n, float(t), u, par), "stpnt", n)
        self._note_overrun(u, n)
        return ffi.unpack(u, n), ffi.unpack(par, NPARX)

    def _note_overrun(self, u, n: int) -> None:
        used = _written_past(u, n)
        self.stpnt_overrun = (n, used) if used > n else None

    def ndim_mismatch(self, ndim: int, u, par, icp: Sequence[int] = (1,),
                      jac: int = 0, npar: int = 0) -> Optional[str]:
        """Why NDIM does not fit this file, or None: stpnt wrote past NDIM (seen by the
        last stpnt call), or func, probed once at (u, par), writes F, DFDU or DFDP past
        NDIM or leaves some F(i) unset.  Runs user code: call it where a crash is
        contained (the isolated child)."""
        name = self.source_path.name
        if self.stpnt_overrun is not None and self.stpnt_overrun[0] == ndim:
            used = self.stpnt_overrun[1]
            return (f"NDIM = {ndim} does not fit {name}: stpnt writes U({used}) beyond it "
                    f"(the file has at least {used} states)")
        n = int(ndim)
        uu = _guarded(n)
        for i, v in enumerate(list(u)[:n]):
            uu[i] = float(v)
        npar = max(NPARX, len(par), int(npar))   # the kernel's par arrays are this long
        pp = ffi.new("double[]", npar)
        for i, v in enumerate(par):
            pp[i] = float(v)
        picp = ffi.new("int[]", [int(i) for i in icp] or [1])
        for ijac in ((0,) if jac == 0 else (0, 2 if jac == 1 else 1)):
            f = _guarded(n, _CANARY)
            dfdu = _guarded(n * n)
            dfdp = _guarded(n * npar)
            if self._cfunc(n, uu, picp, pp, ijac, f, dfdu, dfdp) != 0:
                return None   # the kernel reports a failing func itself
            used = max(_written_past(f, n), _written_past(uu, n))
            if used > n:
                return (f"NDIM = {n} does not fit {name}: func writes F({used}) beyond it "
                        f"(the file has at least {used} equations)")
            for arr, size, what in ((dfdu, n * n, "DFDU"), (dfdp, n * npar, "DFDP")):
                if _written_past(arr, size) > size:
                    return (f"NDIM = {n} does not fit {name}: func (IJAC = {ijac}) writes "
                            f"{what} beyond its {size} entries, as for a larger NDIM")
            unset = [i + 1 for i in range(n) if f[i] == _CANARY]
            if unset:
                shown = ", ".join(f"F({i})" for i in unset[:4]) + (", ..." if len(unset) > 4 else "")
                return (f"NDIM = {n} does not fit {name}: func sets no value of {shown}"
                        + (f" (the file has {unset[0] - 1} equations?)"
                           if unset == list(range(unset[0], n + 1)) else ""))
        return None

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
