"""Labelled points of the bundled kernel against the stock AUTO-07p, job by job.

A *job* is one AUTO run: a constants file, an AUTO-style C equations file and, for a
restart, the job whose s. file it restarts from.  Each engine restarts from its OWN
previous s. file, so a chain (case1a -> case2a -> case2po) is run twice, once per engine.

Both b. files are read and their labelled points compared:

* the sequence of special points, by type: BP, LP, HB, UZ, LPC (fold of cycles, TY 5),
  BPC (branch point of cycles, TY 6), PD, TR (and any other type except the bookkeeping
  labels RG, EP and MX, which depend on step counts, not on the solution);
* at each matched pair, every numeric column of the b. row (the parameters, L2-NORM, the
  states U(i)) and, for algebraic solutions, the s. record's state U(1..NDIM) and
  parameters PAR(1..NPAR) (without PAR(11) except at an HB: elsewhere it is only the
  running Hopf-period estimate, not a property of the solution);
* for periodic orbits, instead of the b. file's MAX U(i) (a maximum over the grid points
  of each engine's own adapted mesh), the maximum and minimum of every component over the
  orbit, from the s. record's collocation polynomials (see :func:`orbit_extremes`),
  each compared relative to the orbit's extent in that component (:func:`extreme_scales`).

Two values a, b agree when |a - b| <= rtol * max(|a|, |b|, VALUE_FLOOR), VALUE_FLOOR = 1e-2:
a relative tolerance, which turns into an absolute floor of rtol * 1e-2 (5e-9 at the default
rtol 5e-7, half the Newton tolerance EPSU of the cases) for values near 0, such as gamma at
a UZ on gamma = 0 (1e-10 from AUTO) or Q on an equilibrium (1e-27).  The default is below
1e-6 so that the mutation check (:func:`mutation_escapes`: every point of ours removed or
moved by 1e-6 must fail some check) cannot pass by the rounding of a tolerance edge.

The sequences are aligned by dynamic programming (same type required; a pair that agrees
scores more than one that does not), so an extra point on one side shows up as 'only ours'
or 'only AUTO' instead of shifting every later pair.  Differences the project knows about
(AUTO's missed Hopf points, its spurious BP of cycles) are listed with a reason in
data/known_differences.json; each listed difference must be seen exactly (same kind,
type, count and place), so a listed difference that vanished, or a new one, fails.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple, Union

from . import auto07p
from ..engine.constants import fortran_mod, ty_name
from ..engine.errors import AbhvAutoError

# 5e-7: below the mutation size, so a point moved by 1e-6 either way leaves the tolerance
# (see mutation_escapes); the matched points of the 59 jobs agree to 3.3e-7 or better.
DEFAULT_RTOL = 5e-7
VALUE_FLOOR = 1e-2
# How far mutation_escapes moves each of our labelled points (relative, with VALUE_FLOOR).
MUTATION = 1e-6
ENGINES = ("ours", "auto")
ENGINE_TITLES = {"ours": "ours", "auto": "AUTO", "golden": "golden"}
# bookkeeping labels: where a run stops or prints depends on step counts, not on the solution
EXCLUDED_CODES = {4: "RG", 9: "EP", -9: "MX"}
CYCLE_NAMES = {5: "LPC", 6: "BPC"}
KNOWN_DIFFERENCES = Path(__file__).resolve().parent / "data" / "known_differences.json"
KINDS = ("only_ours", "only_auto", "value")
_TOTAL_TIME = re.compile(r"Total Time\s+([-+0-9.Ee]+)")
# The stock AUTO runs single-threaded (OMP_NUM_THREADS=1): its OpenMP threads spin while
# waiting, and on a busy 2-core machine that made c.case2po take 6-28 s instead of 0.5 s;
# one thread is also the like-for-like setting against our single-threaded kernel.
AUTO_THREADS = "1"


class CompareError(AbhvAutoError):
    """A comparison could not be made (unreadable file, missing input); names the cause."""


class SkipJob(CompareError):
    """A job that cannot be run here for a stated reason (not a failure)."""


# ============================================================================ jobs

def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def golden_examples_dir(root: Optional[Path] = None) -> Path:
    """AUTO-07p's own runs of the examples (tests/data/auto07p: c./b./s./d./out. files)."""
    return (Path(root) if root else repo_root()) / "tests" / "data" / "auto07p"


@dataclass(frozen=True)
class Job:
    """One AUTO run to compare.

    ``equations``: an AUTO-style C file, or None for the generated ABHV model (the same
    file for both engines, written by codegen.write_model_c); ``eba_step2``: the equations
    are the schedule model of Case 4 step 2, asked from eba.py at run time.
    ``restart``: the job whose s. file (of the same engine) this run restarts from.
    ``golden``: AUTO's own b. file of this run (examples, tests/data/auto07p), checked too.
    """

    name: str
    constants: Path
    equations: Optional[Path] = None
    restart: Optional[str] = None
    golden: Optional[Path] = None
    eba_step2: bool = False
    group: str = "case"

    @property
    def equations_label(self) -> str:
        if self.eba_step2:
            return "Case 4 step-2 schedule model (eba.py)"
        return "generated ABHV model" if self.equations is None else str(self.equations)


# (name, restart-from) of the shipped constants files, in dependency order
_CASE_RUNS = [("case1a", None), ("case1b", None), ("case3a", "case1a"), ("case3b", "case1a"),
              ("case3s", None), ("case3c", "case3s"), ("case3d", "case3s"),
              ("case2a", "case1a"), ("case2b", "case1a"), ("case2po", "case2a"),
              ("case4a", None), ("case4b", None),
              # Case 5: two-parameter loci (ISW = 2)
              ("case5a", "case1a"), ("case5b", "case1a"), ("case5c", "case2a"), ("case5d", "case2a"),
              ("case5s", "case1a"), ("case5e", "case5s"), ("case5f", "case5s"), ("case5g", "case5s"),
              ("case5h", "case5s")]
_CASE4_STEP2 = ["case4s2a", "case4s2b"]
# (name, example directory, user file, restart-from)
_EXAMPLE_RUNS = [("ab.1", "ab", "ab.c", None), ("ab.2", "ab", "ab.c", "ab.1"),
                 ("ab.3", "ab", "ab.c", "ab.1"), ("ab.4", "ab", "ab.c", "ab.1"),
                 ("lor.1", "lor", "lor.c", None), ("lor.2", "lor", "lor.c", "lor.1"),
                 ("pf", "pf", "pf.c", None), ("ab8.1", "ab8", "ab8.c", None)]


# (name, user file, restart-from) of runs whose constants live in examples/ beside their
# user files: AUTO's own name 'PERIOD', a dat= start, Fortran user files (issue 10)
_LOCAL_RUNS = [("osc.1", "osc.c", None), ("osc.2", "osc.c", None),
               ("abf.1", "ab.f90", None),
               # the guide's example: equilibria to the Hopf point, the orbits born there
               ("brusselator.1", "brusselator.c", None),
               ("brusselator.2", "brusselator.c", "brusselator.1")]

# (name, user file, restart-from): the kernel's own test problems, user files and constants
# files (c.NAME) both in examples/.  bp2: MXBF at a transcritical and a pitchfork in a row
# (and the pitchfork again on a switched branch); pf2: two pitchforks of a symmetric system
# and a secondary one on a switched branch; bpc.*: equilibria to a Hopf point, the
# cycles from it to a BP of cycles, and branch switching there (ISW = -1); bpsym.*: a BP
# curve of a symmetric problem in two parameters (ISW = 2, with its fold LP); bpgen.*: a BP
# curve of a generic problem in three parameters (ISW = 3), and in two with b != 0 (ISW = 2).
_KERNEL_RUNS = [("bp2", "bp2.c", None), ("pf2", "pf2.c", None), ("bpc.1", "bpc.c", None),
                # bp2.stop: bp2 with STOP = ['UZ1'] and UZR p = +-0.5: AUTO counts STOP per
                # branch, so each branch (and each direction of the switched one) stops at
                # its own first UZ (issue 22, class 5)
                ("bp2.stop", "bp2.c", None),
                ("bpc.2", "bpc.c", "bpc.1"), ("bpc.3", "bpc.c", "bpc.2"),
                # bpc.4/5: the curve of that BP of cycles in (p, q) (ISW = 2, symmetric),
                # starting data then the curve; closed form p = q, T = 2 pi
                ("bpc.4", "bpc.c", "bpc.2"), ("bpc.5", "bpc.c", "bpc.4"),
                # bpcg.*: bpc with the symmetry broken by PAR(3); the same BP of cycles is
                # then generic, its curve in (p, q, PAR(3)) (ISW = 3): p = q, PAR(3) = 0
                ("bpcg.1", "bpcg.c", None), ("bpcg.2", "bpcg.c", "bpcg.1"),
                ("bpcg.3", "bpcg.c", "bpcg.2"), ("bpcg.4", "bpcg.c", "bpcg.3"),
                ("bpsym.1", "bpsym.c", None), ("bpsym.2", "bpsym.c", "bpsym.1"),
                ("bpgen.1", "bpgen.c", None), ("bpgen.2", "bpgen.c", "bpgen.1"),
                ("bpgen.3", "bpgen.c", "bpgen.1"),
                # cyl.*: cycles from a Hopf point with an LPC, a PD and a TR (closed-form loci,
                # examples/cyl.c); each locus in AUTO-07p's two runs: the starting data
                # (ISW = -2 in the files), then the curve from its EP
                ("cyl.1", "cyl.c", None), ("cyl.2", "cyl.c", "cyl.1"),
                ("cyl.3", "cyl.c", "cyl.2"), ("cyl.4", "cyl.c", "cyl.3"),
                ("cyl.5", "cyl.c", "cyl.2"), ("cyl.6", "cyl.c", "cyl.5"),
                ("cyl.7", "cyl.c", "cyl.2"), ("cyl.8", "cyl.c", "cyl.7"),
                # cyl.9: an ordinary run (ISW = 1) from a point of the PD curve (its records
                # have 2 NDIM components): the state part, cycles p1 = rho^2 - rho to the LPC
                # at p1 = -1/4 (issue 22, class 8)
                ("cyl.9", "cyl.c", "cyl.6"),
                # ros.*: the Rossler system, its first period doubling and the PD curve in
                # (a, c): non-circular cycles, no closed form
                ("ros.1", "ros.c", None), ("ros.2", "ros.c", "ros.1"),
                ("ros.3", "ros.c", "ros.2"), ("ros.4", "ros.c", "ros.3"),
                # bpcw.*: a pitchfork of non-circular cycles and its curve (no closed form)
                ("bpcw.1", "bpcw.c", None), ("bpcw.2", "bpcw.c", "bpcw.1"),
                ("bpcw.3", "bpcw.c", "bpcw.2"), ("bpcw.4", "bpcw.c", "bpcw.3"),
                # pdreal.*: cycles from a Hopf point to a PD where a complex pair of
                # multipliers turns real (p1 = k^2) and leaves through -1 at p1 = k^2 + q^2
                # = 0.2525, within one step (issue 22, class 2; examples/pdreal.c)
                ("pdreal.1", "pdreal.c", None), ("pdreal.2", "pdreal.c", "pdreal.1"),
                # trreal.*: its counterpart, a real pair that turns complex (p1 = 0.25) and
                # leaves the circle (TR at p1 = 0.255).  At c.trreal.2's DSMAX the stock
                # AUTO misses that TR as we did (no job); trreal.3 is the refined run
                # (DSMAX 0.002), where AUTO finds it at 0.255 too
                ("trreal.1", "trreal.c", None), ("trreal.3", "trreal.c", "trreal.1"),
                # fold0: equilibria of x' = p - x^2 (fold at p = 0) with NTST = 0 and NCOL = 0,
                # which AUTO ignores for IPS = 1 (issue 22, class 7)
                ("fold0", "fold0.c", None),
                # fold0.2: its fold curve p1 = -p2^2/4 (ISW = 2).  (c.fold0.3, an ordinary
                # run from a point of it, is no job: at a fold the new tangent's sign is
                # roundoff, AUTO went up where we went down; tests/test_ips12_classes.py)
                ("fold0.2", "fold0.c", "fold0"),
                # fold0.4: the fold curve again, with a UZSTOP at the start's p2 = 0: not
                # the start's own zero, the curve runs to the UZSTOP p2 = -1.5 (class 4)
                ("fold0.4", "fold0.c", "fold0")]


def jobs(root: Optional[Path] = None, examples: Optional[Path] = None,
         user_files: Optional[Path] = None) -> List["Job"]:
    """Every comparison job: the shipped constants files present in constants/, then the
    examples.  ``user_files`` is where the examples' user files live (default <repo>/examples);
    ``examples`` holds AUTO's golden runs with the c. files AUTO ran (default tests/data/auto07p)."""
    root = Path(root) if root else repo_root()
    examples = Path(examples) if examples else golden_examples_dir(root)
    user_files = Path(user_files) if user_files else root / "examples"
    out = []
    for name, restart in _CASE_RUNS:
        path = root / "constants" / f"c.{name}"
        if path.exists() or not name.startswith("case4"):
            out.append(Job(name, path, restart=restart))
    for name in _CASE4_STEP2:
        path = root / "constants" / f"c.{name}"
        if path.exists():
            out.append(Job(name, path, eba_step2=True))
    for name, folder, c_file, restart in _EXAMPLE_RUNS:
        out.append(Job(name, examples / folder / f"c.{name}", equations=user_files / c_file,
                       restart=restart, golden=examples / folder / f"b.{name}", group="example"))
    for name, user_file, restart in _LOCAL_RUNS:
        out.append(Job(name, user_files / f"c.{name}", equations=user_files / user_file,
                       restart=restart, group="example"))
    for name, c_file, restart in _KERNEL_RUNS:
        out.append(Job(name, user_files / f"c.{name}", equations=user_files / c_file,
                       restart=restart, group="kernel"))
    return out


def unregistered_constants(root: Optional[Path] = None) -> List[Path]:
    """Constants files in constants/ that no job covers (a coverage failure)."""
    root = Path(root) if root else repo_root()
    known = {f"c.{n}" for n, _ in _CASE_RUNS} | {f"c.{n}" for n in _CASE4_STEP2}
    return sorted(p for p in (root / "constants").glob("c.*") if p.name not in known)


def job_by_name(name: str, job_list: Optional[Sequence[Job]] = None) -> Job:
    for j in job_list if job_list is not None else jobs():
        if j.name == name:
            return j
    raise CompareError(f"no comparison job named {name!r}")


# ============================================================================ running

@dataclass
class EngineRun:
    """The files and timings of one engine's run of a job."""

    engine: str
    job: str
    b: Path
    s: Optional[Path]
    solver_seconds: Optional[float] = None
    wall_seconds: Optional[float] = None
    note: str = ""


_OURS_REASON: Optional[str] = None  # '' once the kernel built; else the reason


def ours_unavailable_reason() -> Optional[str]:
    """None when the bundled kernel builds and loads, else why not ('bundled kernel not
    built yet: ...').  Builds (or fetches from the cache) the generated model library."""
    global _OURS_REASON
    if _OURS_REASON is None:
        try:
            from ..vehicle.equations import load_equations
            from ..engine import runner# noqa: F401  (the runner must import too)
            load_equations(ndim=4)
            _OURS_REASON = ""
        except Exception as exc:  # noqa: BLE001 -- any failure means 'not usable yet'
            first = str(exc).strip().splitlines()
            _OURS_REASON = "bundled kernel not built yet: " + (
                first[0] if first else type(exc).__name__)
            for line in first[1:]:
                if "error" in line or "undefined reference" in line:
                    _OURS_REASON += " | " + line.strip()
                    break
    return _OURS_REASON or None


def _eba_step2_equations(workdir: Path) -> Path:
    """The Case 4 step-2 equations file (the schedule model) from eba.step2_equations_c,
    which builds the schedule from step 1 (c.case4a/b) run on the bundled kernel; SkipJob
    when eba.py or the kernel cannot provide it."""
    try:
        from ..study import eba
    except ImportError as exc:
        raise SkipJob(f"eba.py not importable ({exc}); Case 4 step 2 skipped") from exc
    provider = getattr(eba, "step2_equations_c", None)
    if provider is None:
        raise SkipJob("eba.py exposes no step2_equations_c(outdir) -> Path for the step-2 "
                      "schedule model; Case 4 step 2 skipped")
    reason = ours_unavailable_reason()
    if reason:
        raise SkipJob(f"the step-2 schedule comes from step 1 on the bundled kernel: {reason}")
    try:
        return Path(provider(workdir))
    except Exception as exc:  # noqa: BLE001 -- any failure of the provider fails the job
        raise CompareError(f"eba.step2_equations_c({workdir}) failed: {exc}") from exc


class Session:
    """Runs jobs per engine in ``workdir/<engine>/`` and remembers them, so a restart
    chain is run once per engine and each engine restarts from its own s. file."""

    def __init__(self, workdir: Path, job_list: Optional[Sequence[Job]] = None,
                 timeout: float = 600.0):
        self.workdir = Path(workdir)
        self.jobs = {j.name: j for j in (job_list if job_list is not None else jobs())}
        self.timeout = timeout
        self.runs: Dict[Tuple[str, str], EngineRun] = {}
        self._model_c: Optional[Path] = None
        self._step2_c: Optional[Path] = None

    def equations_for(self, job: Job) -> Path:
        if job.eba_step2:
            if self._step2_c is None:
                self._step2_c = _eba_step2_equations(self.workdir / "eba")
            return self._step2_c
        if job.equations is not None:
            if not job.equations.is_file():
                raise CompareError(f"job {job.name}: equations file {job.equations} not found")
            return job.equations
        if self._model_c is None:
            from ..vehicle.codegen import write_model_c
            self.workdir.mkdir(parents=True, exist_ok=True)
            self._model_c = self.workdir / "abhv.c"
            write_model_c(self._model_c)
        return self._model_c

    def run(self, engine: str, job: Job) -> EngineRun:
        key = (engine, job.name)
        if key not in self.runs:
            self.runs[key] = self._run(engine, job)
        return self.runs[key]

    def _run(self, engine: str, job: Job) -> EngineRun:
        if not job.constants.is_file():
            raise CompareError(f"job {job.name}: constants file {job.constants} not found")
        if engine == "golden":
            return golden_run(job)
        restart = None
        if job.restart:
            prev = self.run(engine, self.jobs[job.restart])
            if prev.s is None:
                raise CompareError(f"job {job.name}: {ENGINE_TITLES[engine]} run "
                                   f"{job.restart} wrote no s. file to restart from")
            restart = prev.s
        equations = self.equations_for(job)
        outdir = self.workdir / engine
        outdir.mkdir(parents=True, exist_ok=True)
        if engine == "auto":
            r = run_auto(job.constants, equations, restart=restart, workdir=outdir,
                         name=job.name, timeout=self.timeout)
            return EngineRun("auto", job.name, r.b, r.s, r.solver_seconds, r.elapsed)
        if engine == "ours":
            return run_ours(job, equations, restart, outdir)
        raise CompareError(f"unknown engine {engine!r}")


@contextlib.contextmanager
def _environ(**values: Optional[str]):
    """Set (or, with None, remove) environment variables for the child processes started
    inside the block."""
    saved = {k: os.environ.get(k) for k in values}
    try:
        for k, v in values.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_auto(constants, equations, *, threads: Optional[str] = AUTO_THREADS,
             **kwargs) -> "auto07p.AutoRun":
    """auto07p.run with OMP_NUM_THREADS = ``threads`` (None: AUTO's OpenMP default)."""
    with _environ(OMP_NUM_THREADS=threads):
        return auto07p.run(constants, equations, **kwargs)


def ours_process(constants: Path, equations: Path, restart: Optional[Path], outdir: Path,
                 timeout: float = 600.0) -> Tuple[float, float, str]:
    """Run a fresh `python -m abhv_auto run CONSTANTS -e EQUATIONS [-s RESTART] -o OUTDIR`:
    (kernel solve seconds as printed in 'Total Time', wall seconds, stderr).

    A separate process, so that a crash of the kernel fails one job with a readable message
    instead of ending the whole comparison.  CompareError on any failure, naming the run.
    """
    cmd = [sys.executable, "-m", "abhv_auto", "run", str(constants), "-e", str(equations),
           "-o", str(outdir)] + (["-s", str(restart)] if restart is not None else [])
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                              timeout=timeout, env=dict(os.environ, MPLBACKEND="Agg"))
    except subprocess.TimeoutExpired as exc:
        raise CompareError(f"`{' '.join(cmd)}` timed out after {timeout:g} s") from exc
    wall = time.perf_counter() - start
    match = _TOTAL_TIME.search(proc.stdout)
    if proc.returncode != 0 or match is None:
        how = (f"was killed by signal {-proc.returncode}" if proc.returncode < 0
               else f"exited {proc.returncode}")
        tail = "\n".join((proc.stderr.strip() or proc.stdout.strip()).splitlines()[-6:])
        raise CompareError(f"the bundled kernel run `{' '.join(cmd)}` {how}:\n{tail}")
    return float(match.group(1)), wall, proc.stderr.strip()


def run_ours(job: Job, equations: Path, restart: Optional[Path], outdir: Path) -> EngineRun:
    """One run of the bundled kernel (a fresh process); SkipJob while it cannot be built."""
    reason = ours_unavailable_reason()
    if reason:
        raise SkipJob(reason)
    solver, wall, stderr = ours_process(job.constants, equations, restart, outdir)
    b, s = outdir / f"b.{job.name}", outdir / f"s.{job.name}"
    if not b.is_file():
        raise CompareError(f"job {job.name}: the bundled kernel wrote no {b}")
    return EngineRun("ours", job.name, b, s if s.is_file() else None, solver, wall,
                     note=stderr.replace("abhv-auto: ", ""))


def golden_run(job: Job) -> EngineRun:
    """AUTO's own files of an example, as shipped in tests/data/auto07p."""
    if job.golden is None or not job.golden.is_file():
        raise CompareError(f"job {job.name} has no golden b. file")
    s = job.golden.with_name("s." + job.golden.name[2:])
    return EngineRun("golden", job.name, job.golden, s if s.is_file() else None)


# ============================================================================ points

@dataclass
class LabelledPoint:
    """One compared special point of a b. file (with its s. record's values)."""

    code: int               # ITP base: 1 BP, 2 LP, 3 HB, -4 UZ, 5 LPC, 6 BPC, 7 PD, 8 TR
    type: str
    lab: int
    br: int
    pt: int
    section: int
    values: Dict[str, float]
    key_column: str         # the first b. column: the principal continuation parameter

    @property
    def stable(self) -> bool:
        return self.pt < 0

    def where(self) -> str:
        return f"{self.type} LAB {self.lab} (BR {self.br}, PT {abs(self.pt)})"


def type_code(ty: int) -> int:
    """The compared type of a TY code: its base (22, LP on a fold curve, is LP), except for
    codes with a name of their own (-21 BT, -32 GH, ...)."""
    base = fortran_mod(int(ty), 10)
    return base if ty_name(int(ty)) == ty_name(base) else int(ty)


def type_label(code: int) -> str:
    return CYCLE_NAMES.get(code) or ty_name(code) or str(code)


def load_points(b_path: Path, s_path: Optional[Path] = None) -> List[LabelledPoint]:
    """The compared labelled points of a b. file, in file order (RG, EP, MX left out)."""
    from ..engine.io import read_s
    try:
        rows = auto07p.labelled_points(b_path)
    except Exception as exc:  # noqa: BLE001 -- every reader error names the file
        raise CompareError(f"cannot read b. file {b_path}: {exc}") from exc
    records = {}
    if s_path is not None:
        try:
            records = {int(r.lab): r for r in read_s(s_path)}
        except Exception as exc:  # noqa: BLE001
            raise CompareError(f"cannot read s. file {s_path}: {exc}") from exc
    meta = ("br", "pt", "ty", "type_name", "lab", "branch")
    points = []
    for row in rows:
        code = type_code(row["ty"])
        if code in EXCLUDED_CODES:
            continue
        columns = [k for k in row if k not in meta]
        values = {k: float(row[k]) for k in columns}
        rec = records.get(int(row["lab"]))
        if s_path is not None and rec is None:
            raise CompareError(f"b. file {b_path} has LAB {row['lab']} ({row['type_name']}) "
                               f"but s. file {s_path} has no record with that label")
        if rec is not None and len(rec.t) == 1:  # algebraic: the whole state and PAR
            # ISW = 2 loci store an extended state (u, null vector, ...); only the user's
            # NDIMU states are unique: a null vector's scale, sign and basis are each
            # engine's own normalisation
            nu = len(rec.u[0])
            if getattr(rec, "ndimu", 0) and 0 < int(rec.ndimu) < nu:
                nu = int(rec.ndimu)
            for i, v in enumerate(rec.u[0][:nu]):
                values[f"s:U({i + 1})"] = float(v)
            for i, v in enumerate(rec.par):
                if i != 10 or code == 3:
                    values[f"s:PAR({i + 1})"] = float(v)
        elif rec is not None:  # an orbit: mesh-free extremes instead of the mesh maxima
            for name in [c for c in values if c.startswith(("MAX ", "MIN "))]:
                del values[name]
            hi, lo = orbit_extremes(rec.t, rec.u, int(rec.ncol))
            nu = len(hi)
            # LPC / PD / TR curves (ISW = 2) store (u, v) or (u, vr, vi): v's scale, sign
            # (and, for TR, complex phase) are each engine's normalisation, u is the orbit
            if getattr(rec, "ndimu", 0) and 0 < int(rec.ndimu) < nu:
                nu = int(rec.ndimu)
            for i in range(nu):
                values[f"s:max U({i + 1})"] = float(hi[i])
                values[f"s:min U({i + 1})"] = float(lo[i])
        points.append(LabelledPoint(code, type_label(code), int(row["lab"]), int(row["br"]),
                                    int(row["pt"]), int(row["branch"]), values,
                                    columns[0] if columns else ""))
    return points


ORBIT_SAMPLES = 1024  # per mesh interval: the sampled maximum is then exact to ~1e-7


def orbit_extremes(t, u, ncol: int) -> Tuple["np.ndarray", "np.ndarray"]:
    """Max and min of each component of a periodic solution over the whole orbit, from its
    collocation polynomials (degree NCOL on each mesh interval, through the NCOL + 1
    equally spaced points an s. record stores per interval), sampled finely.

    The b. file's MAX U(i) is the maximum over the stored grid points only, so it moves
    with the adapted mesh, which each engine adapts along its own steps (on the Case 2
    fold of cycles: 2.3e-3 in MAX Q between two orbits whose PERIOD agrees to 7e-9);
    these extremes are properties of the orbit and can be compared.
    """
    import numpy as np
    t = np.asarray(t, float)
    u = np.asarray(u, float).reshape(len(t), -1)
    ntst = (len(t) - 1) // ncol
    if ncol < 1 or ntst * ncol + 1 != len(t):
        raise CompareError(f"s. record with {len(t)} points does not fit NCOL = {ncol}")
    nodes = np.arange(ncol + 1) / ncol
    x = np.linspace(0.0, 1.0, ORBIT_SAMPLES)
    # Lagrange basis on the interval's equally spaced nodes, evaluated at the samples
    basis = np.ones((len(x), ncol + 1))
    for k in range(ncol + 1):
        for m in range(ncol + 1):
            if m != k:
                basis[:, k] *= (x - nodes[m]) / (nodes[k] - nodes[m])
    index = np.arange(ntst)[:, None] * ncol + np.arange(ncol + 1)[None, :]
    samples = np.einsum("sk,jkd->jsd", basis, u[index])
    return samples.max(axis=(0, 1)), samples.min(axis=(0, 1))


def deviation(a: float, b: float, scale: float = 0.0) -> float:
    """|a - b| / max(|a|, |b|, VALUE_FLOOR, scale); inf when exactly one is NaN."""
    if math.isnan(a) or math.isnan(b):
        return 0.0 if math.isnan(a) and math.isnan(b) else math.inf
    return abs(a - b) / max(abs(a), abs(b), VALUE_FLOOR, scale)


_EXTREME = re.compile(r"s:(max|min) (U\(\d+\))$")


def extreme_scales(a: "LabelledPoint", b: "LabelledPoint") -> Dict[str, float]:
    """For an orbit's extremes (s:max/s:min U(i)): the larger of the two orbits' extents
    max U(i) - min U(i).  An extreme is compared relative to that extent, so that a minimum
    near 0 of an orbit that spans 20 (the Lorenz orbit's min z, 5e-6 in ours, -0.0107 in
    AUTO's coarse mesh) is not a 100 % difference against the floor 1e-2."""
    scales = {}
    for name in a.values:
        m = _EXTREME.match(name)
        if m is None:
            continue
        hi, lo = f"s:max {m.group(2)}", f"s:min {m.group(2)}"
        extents = [abs(p.values[hi] - p.values[lo]) for p in (a, b)
                   if hi in p.values and lo in p.values]
        extents = [e for e in extents if not math.isnan(e)]
        if extents:
            scales[name] = max(extents)
    return scales


@dataclass
class Pair:
    """One row of the comparison: a matched pair, or a point on one side only."""

    a: Optional[LabelledPoint]
    b: Optional[LabelledPoint]
    diffs: List[Tuple[str, float, float, float]] = field(default_factory=list)  # beyond rtol
    worst: Tuple[str, float] = ("", 0.0)
    missing_columns: List[str] = field(default_factory=list)
    known: Optional["KnownDifference"] = None

    @property
    def kind(self) -> str:
        if self.a is None:
            return "only_auto"
        if self.b is None:
            return "only_ours"
        return "value" if self.diffs or self.missing_columns else "match"

    @property
    def type(self) -> str:
        return (self.a or self.b).type


def compare_values(a: LabelledPoint, b: LabelledPoint, rtol: float) -> Pair:
    pair = Pair(a, b)
    names = list(a.values) + [k for k in b.values if k not in a.values]
    scales = extreme_scales(a, b)
    for name in names:
        if name not in a.values or name not in b.values:
            pair.missing_columns.append(name)
            continue
        dev = deviation(a.values[name], b.values[name], scales.get(name, 0.0))
        if dev > pair.worst[1] or not pair.worst[0]:
            pair.worst = (name, dev)
        if dev > rtol:
            pair.diffs.append((name, a.values[name], b.values[name], dev))
    return pair


def align(a: Sequence[LabelledPoint], b: Sequence[LabelledPoint], rtol: float) -> List[Pair]:
    """Best alignment of two point sequences (order kept; only equal types pair up; a pair
    within tolerance scores 2, an out-of-tolerance pair 1, a gap 0)."""
    n, m = len(a), len(b)
    cache: Dict[Tuple[int, int], Pair] = {}

    def pair(i: int, j: int) -> Optional[Pair]:
        if a[i].code != b[j].code:
            return None
        if (i, j) not in cache:
            cache[(i, j)] = compare_values(a[i], b[j], rtol)
        return cache[(i, j)]

    score = [[0] * (m + 1) for _ in range(n + 1)]
    for i in range(n - 1, -1, -1):
        for j in range(m - 1, -1, -1):
            best = max(score[i + 1][j], score[i][j + 1])
            p = pair(i, j)
            if p is not None:
                best = max(best, score[i + 1][j + 1] + (2 if p.kind == "match" else 1))
            score[i][j] = best
    out, i, j = [], 0, 0
    while i < n or j < m:
        if i < n and j < m:
            p = pair(i, j)
            if p is not None and score[i][j] == score[i + 1][j + 1] + (2 if p.kind == "match" else 1):
                out.append(p)
                i, j = i + 1, j + 1
                continue
        if i < n and (j == m or score[i][j] == score[i + 1][j]):
            out.append(Pair(a[i], None))
            i += 1
        else:
            out.append(Pair(None, b[j]))
            j += 1
    return out


# ============================================================================ known differences

@dataclass(frozen=True)
class KnownDifference:
    """A listed difference between ours and AUTO in one job.

    kind 'only_ours' / 'only_auto': exactly ``count`` points of ``type`` appear on that
    side only.  kind 'value': exactly ``count`` matched pairs of ``type`` differ beyond
    rtol, none by more than ``max_dev``.  ``within`` ({column: [lo, hi]}) restricts the
    entry to the points inside (ours' values where both sides have the point); several
    entries for one job, kind and type are told apart by it.  ``truth`` ({column: value}, an independent exact answer) with
    ``truth_dev``: ours must lie within truth_dev of it (the difference is AUTO's error);
    truth_dev is one bound for every truth column or a {column: bound} for each (a fold's
    parameter is located far more accurately than its state).
    """

    job: str
    kind: str
    type: str
    count: int
    reason: str
    within: Dict[str, Tuple[float, float]] = field(default_factory=dict)
    max_dev: Optional[float] = None
    truth: Dict[str, float] = field(default_factory=dict)
    truth_dev: Union[None, float, Dict[str, float]] = None

    def truth_bound(self, column: str) -> float:
        if isinstance(self.truth_dev, dict):
            return self.truth_dev[column]
        return self.truth_dev

    def describe(self) -> str:
        side = {"only_ours": "only in ours", "only_auto": "only in AUTO",
                "value": "values differ"}[self.kind]
        where = "".join(f", {c} in [{lo:g}, {hi:g}]" for c, (lo, hi) in self.within.items())
        bound = f", by at most {self.max_dev:g}" if self.max_dev is not None else ""
        return f"{self.count} x {self.type} {side}{where}{bound}"


def load_known(path: Optional[Path] = None) -> List[KnownDifference]:
    """The known differences of data/known_differences.json, validated (names the file)."""
    path = Path(path) if path else KNOWN_DIFFERENCES
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise CompareError(f"cannot read known differences {path}: {exc}") from exc
    out, seen = [], set()
    for k, item in enumerate(data.get("differences", [])):
        where = f"{path}, entry {k} ({item.get('job')!r})"
        try:
            kd = KnownDifference(
                job=str(item["job"]), kind=str(item["kind"]), type=str(item["type"]),
                count=int(item["count"]), reason=str(item["reason"]).strip(),
                within={c: (float(lo), float(hi)) for c, (lo, hi) in item.get("within", {}).items()},
                max_dev=None if item.get("max_dev") is None else float(item["max_dev"]),
                truth={c: float(v) for c, v in item.get("truth", {}).items()},
                truth_dev=_truth_dev(item.get("truth_dev"), item.get("truth", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise CompareError(f"{where}: bad entry ({exc!r})") from exc
        if kd.kind not in KINDS:
            raise CompareError(f"{where}: kind must be one of {KINDS}, got {kd.kind!r}")
        if not kd.reason or kd.count < 1:
            raise CompareError(f"{where}: needs a reason and a count >= 1")
        if kd.kind == "value" and kd.max_dev is None:
            raise CompareError(f"{where}: a 'value' difference needs max_dev")
        if kd.truth and (kd.truth_dev is None or kd.kind == "only_auto"):
            raise CompareError(f"{where}: 'truth' needs truth_dev and a point of ours")
        if (kd.job, kd.kind, kd.type) in seen and not kd.within:
            raise CompareError(f"{where}: a second entry for ({kd.job}, {kd.kind}, {kd.type}) "
                               f"needs 'within' to say which points it takes")
        seen.add((kd.job, kd.kind, kd.type))
        out.append(kd)
    return out


def _truth_dev(value, truth) -> Union[None, float, Dict[str, float]]:
    """truth_dev of a known_differences.json entry: None, a number, or a number for each
    truth column (KeyError naming a truth column without one)."""
    if value is None:
        return None
    if isinstance(value, dict):
        bounds = {str(c): float(v) for c, v in value.items()}
        for c in truth:
            if c not in bounds:
                raise KeyError(f"truth_dev has no bound for the truth column {c!r}")
        return bounds
    return float(value)


def _entry_problems(kd: KnownDifference, seen: List[Pair]) -> List[str]:
    """How the points a known difference took differ from what it lists ([] = exactly)."""
    problems = []
    if len(seen) != kd.count:
        problems.append(f"{len(seen)} seen instead of {kd.count}")
    for p in seen:
        point = p.a or p.b
        for col, exact in kd.truth.items():
            v = p.a.values.get(col, math.nan)
            if not deviation(v, exact) <= kd.truth_bound(col):
                problems.append(f"ours {point.where()} has {col} = {v:.10g}, not within "
                                f"{kd.truth_bound(col):g} of the exact {exact:.10g}")
        worst = max((d[3] for d in p.diffs), default=0.0)
        if kd.kind == "value" and worst > kd.max_dev:
            problems.append(f"{point.where()} differs by {worst:.2e} > listed {kd.max_dev:g}")
    return problems


def _check_known(job: str, pairs: List[Pair], known: Sequence[KnownDifference],
                 rtol: float) -> List[str]:
    """Attach known differences to pairs; the failures (new, changed, vanished)."""
    failures = []
    groups: Dict[Tuple[str, str], List[Pair]] = {}
    for p in pairs:
        if p.kind != "match":
            groups.setdefault((p.kind, p.type), []).append(p)
    listed: Dict[Tuple[str, str], List[KnownDifference]] = {}
    for kd in known:
        if kd.job == job:
            listed.setdefault((kd.kind, kd.type), []).append(kd)
    for key, entries in listed.items():
        seen = [p for p in groups.get(key, []) if not p.missing_columns]
        # each point goes to the first entry whose 'within' holds it (ours' values when
        # both sides have the point); a point no entry takes is a new difference
        taken: Dict[int, List[Pair]] = {id(kd): [] for kd in entries}
        for p in seen:
            point = p.a or p.b
            for kd in entries:
                if all(lo <= point.values.get(c, math.nan) <= hi
                       for c, (lo, hi) in kd.within.items()):
                    taken[id(kd)].append(p)
                    break
        for kd in entries:
            mine = taken[id(kd)]
            if not mine:
                failures.append(f"known difference vanished (listed, not seen at rtol {rtol:g}): "
                                f"{kd.describe()} -- {kd.reason}")
                continue
            problems = _entry_problems(kd, mine)
            if problems:
                failures.append(f"known difference changed ({kd.describe()}): "
                                + "; ".join(problems))
            else:
                for p in mine:
                    p.known = kd
    for p in pairs:
        if p.kind != "match" and p.known is None:
            point = p.a or p.b
            if p.kind == "only_ours":
                failures.append(f"new difference: {point.where()} in ours, no {p.type} there in AUTO")
            elif p.kind == "only_auto":
                failures.append(f"new difference: {point.where()} in AUTO, no {p.type} there in ours")
            elif p.missing_columns:
                failures.append(f"columns differ at {p.type} ours LAB {p.a.lab} / AUTO LAB "
                                f"{p.b.lab}: only on one side: {', '.join(p.missing_columns)}")
            else:
                lines = [f"new difference: {p.type} ours LAB {p.a.lab} / AUTO LAB {p.b.lab}:"]
                lines += [f"      {name:<14} ours {va: .10e}  AUTO {vb: .10e}  dev {dev:.2e} > {rtol:g}"
                          for name, va, vb, dev in p.diffs]
                failures.append("\n".join(lines))
    return failures


# ============================================================================ mutations

def mutation_escapes(job: str, ours: Sequence[LabelledPoint], theirs: Sequence[LabelledPoint],
                     known: Sequence[KnownDifference], rtol: float = DEFAULT_RTOL,
                     size: float = MUTATION) -> List[str]:
    """The mutations of our labelled points that no check catches ([] = all caught).

    Each of our points in turn is removed, and moved by +size and by -size (every value v
    of the point to v +- size * max(|v|, VALUE_FLOOR), the comparison's own measure); each
    mutated copy is aligned with AUTO's points and checked against the known differences
    as a real run would be.  A mutation that passes means that point is pinned by nothing:
    neither AUTO within rtol (a matched point) nor an independent truth within truth_dev (a
    listed difference).  In memory, so it costs no run; compare_job applies it to every job.
    """
    escapes = []
    for i, point in enumerate(ours):
        variants = [("removed", list(ours[:i]) + list(ours[i + 1:]))]
        for sign in (1.0, -1.0):
            moved = replace(point, values={k: v + sign * size * max(abs(v), VALUE_FLOOR)
                                           for k, v in point.values.items()})
            variants.append((f"moved by {sign * size:+g}",
                             list(ours[:i]) + [moved] + list(ours[i + 1:])))
        for how, points in variants:
            if not _check_known(job, align(points, theirs, rtol), known, rtol):
                escapes.append(f"{point.where()} {how} passes every check: "
                               "pin it to AUTO or to an independent truth")
    return escapes


# ============================================================================ one job

@dataclass
class JobComparison:
    """The outcome of comparing one job: rows, failures, or why it was skipped."""

    job: Job
    rtol: float
    titles: Tuple[str, str] = ("ours", "AUTO")
    runs: Tuple[Optional[EngineRun], Optional[EngineRun]] = (None, None)
    pairs: List[Pair] = field(default_factory=list)
    failures: List[str] = field(default_factory=list)
    checks: List[str] = field(default_factory=list)     # extra passed checks (golden)
    skipped: Optional[str] = None

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def status(self) -> str:
        if self.failures:
            return "FAIL"
        return "SKIP" if self.skipped else "OK"

    def counts(self) -> Dict[str, int]:
        c = {"match": 0, "known": 0, "diff": 0}
        for p in self.pairs:
            c["match" if p.kind == "match" else "known" if p.known else "diff"] += 1
        return c

    def table(self) -> str:
        """The readable table: a header, one row per pair (long runs of the same known
        one-sided type collapsed), the failures with their diffs."""
        ta, tb = self.titles
        lines = [f"== {self.job.name}: {self.job.constants} | equations: {self.job.equations_label}"
                 + (f" | restart: s.{self.job.restart} (each engine its own)" if self.job.restart else "")]
        for title, run in zip(self.titles, self.runs):
            if run is not None:
                t = "" if run.solver_seconds is None else f", solver {run.solver_seconds:.3g} s"
                lines.append(f"   {title:<6} {run.b}{t}{'; ' + run.note if run.note else ''}")
        if self.skipped:
            lines.append(f"   SKIPPED: {self.skipped}")
        if self.pairs:
            key = (self.pairs[0].a or self.pairs[0].b).key_column
            lines.append(f"   {'#':>3} {'TY':<4} {'LAB ' + ta + '/' + tb:<14} {key + ' (' + ta + ')':>19} "
                         f"{key + ' (' + tb + ')':>19}  {'worst column':<14} {'dev':>8}  result")
            lines += self._rows()
        lines += [f"   {chk}" for chk in self.checks]
        c = self.counts()
        lines.append(f"   {self.status}: {c['match']} matched within rtol {self.rtol:g}, "
                     f"{c['known']} known differences, {c['diff']} unexplained"
                     + (f"; {len(self.failures)} failure(s):" if self.failures else ""))
        lines += ["   ! " + f.replace("\n", "\n     ") for f in self.failures]
        return "\n".join(lines)

    def _rows(self) -> List[str]:
        rows, k = [], 0
        while k < len(self.pairs):
            p = self.pairs[k]
            run = 1
            while (k + run < len(self.pairs) and p.kind in ("only_ours", "only_auto")
                   and self.pairs[k + run].kind == p.kind and self.pairs[k + run].type == p.type
                   and self.pairs[k + run].known is p.known):
                run += 1
            if run > 4:
                side = self.titles[0] if p.kind == "only_ours" else self.titles[1]
                rows.append(f"   {k + 1:>3} {p.type:<4} {run} x only {side} (rows {k + 1}-{k + run})"
                            + (f"  known: {_short(p.known.reason)}" if p.known else ""))
                k += run
                continue
            rows.append(self._row(k + 1, p))
            k += 1
        return rows

    def _row(self, n: int, p: Pair) -> str:
        key = (p.a or p.b).key_column
        va = f"{p.a.values[key]:.10e}" if p.a and key in p.a.values else "-"
        vb = f"{p.b.values[key]:.10e}" if p.b and key in p.b.values else "-"
        labs = f"{p.a.lab if p.a else '-'}/{p.b.lab if p.b else '-'}"
        if p.kind == "match":
            result = "ok"
        elif p.known is not None:
            result = "known: " + _short(p.known.reason)
        elif p.kind == "value":
            result = "DIFF"
        else:
            result = "ONLY " + (self.titles[0] if p.kind == "only_ours" else self.titles[1])
        worst = f"{p.worst[0]:<14} {p.worst[1]:8.1e}" if p.a and p.b else f"{'-':<14} {'-':>8}"
        return f"   {n:>3} {p.type:<4} {labs:<14} {va:>19} {vb:>19}  {worst}  {result}"

    def to_dict(self) -> dict:
        return {"job": self.job.name, "status": self.status, "rtol": self.rtol,
                "constants": str(self.job.constants), "skipped": self.skipped,
                "failures": self.failures, "checks": self.checks, "counts": self.counts(),
                "files": {t: str(r.b) for t, r in zip(self.titles, self.runs) if r},
                "rows": [{"type": p.type, "kind": p.kind,
                          "lab": [p.a.lab if p.a else None, p.b.lab if p.b else None],
                          "key": {(p.a or p.b).key_column: [
                              x.values.get((p.a or p.b).key_column) if x else None
                              for x in (p.a, p.b)]},
                          "worst": {"column": p.worst[0], "dev": p.worst[1]} if p.a and p.b else None,
                          "diffs": [{"column": c, "values": [va, vb], "dev": dev}
                                    for c, va, vb, dev in p.diffs],
                          "known": p.known.reason if p.known else None} for p in self.pairs]}


def _short(reason: str, width: int = 64) -> str:
    """The first sentence of a reason, cut to ``width`` characters, for table rows."""
    first = reason.split(". ")[0].rstrip(".")
    return first if len(first) <= width else first[:width - 3].rstrip() + "..."


def compare_runs(job: Job, a: EngineRun, b: EngineRun, rtol: float = DEFAULT_RTOL,
                 known: Optional[Sequence[KnownDifference]] = None,
                 titles: Tuple[str, str] = ("ours", "AUTO")) -> JobComparison:
    """Compare two engines' files of one job (a: ours, b: AUTO unless titles say else).
    ``known``: the listed differences (None: none; golden comparisons list none)."""
    result = JobComparison(job, rtol, titles, (a, b))
    try:
        pa, pb = load_points(a.b, a.s), load_points(b.b, b.s)
    except CompareError as exc:
        result.failures.append(str(exc))
        return result
    result.pairs = align(pa, pb, rtol)
    result.failures = _check_known(job.name, result.pairs, known or [], rtol)
    if result.failures:
        result.failures.append(f"files: {titles[0]} {a.b}, {titles[1]} {b.b}")
    return result


def compare_job(job: Job, rtol: float = DEFAULT_RTOL, *, session: Optional[Session] = None,
                known: Optional[Sequence[KnownDifference]] = None,
                engines: Tuple[str, str] = ENGINES) -> JobComparison:
    """Run ``job`` (and its restart chain) on both engines and compare the labelled points.

    Without ``session`` the runs happen in a temporary directory that is removed after.
    ``known`` defaults to data/known_differences.json.  For examples the stock AUTO run
    is also checked against AUTO's golden b. file (tests/data/auto07p, same rtol).
    """
    if session is None:
        tmp = Path(tempfile.mkdtemp(prefix=f"abhv-compare-{job.name}-"))
        try:
            return compare_job(job, rtol, session=Session(tmp), known=known, engines=engines)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    session.jobs.setdefault(job.name, job)
    known = load_known() if known is None else known
    titles = tuple(ENGINE_TITLES[e] for e in engines)
    runs: List[Optional[EngineRun]] = []
    try:
        for engine in engines:
            runs.append(session.run(engine, job))
    except SkipJob as exc:
        return JobComparison(job, rtol, titles, tuple(runs + [None] * (2 - len(runs))),
                             skipped=str(exc))
    except (CompareError, AbhvAutoError) as exc:
        res = JobComparison(job, rtol, titles, tuple(runs + [None] * (2 - len(runs))))
        res.failures.append(str(exc))
        return res
    result = compare_runs(job, runs[0], runs[1], rtol,
                          known if engines == ENGINES else [], titles)
    if engines == ENGINES and result.ok and rtol >= MUTATION:
        result.checks.append(f"mutation check not made: rtol {rtol:g} is not below the "
                             f"mutation size {MUTATION:g}")
    elif engines == ENGINES and result.ok:
        try:
            pa, pb = load_points(runs[0].b, runs[0].s), load_points(runs[1].b, runs[1].s)
        except CompareError as exc:
            result.failures.append(str(exc))
        else:
            escapes = mutation_escapes(job.name, pa, pb, known, rtol)
            result.failures += [f"mutation check: {e}" for e in escapes]
            if not escapes:
                result.checks.append(f"mutation check: each of our {len(pa)} points, removed "
                                     f"or moved by {MUTATION:g} either way, fails a check")
    if job.golden is not None and engines == ENGINES:
        gold = compare_runs(job, session.run("auto", job), golden_run(job), rtol, [],
                            ("AUTO", "golden"))
        if gold.ok:
            result.checks.append(f"stock AUTO reproduces the golden {job.golden} "
                                 f"({gold.counts()['match']} points within {rtol:g})")
        else:
            result.failures += [f"stock AUTO vs golden {job.golden}: {f}" for f in gold.failures]
    return result


# ============================================================================ CLI

def compare_all(outdir: Path, rtol: float = DEFAULT_RTOL, only: Optional[Sequence[str]] = None,
                reuse: bool = False, out=sys.stdout) -> Tuple[int, List[JobComparison]]:
    """Every job (or ``only`` these): print each table, write compare.txt/compare.json into
    ``outdir``; 0 when all compared clean (skips allowed), 1 otherwise.  ``reuse`` compares
    the files already in outdir/<engine>/ instead of running (e.g. after editing one)."""
    outdir = Path(outdir)
    job_list = jobs()
    selected = [j for j in job_list if not only or j.name in only]
    if only and len(selected) != len(set(only)):
        raise CompareError(f"unknown job(s): {sorted(set(only) - {j.name for j in selected})}; "
                           f"jobs: {[j.name for j in job_list]}")
    if not auto07p.ensure_installed():
        print(f"compare: {auto07p.unavailable_reason()}", file=out)
        return 1, []
    known = load_known()
    session = Session(outdir, job_list)
    if reuse:
        for j in selected:
            for engine in ENGINES:
                b = outdir / engine / f"b.{j.name}"
                s = outdir / engine / f"s.{j.name}"
                if b.exists():
                    session.runs[(engine, j.name)] = EngineRun(engine, j.name, b,
                                                               s if s.exists() else None)
    results, text = [], []
    for j in selected:
        res = compare_job(j, rtol, session=session, known=known)
        results.append(res)
        text.append(res.table())
        print(res.table() + "\n", file=out, flush=True)
    failing = [r.job.name for r in results if not r.ok]
    missing = unregistered_constants()
    summary = [f"compare: {len(results)} jobs, rtol {rtol:g} (values near 0: absolute "
               f"{rtol * VALUE_FLOOR:g}): {sum(r.status == 'OK' for r in results)} OK, "
               f"{sum(r.status == 'SKIP' for r in results)} skipped, {len(failing)} failed"
               + (f" ({', '.join(failing)})" if failing else "")]
    summary += [f"compare: FAIL: {p} has no comparison job (add it to compare.py)" for p in missing]
    summary += [f"compare: skipped {r.job.name}: {r.skipped}" for r in results if r.skipped]
    print("\n".join(summary), file=out)
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "compare.txt").write_text("\n\n".join(text + ["\n".join(summary)]) + "\n")
    (outdir / "compare.json").write_text(json.dumps(
        {"rtol": rtol, "value_floor": VALUE_FLOOR, "jobs": [r.to_dict() for r in results],
         "unregistered_constants": [str(p) for p in missing]}, indent=1))
    return (1 if failing or missing else 0), results


def main(args) -> int:
    """`abhv-auto compare --rtol X --out DIR` (args.rtol, args.out; optional args.only,
    a list of job names, and args.reuse)."""
    only = getattr(args, "only", None)
    if isinstance(only, str):
        only = [s for s in only.split(",") if s]
    code, _ = compare_all(Path(args.out), float(args.rtol), only=only,
                          reuse=bool(getattr(args, "reuse", False)))
    return code


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m abhv_auto.compare", description=__doc__.split("\n\n")[0])
    p.add_argument("--rtol", type=float, default=DEFAULT_RTOL)
    p.add_argument("--out", default="out/compare")
    p.add_argument("--only", help="comma-separated job names (default: all)")
    p.add_argument("--reuse", action="store_true",
                   help="compare the b./s. files already in OUT/ours and OUT/auto (no runs)")
    return p


if __name__ == "__main__":
    try:
        sys.exit(main(_parser().parse_args()))
    except AbhvAutoError as exc:
        print(f"compare: error: {exc}", file=sys.stderr)
        sys.exit(1)
