"""The package's one cffi FFI, declared from csrc/include/abk.h.

The declarations are read from abk.h (which includes auto_f2c.h) by a small
preprocessor pass, so the header stays the single source of the C interface.
Parsing C with pycparser costs a noticeable part of a short run's start-up, so the
parsed declarations are kept as cffi's out-of-line ABI module (a plain Python file
of type tables, loaded with nothing but _cffi_backend) in the cache, keyed by the
headers' content and the cffi version; the in-line FFI is the fallback when the
cache cannot be written.
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Dict, List, Union

from .errors import BuildError

try:   # the built-in SHA-256: 0.2 ms to import where hashlib loads OpenSSL (5 ms), every run
    from _sha256 import sha256 as _sha256
except ImportError:   # other Pythons (3.12+: _sha2)
    try:
        from _sha2 import sha256 as _sha256
    except ImportError:
        from hashlib import sha256 as _sha256

__all__ = ["ffi", "csrc_dir", "cache_dir", "sha", "atomic_write"]


def csrc_dir() -> Path:
    """The kernel sources: $ABHV_AUTO_CSRC, else <repo>/csrc."""
    env = os.environ.get("ABHV_AUTO_CSRC")
    return Path(env) if env else Path(__file__).resolve().parents[3] / "csrc"


def cache_dir() -> Path:
    """The build cache: $ABHV_AUTO_CACHE, else ~/.cache/abhv_auto."""
    env = os.environ.get("ABHV_AUTO_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "abhv_auto"


def sha(data: Union[bytes, str]) -> str:
    return _sha256(data.encode() if isinstance(data, str) else data).hexdigest()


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
    # prctl: the child of an isolated run asks to die with its parent (isolation.py), through
    # this FFI instead of ctypes (3 ms of imports in every run's child)
    return text + "\nextern user_function_list user;\nint prctl(int option, ...);\n"


def _inline_ffi(cdef: str):
    import cffi
    ffi_ = cffi.FFI()
    ffi_.cdef(cdef)
    return ffi_


def _load_module(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.ffi


def _make_ffi():
    """The FFI of csrc/include: the cached out-of-line module when there is one, else
    parsed now (and the module written for the next process)."""
    import _cffi_backend
    include = csrc_dir() / "include"
    headers = sorted(include.glob("*.h"))
    key = sha(json.dumps([_cffi_backend.__version__, 2]).encode()
              + b"".join(h.name.encode() + b"\0" + h.read_bytes() for h in headers))[:20]
    module = cache_dir() / "py" / f"_abk_ffi_{key}.py"
    if module.is_file():
        try:
            return _load_module(module)
        except Exception:  # noqa: BLE001 - a damaged cache entry: parse the headers again
            pass
    cdef = _cdef_source(include)
    ffi_ = _inline_ffi(cdef)
    try:
        from cffi.recompiler import make_py_source
        module.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=module.parent, prefix="." + module.stem, suffix=".py.tmp")
        os.close(fd)
        try:
            make_py_source(ffi_, module.stem, tmp)
            os.replace(tmp, module)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:
        pass  # a read-only cache: this process keeps the in-line FFI
    return ffi_


#: The package's FFI: abk.h + auto_f2c.h types + `extern user_function_list user`.
ffi = _make_ffi()
