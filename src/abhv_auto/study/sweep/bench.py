"""Benchmark of the study layer (part of `make bench`, not a test): a 40-variant
study on 1 and on 2 Dask workers of this machine, and the same variants in a
plain loop, to give the speed-up and Dask's overhead per variant.  Merged into
out/bench.json under the key "sweep".

    python -m abhv_auto.study.sweep.bench --out out/bench.json
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from .driver import local_cluster, sweep
from .spec import Study

N_VARIANTS = 40


def bench_study(n: int = N_VARIANTS) -> Study:
    """Case 2 (equilibria in delta_e, then in phi) at n throttle settings: one model,
    so the workers time runs, not compiles."""
    import numpy as np
    return Study(name="bench", base="case2", nominal=False,
                 grid={"phi": [float(x) for x in np.linspace(0.27, 0.6, n)]})


def _timed(study: Study, client, workdir: Path) -> float:
    t0 = time.perf_counter()
    res = sweep(study, client, outdir=workdir / f"o{time.perf_counter_ns()}", progress=False)
    dt = time.perf_counter() - t0
    bad = res.variants[res.variants["status"] == "failed"]
    if len(bad) == len(res.variants):
        raise RuntimeError(f"every bench variant failed: {bad['message'].iloc[0]}")
    return dt


def run_bench(repeat: int = 3, n: int = N_VARIANTS) -> dict:
    from distributed import Client
    study = bench_study(n)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        sweep(bench_study(2), "serial", outdir=work / "warm", progress=False)  # build once
        loop = [_timed(study, "serial", work) for _ in range(repeat)]
        times = {}
        start = {}
        for w in (1, 2):
            t0 = time.perf_counter()
            cluster = local_cluster(w)
            client = Client(cluster)
            start[w] = time.perf_counter() - t0
            try:
                _timed(bench_study(2 * w), client, work)    # each worker loads the model
                times[w] = [_timed(study, client, work) for _ in range(repeat)]
            finally:
                client.close()
                cluster.close()
    med = {k: statistics.median(v) for k, v in times.items()}
    t_loop = statistics.median(loop)
    return {
        "variants": n, "repeat": repeat, "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "date": time.strftime("%Y-%m-%d"),
        "loop_s": t_loop, "dask_1_worker_s": med[1], "dask_2_workers_s": med[2],
        "speedup_2_vs_1": med[1] / med[2],
        "dask_overhead_per_variant_s": (med[1] - t_loop) / n,
        "cluster_start_s": start,
        "note": "medians; the loop runs the same variants in one process without Dask; "
                "cluster start-up is not part of the study times",
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/bench.json", help="bench.json to merge into")
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (median)")
    a = ap.parse_args(argv)
    r = run_bench(a.repeat)
    out = Path(a.out)
    data = {}
    if out.exists():
        try:
            data = json.loads(out.read_text())
        except ValueError:
            data = {}
    data["sweep"] = r
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=1) + "\n")
    print(f"sweep bench: {r['variants']} variants, loop {r['loop_s']:.2f} s, Dask 1 worker "
          f"{r['dask_1_worker_s']:.2f} s, 2 workers {r['dask_2_workers_s']:.2f} s: speed-up "
          f"{r['speedup_2_vs_1']:.2f}x, overhead {1e3 * r['dask_overhead_per_variant_s']:.1f} "
          f"ms/variant -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
