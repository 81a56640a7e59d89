"""What crash isolation costs per run (issue 12), for `make bench`.

The same run with `isolate=True` (the default: the kernel and the user code
in a forked child, points streamed back) and `isolate=False` (in-process),
alternately, `repeat` times each after a warm-up; the overhead is the
difference of the medians, per run and per accepted point.  Two sizes: the
ab example (a short AE run, where the fork dominates) and the paper's Case 1
(a long ABHV run, where streaming the points dominates).
"""
from __future__ import annotations

import os
import resource
import statistics
import tempfile
import time
from pathlib import Path
from typing import Dict, List

from ..engine import isolation
from ..engine.build import load_equations
from ..engine.runner import run

_REPO = Path(__file__).resolve().parents[3]
AB_CONSTANTS = ("NDIM=2, IPS=1, ICP=[1], NMX=150, NPR=50, RL1=0.15, DS=0.01, DSMAX=0.05, "
                "UZR={1: 0.1}")


def _jobs():
    yield "ab", AB_CONSTANTS, load_equations(_REPO / "examples" / "ab.c")
    case1a = _REPO / "constants" / "c.case1a"
    if case1a.is_file():
        yield "case1a", case1a, None


def _time(constants, eq, out: Path, isolate: bool) -> tuple:
    forks: List[float] = []
    real = isolation.run_isolated

    def timed(*a, **k):
        o = real(*a, **k)
        forks.append(o.fork_seconds)
        return o
    isolation.run_isolated = timed
    try:
        c0 = _cpu()
        t0 = time.perf_counter()
        res = run(constants, eq, outdir=out, name="iso", isolate=isolate)
        wall = time.perf_counter() - t0
        cpu = _cpu() - c0
    finally:
        isolation.run_isolated = real
    return wall, len(res.points), (forks[0] if forks else None), cpu


def _cpu() -> float:
    """CPU seconds of this process and its reaped children: steadier than wall time
    on a loaded machine, and it counts the child's work too."""
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def isolation_overhead(repeat: int = 5, log=print) -> Dict:
    rows = []
    with tempfile.TemporaryDirectory(prefix="abhv-bench-iso-") as tmp:
        out = Path(tmp)
        for name, constants, eq in _jobs():
            _time(constants, eq, out, True)    # warm-up: builds, caches
            _time(constants, eq, out, False)
            iso, inproc, forks, iso_cpu, inproc_cpu = [], [], [], [], []
            npoints = 0
            for _ in range(max(1, repeat)):
                w, npoints, f, c = _time(constants, eq, out, True)
                iso.append(w)
                iso_cpu.append(c)
                forks.append(f)
                w, _, _, c = _time(constants, eq, out, False)
                inproc.append(w)
                inproc_cpu.append(c)
            mi, mp = statistics.median(iso), statistics.median(inproc)
            ci, cp = statistics.median(iso_cpu), statistics.median(inproc_cpu)
            row = {"job": name, "points": npoints, "isolated_s": iso, "in_process_s": inproc,
                   "isolated_median_s": mi, "in_process_median_s": mp,
                   "overhead_per_run_s": mi - mp,
                   "overhead_per_point_s": (mi - mp) / npoints if npoints else None,
                   "fork_median_s": statistics.median(forks),
                   "isolated_cpu_median_s": ci, "in_process_cpu_median_s": cp,
                   "cpu_overhead_per_run_s": ci - cp,
                   "load_average": list(os.getloadavg())}
            rows.append(row)
            log(f"bench: isolation {name}: {1e3 * (mi - mp):.1f} ms wall, "
                f"{1e3 * (ci - cp):.1f} ms CPU per run ({npoints} points; fork "
                f"{1e3 * row['fork_median_s']:.1f} ms)")
    return {"repeat": repeat, "rows": rows}


def format_rows(iso: Dict) -> List[str]:
    lines = ["", "crash isolation (run isolate=True vs isolate=False, medians):",
             f"{'job':<10}{'points':>7}{'isolated':>10}{'in-proc':>10}{'overhead':>10}"
             f"{'per point':>11}{'fork':>8}{'CPU overhead':>14}"]
    for r in iso["rows"]:
        lines.append(f"{r['job']:<10}{r['points']:>7}{r['isolated_median_s']:>10.4f}"
                     f"{r['in_process_median_s']:>10.4f}{r['overhead_per_run_s']:>10.4f}"
                     f"{1e6 * (r['overhead_per_point_s'] or 0):>9.1f}us"
                     f"{1e3 * r['fork_median_s']:>6.1f}ms"
                     f"{1e3 * r['cpu_overhead_per_run_s']:>12.1f}ms")
    lines.append("(seconds of wall time unless marked; CPU = this process and the child, "
                 "user + system)")
    return lines
