"""Whole-process comparisons with AUTO-07p's own Python driver, and the NDIM family.

What a user chooses between is our command line or our Python API against AUTO's
Python driver (``from auto import AUTOclui; run(e=..., c=...)``), not against AUTO's
bare executable; so every timing here is the wall time of one fresh Python process
running the same constants file with the same C user file in a directory prepared
alike for both (the constants file, the user file, the restart s. file):

* ``ratio_e2e_clui``: warm caches (ours: the built libraries; AUTO: NAME.exe in the
  directory), ours `abhv-auto run` (``cli``) and a script calling
  ``abhv_auto.run`` (``api``) against a script calling AUTO's ``run``;
* ``ratio_new_model``: a user file never seen before (a copy of ab.c with a fresh
  comment) to its first result on c.ab.1: ours compiles it alone and links it against
  the prebuilt kernel library, AUTO's driver compiles it and links its prebuilt
  objects;
* the NDIM family: the Brusselator of examples/bench (NDIM = 2N) - equilibria with
  their stability and the Hopf point, then periodic orbits from that Hopf point at
  NTST = 20 - solver time (each engine's own 'Total Time', one thread) per size and
  per continuation step.

Both engines run single-threaded (OMP_NUM_THREADS=1), with Python's bytecode cache
allowed (PYTHONDONTWRITEBYTECODE removed: a warm cache is the user's normal case, and
AUTO's driver ships its bytecode).  Medians of ``repeat`` alternating runs.
"""
from __future__ import annotations

import os
import re
import shutil
import statistics
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from .compare import CompareError, Job, Session, ours_process, repo_root, run_auto

AUTO_PYTHON = Path("/usr/lib/auto-07p/python")
CLUI_JOBS = ("ab.1", "ab.2", "lor.1", "lor.2", "pf", "ab8.1")
NEW_MODEL_JOB = "ab.1"
FAMILY_N = (25, 50, 100, 200)
FAMILY_PERIODIC_N = (25, 50)      # NDIM 200 and 400 orbits take minutes per run on either engine
FAMILY_PERIODIC_NMX = 3
_TIMEOUT = 900.0


def bench_dir() -> Path:
    return repo_root() / "examples" / "bench"


def _env() -> Dict[str, str]:
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _timed(cmd: List[str], cwd: Path, what: str) -> float:
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=_env(),
                              stdin=subprocess.DEVNULL, timeout=_TIMEOUT)
    except subprocess.TimeoutExpired as exc:
        raise CompareError(f"{what} timed out after {_TIMEOUT:g} s") from exc
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        tail = "\n".join((proc.stderr.strip() or proc.stdout.strip()).splitlines()[-6:])
        raise CompareError(f"{what} exited {proc.returncode}:\n{tail}")
    return wall


class _Prepared:
    """One run of one job set up in its own directory for each of the three drivers."""

    def __init__(self, root: Path, name: str, constants: Path, equations: Path,
                 restarts: Dict[str, Optional[Path]], stem: Optional[str] = None):
        self.name = name
        self.stem = stem or equations.stem
        self.restart_name = None
        self.dirs = {}
        for driver, engine in (("cli", "ours"), ("api", "ours"), ("auto", "auto")):
            d = root / driver
            d.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(constants, d / f"c.{name}")
            shutil.copyfile(equations, d / f"{self.stem}.c")
            s = restarts.get(engine)
            if s is not None:
                self.restart_name = f"r{name}"
                shutil.copyfile(s, d / f"s.{self.restart_name}")
            self.dirs[driver] = d

    def command(self, driver: str) -> List[str]:
        c, e, s = f"c.{self.name}", f"{self.stem}.c", self.restart_name
        if driver == "cli":
            return ([sys.executable, "-m", "abhv_auto", "run", c, "-e", e, "-o", "."]
                    + (["-s", f"s.{s}"] if s else []))
        if driver == "api":
            script = (f"import abhv_auto\nabhv_auto.run({c!r}, {e!r}, "
                      f"restart={('s.' + s) if s else None!r}, outdir='.')\n")
            return [sys.executable, "-c", script]
        script = (f"import sys\nsys.path.insert(0, {str(AUTO_PYTHON)!r})\n"
                  "from auto import AUTOclui as a\n"
                  f"a.run(e={self.stem!r}, c={self.name!r}"
                  + (f", s={s!r}" if s else "") + f", sv={self.name!r})\n")
        return [sys.executable, "-c", script]

    def run(self, driver: str) -> float:
        wall = _timed(self.command(driver), self.dirs[driver], f"{driver} run of {self.name}")
        if not (self.dirs[driver] / f"b.{self.name}").is_file():
            raise CompareError(f"{driver} run of {self.name} wrote no b.{self.name}")
        return wall


def _median(values: Sequence[float]) -> Optional[float]:
    return statistics.median(values) if values else None


def _ratio(a: Optional[float], b: Optional[float]) -> Optional[float]:
    return a / b if a is not None and b else None


def e2e_clui(session: Session, scratch: Path, repeat: int, log=print) -> dict:
    """ratio_e2e_clui per job: ours (CLI, API) / AUTO's Python driver, warm caches."""
    if not (AUTO_PYTHON / "auto").is_dir():
        return {"skipped": f"AUTO-07p's Python driver not found in {AUTO_PYTHON}"}
    rows = []
    for name in CLUI_JOBS:
        job = session.jobs.get(name)
        if job is None or not job.constants.is_file():
            continue
        restarts = {e: session.run(e, session.jobs[job.restart]).s if job.restart else None
                    for e in ("ours", "auto")}
        prep = _Prepared(scratch / name, name, job.constants, session.equations_for(job),
                         restarts)
        times: Dict[str, List[float]] = {"cli": [], "api": [], "auto": []}
        for driver in times:       # warm-up: our libraries, AUTO's NAME.exe, bytecode
            prep.run(driver)
        for _ in range(repeat):
            for driver in times:
                times[driver].append(prep.run(driver))
        med = {d: _median(v) for d, v in times.items()}
        row = {"job": name, "runs": times, "median": med,
               "ratio_cli": _ratio(med["cli"], med["auto"]),
               "ratio_api": _ratio(med["api"], med["auto"])}
        rows.append(row)
        log(f"bench: {name}: whole process ours CLI {med['cli']:.3f} s, API {med['api']:.3f} s, "
            f"AUTO's Python driver {med['auto']:.3f} s")
    return {"rows": rows,
            "max_ratio_cli": max((r["ratio_cli"] for r in rows if r["ratio_cli"]), default=None),
            "max_ratio_api": max((r["ratio_api"] for r in rows if r["ratio_api"]), default=None)}


def new_model(session: Session, scratch: Path, repeat: int, log=print) -> dict:
    """A never-seen user file to its first result: ours CLI vs AUTO's Python driver."""
    if not (AUTO_PYTHON / "auto").is_dir():
        return {"skipped": f"AUTO-07p's Python driver not found in {AUTO_PYTHON}"}
    job = session.jobs[NEW_MODEL_JOB]
    source = session.equations_for(job).read_text()
    times: Dict[str, List[float]] = {"cli": [], "auto": []}
    for k in range(repeat + 1):          # the first round (k = 0) warms the kernel library
        for driver in times:
            stem = f"new{uuid.uuid4().hex[:10]}"
            fresh = scratch / f"{stem}.src.c"
            fresh.parent.mkdir(parents=True, exist_ok=True)
            fresh.write_text(source + f"\n/* benchmark copy {stem}: a file never built */\n")
            prep = _Prepared(scratch / stem, job.name, job.constants, fresh, {}, stem=stem)
            wall = prep.run(driver)
            if k > 0:
                times[driver].append(wall)
            shutil.rmtree(scratch / stem, ignore_errors=True)
    med = {d: _median(v) for d, v in times.items()}
    log(f"bench: new model ({NEW_MODEL_JOB}): ours {med['cli']:.3f} s, AUTO's driver "
        f"{med['auto']:.3f} s")
    return {"job": NEW_MODEL_JOB, "runs": times, "median": med,
            "ratio_new_model": _ratio(med["cli"], med["auto"])}


# ---------------------------------------------------------------- the NDIM family

def _family_constants(template: Path, ndim: int, out: Path, nmx: Optional[int] = None) -> Path:
    text = re.sub(r"\bNDIM\s*=\s*\d+", f"NDIM = {ndim}", template.read_text())
    if nmx is not None:
        text = re.sub(r"\bNMX\s*=\s*\d+", f"NMX = {nmx}", text)
    out.write_text(text)
    return out


def _b_summary(b_path: Path) -> dict:
    """Continuation steps (rows of the first branch - 1) and Hopf points (TY 3) of a b. file."""
    from ..engine.io import read_b
    branches = read_b(b_path)
    pts = branches[0].pt if branches else []
    hb = len(re.findall(r"^\s*-?\d+\s+-?\d+\s+3\s+\d+\s", b_path.read_text(), flags=re.M))
    return {"steps": max(len(pts) - 1, 1), "hopf_points": hb}


def ndim_family(scratch: Path, repeat: int, log=print) -> dict:
    """Solver time and per-step cost vs NDIM on the Brusselator family, both engines."""
    bru = bench_dir()
    equations, c1, c2 = bru / "bru.c", bru / "c.bru.1", bru / "c.bru.2"
    if not (equations.is_file() and c1.is_file() and c2.is_file()):
        return {"skipped": f"the Brusselator family is not in {bru}"}
    rows = []
    for n in FAMILY_N:
        ndim = 2 * n
        d = scratch / f"n{n}"
        d.mkdir(parents=True, exist_ok=True)
        row: dict = {"N": n, "ndim": ndim}
        stages = [("equilibria", _family_constants(c1, ndim, d / f"c.bru{n}.1"), None)]
        if n in FAMILY_PERIODIC_N:
            stages.append(("periodic", _family_constants(c2, ndim, d / f"c.bru{n}.2",
                                                         FAMILY_PERIODIC_NMX), "equilibria"))
        s_files: Dict[str, Path] = {}
        for stage, constants, restart_stage in stages:
            name = constants.name[2:]
            res: dict = {}
            times: Dict[str, List[float]] = {"ours": [], "auto": []}
            try:
                for k in range(repeat):
                    for engine in ("ours", "auto"):
                        out = d / engine
                        restart = s_files.get(f"{engine}:{restart_stage}") if restart_stage else None
                        if engine == "ours":
                            solver, _, _ = ours_process(constants, equations, restart, out)
                        else:
                            r = run_auto(constants, equations, restart=restart, workdir=out,
                                         name=name, timeout=_TIMEOUT)
                            solver = r.solver_seconds
                        times[engine].append(solver)
                        if k == 0:
                            s_files[f"{engine}:{stage}"] = out / f"s.{name}"
                            res[engine] = _b_summary(out / f"b.{name}")
            except CompareError as exc:
                row[stage] = {"error": str(exc).splitlines()[0]}
                log(f"bench: NDIM {ndim} {stage}: FAILED: {exc}")
                continue
            for engine in ("ours", "auto"):
                med = _median(times[engine])
                res[engine].update(solver_median=med, solver=times[engine],
                                   per_step=med / res[engine]["steps"] if med else None)
            res["ratio_solver"] = _ratio(res["ours"]["solver_median"], res["auto"]["solver_median"])
            res["ratio_per_step"] = _ratio(res["ours"]["per_step"], res["auto"]["per_step"])
            row[stage] = res
            log(f"bench: NDIM {ndim} {stage}: ours {res['ours']['solver_median']:.3f} s, AUTO "
                f"{res['auto']['solver_median']:.3f} s, ratio {res['ratio_solver']:.2f}")
        rows.append(row)
    return {"equations": str(equations), "periodic_nmx": FAMILY_PERIODIC_NMX,
            "periodic_sizes": list(FAMILY_PERIODIC_N), "rows": rows}


def _fmt(x: Optional[float], spec: str) -> str:
    return f"{x:{spec}}" if x is not None else "-".rjust(int(spec.split(".")[0] or 1))


def format_tables(report: dict) -> str:
    lines: List[str] = []
    cl = report.get("e2e_clui") or {}
    if cl.get("rows"):
        lines += ["", "whole process, warm caches: ours (CLI, Python API) vs AUTO's Python driver [s]",
                  f"{'job':<8}{'ours CLI':>10}{'ours API':>10}{'AUTO drv':>10}{'CLI/AUTO':>10}"
                  f"{'API/AUTO':>10}"]
        for r in cl["rows"]:
            m = r["median"]
            lines.append(f"{r['job']:<8}{_fmt(m['cli'], '10.3f')}{_fmt(m['api'], '10.3f')}"
                         f"{_fmt(m['auto'], '10.3f')}{_fmt(r['ratio_cli'], '10.2f')}"
                         f"{_fmt(r['ratio_api'], '10.2f')}")
    nm = report.get("new_model") or {}
    if nm.get("median"):
        m = nm["median"]
        lines += ["", f"new equations file to its first result ({nm['job']}): ours "
                  f"{_fmt(m['cli'], '.3f')} s, AUTO's driver {_fmt(m['auto'], '.3f')} s, ratio "
                  f"{_fmt(nm['ratio_new_model'], '.2f')}"]
    fam = report.get("ndim_family") or {}
    if fam.get("rows"):
        lines += ["", "Brusselator NDIM family, solver time [s] and per step [ms] (ours / AUTO):",
                  f"{'NDIM':>6} {'stage':<11}{'ours':>9}{'AUTO':>9}{'ratio':>7}{'steps':>7}"
                  f"{'ours/step':>11}{'AUTO/step':>11}"]
        for row in fam["rows"]:
            for stage in ("equilibria", "periodic"):
                r = row.get(stage)
                if r is None:
                    continue
                if "error" in r:
                    lines.append(f"{row['ndim']:>6} {stage:<11}failed: {r['error']}")
                    continue
                o, a = r["ours"], r["auto"]
                lines.append(f"{row['ndim']:>6} {stage:<11}{_fmt(o['solver_median'], '9.3f')}"
                             f"{_fmt(a['solver_median'], '9.3f')}{_fmt(r['ratio_solver'], '7.2f')}"
                             f"{o['steps']:>7}{_fmt(o['per_step'] and 1e3 * o['per_step'], '11.2f')}"
                             f"{_fmt(a['per_step'] and 1e3 * a['per_step'], '11.2f')}")
    return "\n".join(lines)
