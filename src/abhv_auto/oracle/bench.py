"""Time the bundled kernel against the stock AUTO-07p on the same constants files.

    abhv-auto bench --out out/bench.json --repeat 5

Per-job table (ratio_solver), NTST scaling, and (oracle/bench_e2e.py) the whole-process
comparisons with AUTO's Python driver, the new-model time and the Brusselator NDIM family.

For every job of abhv_auto.compare (the shipped constants files and the examples), both
engines run the same constants file with the same C equations file:

* solver alone: ours = the kernel's own solve time (KernelRun.solve_seconds, printed as
  'Total Time' by `abhv-auto run`), AUTO = its 'Total Time'.  What the two clocks cover:

  - AUTO's 'Total Time' is wall time: the Debian build is an OpenMP build, and its main
    program reads omp_get_wtime() (main.o; without OpenMP AUTO's AUTIM, i.e. cpu_time)
    before and after each run of a constants file.  The span is the run itself: set-up of
    the problem, the start (stpnt or the restart record read from fort.3), the
    continuation with everything it computes, and the writes of fort.7/8/9 as points are
    accepted.  Process start and reading fort.2 are outside.
  - ours is wall time (CLOCK_MONOTONIC) of abk_setup + abk_solve in the process that runs
    the kernel (the forked child of engine/isolation.py): allocation and the copy of the
    start record, the continuation with everything it computes, the kernel's own writes
    of the b./s./d. files (csrc/output.c) as points are accepted, and the hand-over of
    every accepted point: one C call that copies the point into a flat record
    (abk_point_record) and one write to the pipe.  The Point objects are built in the
    parent, concurrently, off this clock -- they are the caller's product, which AUTO
    does not make at all.  Outside: process start, imports, the cached-build lookup,
    parsing the constants and the restart file in Python, the fork.  So ours leaves
    out the parsing of the restart record that AUTO's span has (a few kB of text, well
    under a millisecond) and keeps in the point hand-over that AUTO's has not
    (microseconds per point).
* process vs bare executable (information only, 'e2e_over_bare_exe'): ours = the wall
  time of a fresh `python -m abhv_auto run CONSTANTS -e EQ [-s RESTART] -o DIR` process (interpreter start, imports, cached-build lookup, run,
  files); AUTO = the wall time of its executable (process start, run, files).

No compilation is timed: every job runs once on each engine first, which fills both build
caches and writes the s. files that restarts read (each engine restarts from its own).
Each job is then run ``repeat`` times, ours and AUTO alternately (2 repeat + 1 times
when AUTO's runs take under 0.1 s), in rounds over all the jobs (one run of each job per
round), and the medians are compared as ours / AUTO.  AUTO runs single-threaded (OMP_NUM_THREADS=1, like our kernel;
see compare.AUTO_THREADS); its solver time with OpenMP on all cores is reported beside,
for reference ('AUTO omp').  The machine's load is recorded: on a shared machine the
numbers move, which is why medians of alternating runs are used.

Also issue 4's scaling benchmark: the Case 2 periodic branch (c.case2po) with NTST = 25,
50, 100, 200, 400 and NMX = 20; cost per step = solver time / continuation steps (b. rows
- 1); the ratio cost(400) / cost(25) of ours should be at most 20 (linear would be 16).
This is a benchmark, not a test: nothing here asserts on time.
"""
from __future__ import annotations

import contextlib
import json
import os
import platform
import re
import shutil
import statistics
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

from . import auto07p, bench_e2e
from ..engine.errors import AbhvAutoError
from .compare import (AUTO_THREADS, CompareError, Job, Session, SkipJob, jobs, ours_process,
                      ours_unavailable_reason, run_auto)

NTST_SERIES = (25, 50, 100, 200, 400)
SCALING_JOB = "case2po"
SCALING_NMX = 20
SCALING_LIMIT = 20.0
#: jobs whose AUTO runs take less than this (seconds) get short_repeat(repeat) runs
SHORT_JOB = 0.1
# per AUTO run: on a loaded shared machine the Case 2 periodic branch can exceed the
# oracle's default 120 s
RUN_TIMEOUT = 900.0


@dataclass
class Timing:
    """Repeated timings of one engine on one job (seconds)."""

    solver: List[float] = field(default_factory=list)
    e2e: List[float] = field(default_factory=list)

    def median(self, what: str) -> Optional[float]:
        values = getattr(self, what)
        return statistics.median(values) if values else None


def _ratio(a: Optional[float], b: Optional[float]) -> Optional[float]:
    return a / b if a is not None and b else None


def short_repeat(repeat: int) -> int:
    """Alternating runs of a job whose runs take under SHORT_JOB seconds."""
    return 2 * repeat + 1


class JobBench:
    """One job's timings, gathered one round at a time (bench_rounds)."""

    def __init__(self, session: Session, job: Job, scratch: Path, ours_ok: bool):
        self.job, self.scratch, self.ours_ok = job, scratch, ours_ok
        self.error: Optional[str] = None   # a timed run failed: no more rounds
        self.timings = {"ours": Timing(), "auto": Timing(), "auto_omp": Timing()}
        self.equations = session.equations_for(job)
        self.restarts = {e: session.run(e, session.jobs[job.restart]).s if job.restart else None
                         for e in (("ours", "auto") if ours_ok else ("auto",))}

    def wants(self, k: int, repeat: int) -> bool:
        """Round k (0-based): every job has ``repeat`` rounds, a short one (AUTO's median
        under SHORT_JOB s) ``short_repeat(repeat)``: a run of a few milliseconds is moved
        by one scheduling hiccup, and its extra runs cost almost nothing."""
        if k < repeat:
            return True
        return k < short_repeat(repeat) and (self.timings["auto"].median("solver") or 0.0) < SHORT_JOB

    def round(self, cpu: Optional[int] = None) -> None:
        """One run of each engine: ours and AUTO single-threaded, both on ``cpu`` (see
        bench_rounds), then AUTO with OpenMP on every CPU."""
        job, t = self.job, self.timings
        with _on_cpu(cpu):
            if self.ours_ok:
                solver, wall, _ = ours_process(job.constants, self.equations,
                                               self.restarts["ours"], self.scratch / "ours")
                t["ours"].solver.append(solver)
                t["ours"].e2e.append(wall)
            r = run_auto(job.constants, self.equations, restart=self.restarts["auto"],
                         workdir=self.scratch / "auto", name=job.name, timeout=RUN_TIMEOUT)
        if r.solver_seconds is not None:
            t["auto"].solver.append(r.solver_seconds)
        t["auto"].e2e.append(r.elapsed)
        r = run_auto(job.constants, self.equations, restart=self.restarts["auto"], threads=None,
                     workdir=self.scratch / "auto_omp", name=job.name, timeout=RUN_TIMEOUT)
        if r.solver_seconds is not None:
            t["auto_omp"].solver.append(r.solver_seconds)
        t["auto_omp"].e2e.append(r.elapsed)


@contextlib.contextmanager
def _on_cpu(cpu: Optional[int]):
    """This process, and so every process it starts, on one CPU for the block."""
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        yield
        return
    old = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        yield
    finally:
        os.sched_setaffinity(0, old)


def bench_rounds(benches: List[JobBench], repeat: int) -> None:
    """Round-robin over the jobs: round k runs every job that wants it once per engine.
    A slow spell of a shared machine (seconds) then costs each job one sample of its
    median, where running a job's repeats back to back let it take them all.

    In round k both single-threaded engines run on the same CPU, the k-th of this
    process's CPUs in turn.  Left to the scheduler, our kernel (the child of a CLI
    process) and AUTO's executable (a child of this process) landed on different
    CPUs, and the two vCPUs of the development machine differ in speed by up to
    1.7x at times (their host is shared): the comparison then measured the CPUs."""
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else [None]
    for k in range(short_repeat(repeat)):
        for b in benches:
            if b.error is None and b.wants(k, repeat):
                try:
                    b.round(cpus[k % len(cpus)])
                except (CompareError, AbhvAutoError) as exc:
                    b.error = str(exc)


def _count_steps(b_path: Path) -> int:
    """Continuation steps of a run: the b. file's data rows of the first branch, minus 1."""
    from ..engine.io import read_b
    branches = read_b(b_path)
    return max(len(branches[0].pt) - 1, 1) if branches else 1


def ntst_scaling(session: Session, repeat: int, scratch: Path, ours_ok: bool) -> dict:
    """Cost per continuation step of c.case2po at each NTST (NMX = 20), both engines."""
    job = session.jobs[SCALING_JOB]
    equations = session.equations_for(job)
    base = job.constants.read_text()
    rows = []
    for ntst in NTST_SERIES:
        text = re.sub(r"\bNTST\s*=\s*\d+", f"NTST = {ntst}", base)
        text = re.sub(r"\bNMX\s*=\s*\d+", f"NMX = {SCALING_NMX}", text)
        path = scratch / f"c.case2po_ntst{ntst}"
        path.write_text(text)
        row = {"ntst": ntst}
        engines = ("ours", "auto") if ours_ok else ("auto",)
        times: Dict[str, List[float]] = {e: [] for e in engines}
        steps: Dict[str, int] = {}
        failed: Dict[str, str] = {}
        for _ in range(repeat):
            for engine in engines:
                if engine in failed:
                    continue
                try:
                    restart = session.run(engine, session.jobs[job.restart]).s
                    if engine == "ours":
                        solver, _, _ = ours_process(path, equations, restart, scratch / "ours")
                        times[engine].append(solver)
                        steps[engine] = _count_steps(scratch / "ours" / f"b.{path.name[2:]}")
                    else:
                        r = run_auto(path, equations, restart=restart, timeout=RUN_TIMEOUT,
                                     workdir=scratch / "auto", name=path.name[2:])
                        times[engine].append(r.solver_seconds)
                        steps[engine] = _count_steps(r.b)
                except (CompareError, AbhvAutoError) as exc:
                    failed[engine] = str(exc)
        for engine in engines:
            if engine in failed:
                row[engine + "_error"] = failed[engine]
                continue
            solver = statistics.median(times[engine])
            row[engine] = {"solver_seconds": solver, "steps": steps[engine],
                           "per_step": solver / steps[engine], "runs": times[engine]}
        rows.append(row)
    out = {"job": SCALING_JOB, "nmx": SCALING_NMX, "limit_400_over_25": SCALING_LIMIT,
           "rows": rows, "ratio_400_over_25": {}}
    for engine in ("ours", "auto"):
        if all(engine in r for r in rows):
            first, last = rows[0][engine]["per_step"], rows[-1][engine]["per_step"]
            out["ratio_400_over_25"][engine] = last / first if first else None
    return out


def _fmt(x: Optional[float], spec: str = "9.4f") -> str:
    width = spec.split(".")[0]
    return f"{x:{spec}}" if x is not None else "-".rjust(int(width) if width else 1)


def format_table(report: dict) -> str:
    head = (f"{'job':<10}{'ours solver':>12}{'AUTO solver':>12}{'ratio':>8}   "
            f"{'ours proc':>10}{'AUTO exe':>10}{'over':>8}   {'AUTO omp':>9}{'ratio':>7}")
    lines = [head, "-" * len(head)]
    for r in report["runs"]:
        if r.get("skipped") or r.get("error"):
            why = f"skipped: {r['skipped']}" if r.get("skipped") else "failed: " + r["error"].splitlines()[0]
            lines.append(f"{r['job']:<10}  {why}")
            continue
        lines.append(f"{r['job']:<10}{_fmt(r['ours']['solver_median'], '12.4f')}"
                     f"{_fmt(r['auto']['solver_median'], '12.4f')}{_fmt(r['ratio_solver'], '8.2f')}   "
                     f"{_fmt(r['ours']['e2e_median'], '10.4f')}{_fmt(r['auto']['e2e_median'], '10.4f')}"
                     f"{_fmt(r['e2e_over_bare_exe'], '8.2f')}   {_fmt(r['auto_omp']['solver_median'], '9.4f')}"
                     f"{_fmt(r['ratio_solver_omp'], '7.2f')}")
    lines.append(f"(seconds, medians of {report['repeat']} alternating runs, "
                 f"{short_repeat(report['repeat'])} for jobs under {SHORT_JOB:g} s; ratio = ours / AUTO; AUTO "
                 f"single-threaded (OMP_NUM_THREADS={AUTO_THREADS}), 'AUTO omp' = its solver time "
                 f"with OpenMP on all {report['machine']['cpus']} cores, for reference; 'ours proc' "
                 f"/ 'AUTO exe' = our whole Python process over AUTO's bare executable, information "
                 f"only: the user's choice is measured against AUTO's Python driver below)")
    sc = report.get("ntst_scaling")
    if sc:
        lines += ["", f"{sc['job']} cost per continuation step (NMX = {sc['nmx']}, solver time / steps):",
                  f"{'NTST':>6}{'ours [ms/step]':>16}{'steps':>7}{'AUTO [ms/step]':>16}{'steps':>7}{'ratio':>8}"]
        for row in sc["rows"]:
            o, a = row.get("ours"), row.get("auto")
            lines.append(f"{row['ntst']:>6}{_fmt(o and 1e3 * o['per_step'], '16.3f')}"
                         f"{(o or {}).get('steps', '-'):>7}{_fmt(a and 1e3 * a['per_step'], '16.3f')}"
                         f"{(a or {}).get('steps', '-'):>7}"
                         f"{_fmt(_ratio(o and o['per_step'], a and a['per_step']), '8.2f')}")
        rat = sc["ratio_400_over_25"]
        lo, hi = sc["rows"][0]["ntst"], sc["rows"][-1]["ntst"]
        lines.append(f"cost({hi})/cost({lo}): ours {_fmt(rat.get('ours'), '.2f')}, AUTO "
                     f"{_fmt(rat.get('auto'), '.2f')} (target for ours <= {sc['limit_400_over_25']:g}; "
                     f"linear = 16)")
    if report.get("isolation"):
        from .bench_isolation import format_rows
        lines += format_rows(report["isolation"])
    lines.append(bench_e2e.format_tables(report))
    lines.append(summary_line(report))
    return "\n".join(lines)


def summary(report: dict) -> dict:
    """The headline ratios (ours / AUTO; <= 1 means ours is faster)."""
    solver = {r["job"]: r["ratio_solver"] for r in report["runs"] if r.get("ratio_solver")}
    cl = report.get("e2e_clui") or {}
    fam = report.get("ndim_family") or {}
    fam_ratios = {}
    for row in fam.get("rows", []):
        for stage in ("equilibria", "periodic"):
            r = row.get(stage)
            if r and r.get("ratio_solver") is not None:
                fam_ratios[f"{stage}_ndim{row['ndim']}"] = r["ratio_solver"]
    return {"ratio_solver": solver,
            "ratio_solver_max": max(solver.values(), default=None),
            "ratio_e2e_clui": {"cli_max": cl.get("max_ratio_cli"), "api_max": cl.get("max_ratio_api")},
            "ratio_new_model": (report.get("new_model") or {}).get("ratio_new_model"),
            "ratio_ndim_family": fam_ratios,
            "ratio_ndim_family_max": max(fam_ratios.values(), default=None)}


def summary_line(report: dict) -> str:
    s = report.get("summary") or summary(report)
    over = [k for k, v in s["ratio_solver"].items() if v > 1.0]
    return ("\nheadline (ours / AUTO): solver max " + _fmt(s["ratio_solver_max"], ".2f")
            + (f" (over 1: {', '.join(over)})" if over else "")
            + f"; whole process vs AUTO's Python driver: CLI max {_fmt(s['ratio_e2e_clui']['cli_max'], '.2f')}"
            f", API max {_fmt(s['ratio_e2e_clui']['api_max'], '.2f')}; new model "
            f"{_fmt(s['ratio_new_model'], '.2f')}; NDIM family max {_fmt(s['ratio_ndim_family_max'], '.2f')}")


def run_bench(out_json: Path, repeat: int = 5, only: Optional[List[str]] = None,
              scaling: bool = True, e2e: bool = True, family: bool = True, log=print) -> dict:
    """Benchmark every job (or ``only`` these), write ``out_json``, return the report."""
    if repeat < 1:
        raise CompareError(f"--repeat must be >= 1, got {repeat}")
    if not auto07p.ensure_installed():
        raise CompareError(auto07p.unavailable_reason() or "stock AUTO-07p unavailable")
    reason = ours_unavailable_reason()
    if reason:
        log(f"bench: ours not timed: {reason}")
    ours_ok = reason is None
    job_list = [j for j in jobs() if not only or j.name in only]
    tmp = Path(tempfile.mkdtemp(prefix="abhv-bench-"))
    report = {"repeat": repeat, "date": time.strftime("%Y-%m-%d %H:%M:%S"),
              "auto_threads": AUTO_THREADS,
              "machine": {"platform": platform.platform(), "python": platform.python_version(),
                          "cpus": os.cpu_count(), "processor": platform.processor()},
              "load_average": list(os.getloadavg()), "ours_unavailable": reason, "runs": []}
    try:
        session = Session(tmp / "warm", jobs(), timeout=RUN_TIMEOUT)
        entries, benches = [], []
        for job in job_list:   # warm-up: builds, restart files
            entry = {"job": job.name, "constants": str(job.constants)}
            entries.append(entry)
            try:
                for engine in (("ours", "auto") if ours_ok else ("auto",)):
                    session.run(engine, job)
                benches.append(JobBench(session, job, tmp / "runs", ours_ok))
            except SkipJob as exc:
                entry["skipped"] = str(exc)
                log(f"bench: {job.name}: skipped: {exc}")
            except (CompareError, AbhvAutoError) as exc:
                entry["error"] = str(exc)
                log(f"bench: {job.name}: FAILED: {exc}")
        bench_rounds(benches, repeat)
        by_name = {b.job.name: b for b in benches}
        for entry in entries:
            report["runs"].append(entry)
            b = by_name.get(entry["job"])
            if b is None:
                continue
            if b.error is not None:
                entry["error"] = b.error
                log(f"bench: {entry['job']}: FAILED: {b.error}")
                continue
            job, t = b.job, b.timings
            for engine in ("ours", "auto", "auto_omp"):
                entry[engine] = {"solver": t[engine].solver, "e2e": t[engine].e2e,
                                 "solver_median": t[engine].median("solver"),
                                 "e2e_median": t[engine].median("e2e")}
            entry["ratio_solver"] = _ratio(entry["ours"]["solver_median"], entry["auto"]["solver_median"])
            entry["e2e_over_bare_exe"] = _ratio(entry["ours"]["e2e_median"], entry["auto"]["e2e_median"])
            entry["ratio_solver_omp"] = _ratio(entry["ours"]["solver_median"],
                                               entry["auto_omp"]["solver_median"])
            log(f"bench: {job.name}: solver ours/AUTO {_fmt(entry['ratio_solver'], '.2f')}, "
                f"process vs AUTO's bare executable {_fmt(entry['e2e_over_bare_exe'], '.2f')}")
        if scaling and SCALING_JOB in session.jobs and session.jobs[SCALING_JOB].constants.is_file():
            scratch = tmp / "scaling"
            scratch.mkdir(parents=True, exist_ok=True)
            report["ntst_scaling"] = ntst_scaling(session, repeat, scratch, ours_ok)
        if ours_ok:
            from .bench_isolation import isolation_overhead
            report["isolation"] = isolation_overhead(repeat, log=log)
        if ours_ok and e2e:
            report["e2e_clui"] = bench_e2e.e2e_clui(session, tmp / "clui", repeat, log=log)
            report["new_model"] = bench_e2e.new_model(session, tmp / "new", repeat, log=log)
        if ours_ok and family:
            report["ndim_family"] = bench_e2e.ndim_family(tmp / "family", repeat, log=log)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    out_json = Path(out_json)
    out_json.parent.mkdir(parents=True, exist_ok=True)
    report["summary"] = summary(report)
    report["load_average_end"] = list(os.getloadavg())
    report["table"] = format_table(report)
    out_json.write_text(json.dumps(report, indent=1))
    return report


def main(args) -> int:
    """`abhv-auto bench --out out/bench.json --repeat 5` (args.out, args.repeat; optional
    args.only: comma-separated job names)."""
    only = getattr(args, "only", None)
    if isinstance(only, str):
        only = [s for s in only.split(",") if s]
    parts = getattr(args, "parts", None)
    parts = set(parts.split(",")) if isinstance(parts, str) and parts else None
    want = (lambda p: parts is None or p in parts)
    report = run_bench(Path(args.out), int(args.repeat), only=only, scaling=want("scaling"),
                       e2e=want("e2e"), family=want("family"), log=print)
    print(report["table"])
    print(f"bench: wrote {args.out}")
    return 0
