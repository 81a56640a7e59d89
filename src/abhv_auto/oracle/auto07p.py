"""Run AUTO-style C user problems on the stock AUTO-07p (Debian package ``auto-07p``).

The stock AUTO-07p is this project's test oracle and benchmark opponent, never the engine
behind results.  This module compiles a user equations file against the prebuilt AUTO
objects (/usr/lib/auto-07p/lib), runs the executable on a constants file in a fresh
directory and hands back its b./s./d. files, its screen output and its timings.

The executable always exits 0, so failure is detected from its screen output and from a
missing or empty fort.7 (AUTO_FORMATS.md, sections 1, 2 and 7).
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Optional, Union

from ..engine.errors import AbhvAutoError
from ..engine.io import read_b

AUTO_LIB_DIR = Path("/usr/lib/auto-07p/lib")
AUTO_LIB = AUTO_LIB_DIR / "libauto_c.a"
AUTO_HEADER = Path("/usr/include/auto_f2c.h")

# -std=gnu17: with C23 the header's `static int func();` would mean func(void).
CC_FLAGS = ("-O2", "-fPIC", "-std=gnu17")
# -fopenmp: AUTO's objects call omp_get_wtime_; -lauto_c must follow the objects.
LINK_FLAGS = ("-O2", "-fPIC", "-std=legacy", "-fopenmp")

# Screen messages of a failed run (the exit status is 0 regardless).
FAILURE_MARKERS = ("not found", "Unknown AUTO constant", "Error in fort.2", "could not be found")

# user files in AUTO's Fortran interface (FUNC, STPNT, BCND, ICND, FOPT, PVLS)
FORTRAN_SUFFIXES = (".f90", ".f", ".f77", ".F90", ".F")

_TOTAL_TIME = re.compile(r"Total Time\s+([-+0-9.EeDd]+)")
# Constants keys that redirect AUTO's files (section 2): s='x' reads s.x, sv='x' writes b.x...
_S_KEY = re.compile(r"""(?<![A-Za-z0-9_])s\s*=\s*['"]([^'"]+)['"]""")
_SV_KEY = re.compile(r"""(?<![A-Za-z0-9_])sv\s*=\s*['"]([^'"]+)['"]""")
# dat='x': AUTO's executable reads the starting data x.dat from its working directory
_DAT_KEY = re.compile(r"""(?<![A-Za-z0-9_])dat\s*=\s*['"]([^'"]+)['"]""")

_install_failure: Optional[str] = None
_apt_updated = False


class Auto07pError(AbhvAutoError):
    """The stock AUTO-07p could not build or run a problem (message holds the cause)."""


@dataclasses.dataclass(frozen=True)
class AutoRun:
    """Outcome of one stock AUTO-07p run.

    ``b``, ``s``, ``d`` are the files b.NAME, s.NAME, d.NAME (``s``/``d`` are None when AUTO
    wrote none); ``elapsed`` is the wall time of the executable alone (no compilation),
    ``solver_seconds`` AUTO's own 'Total Time' (None if it printed none); ``rundir`` is the
    directory that holds the files.
    """

    name: str
    b: Path
    s: Optional[Path]
    d: Optional[Path]
    stdout: str
    stderr: str
    elapsed: float
    solver_seconds: Optional[float]
    rundir: Path

    def labelled_points(self) -> list[dict]:
        """Labelled points of this run's b. file (see :func:`labelled_points`)."""
        return labelled_points(self.b)


# ----------------------------------------------------------------------------- availability

def _missing() -> list[str]:
    missing = [str(p) for p in (AUTO_LIB, AUTO_HEADER) if not p.is_file()]
    missing += [tool for tool in ("gcc", "gfortran") if shutil.which(tool) is None]
    return missing


def available() -> bool:
    """True when the stock AUTO-07p library, its C header, gcc and gfortran are present."""
    return not _missing()


def unavailable_reason() -> Optional[str]:
    """Why the stock AUTO-07p cannot be used, or None when it can."""
    missing = _missing()
    if not missing:
        return None
    reason = "stock AUTO-07p unavailable: missing " + ", ".join(missing)
    if _install_failure:
        reason += f"; {_install_failure}"
    return reason


def _apt_get(args: list[str], quiet: bool) -> tuple[bool, str]:
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    try:
        proc = subprocess.run(["apt-get", *args], env=env, stdin=subprocess.DEVNULL,
                              capture_output=quiet, text=True, timeout=1800)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return False, f"apt-get {' '.join(args)}: {exc}"
    tail = "\n".join(((proc.stdout or "") + (proc.stderr or "")).strip().splitlines()[-5:])
    return proc.returncode == 0, f"apt-get {' '.join(args)} exited {proc.returncode}: {tail}"


def ensure_installed(quiet: bool = True) -> bool:
    """Install auto-07p and gfortran with apt-get when missing (root on Debian only).

    Never raises: returns availability; on failure the cause is in :func:`unavailable_reason`.
    """
    global _install_failure, _apt_updated
    if available():
        return True
    if not Path("/etc/debian_version").exists() or shutil.which("apt-get") is None:
        _install_failure = "not a Debian system with apt-get; install auto-07p and gfortran by hand"
        return False
    if os.geteuid() != 0:
        _install_failure = "not root; run: sudo apt-get install -y auto-07p gfortran"
        return False
    install = ["install", "-y", "--no-install-recommends", "auto-07p", "gfortran"]
    ok, msg = _apt_get(install, quiet)
    if not ok and not _apt_updated:
        # A fresh image often has no package lists: fetch them once and retry.
        _apt_updated = True
        updated, update_msg = _apt_get(["update"], quiet)
        ok, msg = _apt_get(install, quiet) if updated else (False, update_msg)
    _install_failure = None if ok else msg
    return available()


# ----------------------------------------------------------------------------- building

def cache_dir() -> Path:
    """Directory of cached executables: $ABHV_AUTO_CACHE (or ~/.cache/abhv_auto) / auto07p."""
    root = os.environ.get("ABHV_AUTO_CACHE") or Path.home() / ".cache" / "abhv_auto"
    return Path(root) / "auto07p"


def _build_key(source: bytes) -> str:
    """Hash of everything the executable depends on: source, recipe, stock AUTO's files."""
    h = hashlib.sha256(source)
    h.update(repr((CC_FLAGS, LINK_FLAGS)).encode())
    h.update(AUTO_HEADER.read_bytes())
    st = AUTO_LIB.stat()
    h.update(f"{st.st_size}:{st.st_mtime_ns}".encode())
    return h.hexdigest()[:20]


def _compile_step(cmd: list[str], cwd: Path, what: str, source: Path) -> None:
    proc = subprocess.run(cmd, cwd=cwd, stdin=subprocess.DEVNULL, capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise Auto07pError(f"{what} of {source} against the stock AUTO-07p failed "
                           f"(exit {proc.returncode}):\n{proc.stderr.strip()}")


def build_executable(equations_c: Union[Path, str]) -> Path:
    """Compile and link an AUTO-style C or Fortran user file against the stock AUTO-07p;
    return the exe.

    Cached by content hash in :func:`cache_dir`.  The file is compiled from a private copy,
    so ``#include "auto_f2c.h"`` always finds the stock header in /usr/include and never a
    header that happens to sit beside the source (the user file must be self-contained).
    """
    if not available():
        raise Auto07pError(unavailable_reason())
    source = Path(equations_c)
    try:
        text = source.read_bytes()
    except OSError as exc:
        raise Auto07pError(f"cannot read equations file {source}: {exc}") from exc
    stem = re.sub(r"[^A-Za-z0-9_.-]", "_", source.stem) or "user"
    target = cache_dir() / f"{stem}-{_build_key(text + source.suffix.encode())}.exe"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as tmp:
        tmpdir = Path(tmp)
        objects = sorted(str(p) for p in AUTO_LIB_DIR.glob("*.o"))
        if source.suffix in FORTRAN_SUFFIXES:
            # AUTO's own Fortran interface: FUNC, STPNT, ... link straight to its objects
            # (libauto_c.a would add the C-interface wrappers of the same names)
            suffix = ".f" if source.suffix.lower() == ".f77" else source.suffix  # fixed form
            (tmpdir / f"{stem}{suffix}").write_bytes(text)
            _compile_step(["gfortran", *LINK_FLAGS, "-c", f"{stem}{suffix}", "-o",
                           f"{stem}.o"], tmpdir, "compiling", source)
            _compile_step(["gfortran", *LINK_FLAGS, f"{stem}.o", "-o", "a.exe", *objects],
                          tmpdir, "linking", source)
        else:
            (tmpdir / f"{stem}.c").write_bytes(text)
            _compile_step(["gcc", *CC_FLAGS, "-c", f"{stem}.c", "-o", f"{stem}.o"],
                          tmpdir, "compiling", source)
            _compile_step(["gfortran", *LINK_FLAGS, f"{stem}.o", "-o", "a.exe", *objects,
                           f"-L{AUTO_LIB_DIR}", "-lauto_c"], tmpdir, "linking", source)
        os.replace(tmpdir / "a.exe", target)  # atomic: concurrent builders agree
    return target


# ----------------------------------------------------------------------------- running

def _constants_text(constants: Union[Path, str]) -> tuple[str, str, str]:
    """(text, default run name, origin) of a constants argument: a c. file path, or text."""
    if isinstance(constants, str) and "\n" in constants:
        return constants, "auto", "constants given as text"
    path = Path(constants)
    try:
        text = path.read_text()
    except OSError as exc:
        raise Auto07pError(f"cannot read constants file {path}: {exc}") from exc
    name = path.name[2:] if path.name.startswith("c.") and len(path.name) > 2 else path.name
    return text, name, f"constants {path}"


def _parse_solver_seconds(stdout: str) -> Optional[float]:
    match = _TOTAL_TIME.search(stdout)
    if match is None:
        return None
    try:
        return float(match.group(1).replace("D", "E").replace("d", "e"))
    except ValueError:
        return None


def _nonempty(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 0


def run(constants: Union[Path, str], equations_c: Union[Path, str], *,
        restart: Union[Path, str, None] = None, workdir: Union[Path, str, None] = None,
        name: Optional[str] = None, timeout: float = 120.0) -> AutoRun:
    """Run one constants file on the stock AUTO-07p with the given C user file.

    ``constants``: path of a c. file, or the constants text (a str containing a newline).
    ``restart``: an s. file used as the restart solution (copied to fort.3), or None.
    The run happens in a fresh temporary directory; its fort.7/8/9 become b./s./d.NAME
    (NAME defaults to the c.NAME file's suffix, 'auto' for text).  With ``workdir`` the
    files are moved there and the temporary directory removed; otherwise they stay in the
    temporary directory (``AutoRun.rundir``), which the caller owns.

    Raises :class:`Auto07pError` when building fails, the run times out or crashes, AUTO
    reports an error on screen, or it writes no bifurcation diagram.
    """
    exe = build_executable(equations_c)
    text, default_name, origin = _constants_text(constants)
    name = name or default_name
    data_file = _dat_file(text, constants, equations_c)
    rundir = Path(tempfile.mkdtemp(prefix=f"auto07p-{re.sub(r'[^A-Za-z0-9_.-]', '_', name)}-"))
    try:
        where = f"stock AUTO-07p run '{name}' ({origin}"
        where += f", restart {restart})" if restart is not None else ")"
        if data_file is not None:
            shutil.copyfile(data_file, rundir / data_file.name)
        result = _run_in(rundir, exe, text, name, where, restart, timeout)
        if workdir is None:
            return result
        out = Path(workdir)
        out.mkdir(parents=True, exist_ok=True)
        moved = {}
        for key in ("b", "s", "d"):
            src = getattr(result, key)
            moved[key] = None if src is None else Path(shutil.move(str(src), out / src.name))
        shutil.rmtree(rundir, ignore_errors=True)
        return dataclasses.replace(result, rundir=out, **moved)
    except BaseException:
        shutil.rmtree(rundir, ignore_errors=True)
        raise


def _dat_file(text: str, constants, equations_c) -> Optional[Path]:
    """The NAME.dat a constants text names with dat='NAME', looked for beside the
    constants file, then beside the equations file; None without dat=."""
    m = _DAT_KEY.search(text)
    if m is None:
        return None
    places = []
    if not (isinstance(constants, str) and "\n" in constants):
        places.append(Path(constants).resolve().parent)
    places.append(Path(equations_c).resolve().parent)
    for d in places:
        f = d / f"{m.group(1)}.dat"
        if f.is_file():
            return f
    raise Auto07pError(f"dat='{m.group(1)}': no {m.group(1)}.dat in "
                       + ", ".join(str(d) for d in places))


def _run_in(rundir: Path, exe: Path, text: str, name: str, where: str,
            restart: Union[Path, str, None], timeout: float) -> AutoRun:
    (rundir / "fort.2").write_text(text)
    if restart is not None:
        restart = Path(restart)
        if not restart.is_file():
            raise Auto07pError(f"{where}: restart file {restart} does not exist")
        shutil.copyfile(restart, rundir / "fort.3")
        s_key = _S_KEY.search(text)
        if s_key and s_key.group(1) != "/":  # constants say s='x': AUTO reads s.x instead
            shutil.copyfile(restart, rundir / f"s.{s_key.group(1)}")
    start = time.perf_counter()
    try:
        proc = subprocess.run([str(exe)], cwd=rundir, stdin=subprocess.DEVNULL,
                              capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise Auto07pError(f"{where} timed out after {timeout:g} s") from exc
    elapsed = time.perf_counter() - start
    stdout, stderr = proc.stdout, proc.stderr
    if proc.returncode != 0:
        raise Auto07pError(f"{where} crashed with exit status {proc.returncode}:\n"
                           f"{stdout.strip()}\n{stderr.strip()}")
    for marker in FAILURE_MARKERS:
        if marker in stdout:
            raise Auto07pError(f"{where} failed: {stdout.strip()}")
    sv_key = _SV_KEY.search(text)
    outputs = {}
    for key, unit in (("b", 7), ("s", 8), ("d", 9)):
        src = rundir / (f"{key}.{sv_key.group(1)}" if sv_key else f"fort.{unit}")
        dst = rundir / f"{key}.{name}"
        if _nonempty(src):
            outputs[key] = src if src == dst else src.replace(dst)
        else:
            outputs[key] = None
    if outputs["b"] is None:
        raise Auto07pError(f"{where} wrote no bifurcation diagram (fort.7 missing or empty); "
                           f"screen output:\n{stdout.strip()}\n{stderr.strip()}")
    return AutoRun(name=name, stdout=stdout, stderr=stderr, elapsed=elapsed,
                   solver_seconds=_parse_solver_seconds(stdout), rundir=rundir, **outputs)


# ----------------------------------------------------------------------------- results

def labelled_points(b_path: Union[Path, str]) -> list[dict]:
    """Every labelled row of a b. file, in file order, as a dict.

    Keys: 'br' (signed BR as in the file, negative for periodic orbits), 'pt' (signed PT,
    negative = stable), 'ty' (numeric ITP code), 'type_name' ('LP', 'HB', 'UZ', ...), 'lab',
    'branch' (0-based index of the b. file section), and one float per column title
    ('PAR(1)', 'L2-NORM', 'U(1)', 'MAX U(1)', 'PERIOD', ...).
    """
    points = []
    for index, branch in enumerate(read_b(b_path)):
        for row, type_name, lab in branch.labels():
            point = {"br": branch.br, "pt": int(branch.pt[row]), "ty": int(branch.ty[row]),
                     "type_name": type_name, "lab": lab, "branch": index}
            point.update(zip(branch.columns, (float(v) for v in branch.data[row])))
            points.append(point)
    return points


# ----------------------------------------------------------------------------- scripts

AUTO_DIR = AUTO_LIB_DIR.parent
AUTO_DRIVER = AUTO_DIR / "python" / "auto" / "interactiveBindings.py"


def script_available() -> bool:
    """True when the stock AUTO-07p's own Python driver can run scripts here."""
    return available() and AUTO_DRIVER.is_file()


def run_script(script: Union[Path, str], workdir: Union[Path, str],
               timeout: float = 600.0) -> subprocess.CompletedProcess:
    """Run an AUTO script (e.g. ab.auto) with the stock AUTO-07p's own Python driver in
    ``workdir`` (which holds the script's equations and constants files), single-threaded
    like every oracle run.  Auto07pError when the driver fails or reports an error."""
    if not script_available():
        raise Auto07pError(unavailable_reason() or f"{AUTO_DRIVER} not found")
    env = dict(os.environ, AUTO_DIR=str(AUTO_DIR), OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    try:
        proc = subprocess.run(["python3", str(AUTO_DRIVER), str(script)], cwd=workdir,
                              env=env, stdin=subprocess.DEVNULL, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise Auto07pError(f"stock AUTO-07p script {script} timed out after {timeout:g} s") from exc
    if proc.returncode != 0 or "Traceback" in proc.stderr or "Error" in proc.stderr:
        raise Auto07pError(f"stock AUTO-07p script {script} failed (exit {proc.returncode}):\n"
                           f"{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    return proc
