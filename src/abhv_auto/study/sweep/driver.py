"""`sweep()`: every variant of a study as a task on dask.distributed.

The default needs no set-up: a LocalCluster of worker processes on this
machine (one thread each: the kernel runs under the GIL's callbacks, so
processes are what run in parallel).  Pass a `distributed.Client`, or a
scheduler address ('tcp://host:8786'), to use an existing cluster; its
workers need this package installed (and a C compiler, they build models).
`client='serial'` runs the variants in this process, one after the other.

Results arrive as the tasks finish and go straight to disk (store.py), so an
interrupted study, or one that lost its client, resumes with `resume=True`
and recomputes only the variants without a status row.  A worker that dies
mid-task is replaced and its task rescheduled by Dask; a task that kills
workers repeatedly becomes a failed row.
"""
from __future__ import annotations

import logging
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Union

from .spec import Study, StudyError, load_study
from .store import Store
from .task import run_variant

__all__ = ["sweep", "SweepResult", "local_cluster"]


@dataclass
class SweepResult:
    """The study's tables (pandas DataFrames) and where they are on disk.

    points: one row per variant x labelled point; variants: one row per variant
    (status 'ok' | 'MX' | 'failed', message, seconds); extras: per-variant data
    such as EBA schedules; computed/skipped: variants run now / found done.
    """
    study: Study
    points: Any
    variants: Any
    extras: Dict[str, dict]
    paths: Dict[str, Path]
    computed: int
    skipped: int
    seconds: float
    figures: list = field(default_factory=list)

    def failed(self):
        return self.variants[self.variants["status"] != "ok"]

    def summary(self) -> str:
        n = len(self.variants)
        counts = self.variants["status"].value_counts().to_dict() if n else {}
        lines = [f"study {self.study.name!r}: {n} variants ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))}),"
                 f" {len(self.points)} labelled points; computed {self.computed}, resumed "
                 f"{self.skipped}, {self.seconds:.1f} s"]
        for name, d in self.study.distributions.items():
            lines.append(f"  {name} ~ {d.describe()}")
        for name, vals in self.study.grid.items():
            lines.append(f"  {name} on a grid of {len(vals)}: {min(vals):g} .. {max(vals):g}")
        for r in self.failed().head(5).itertuples():
            lines.append(f"  {r.variant}: {r.status}: {r.message}")
        lines.append(f"  tables: {self.paths['points']}, {self.paths['variants']}"
                     + (f" (+ parquet)" if "points_parquet" in self.paths else ""))
        return "\n".join(lines)


def local_cluster(workers: Optional[int] = None):
    """A LocalCluster of `workers` single-threaded processes (default: one per core),
    dashboard off, quiet; workers see this package on their path."""
    from distributed import LocalCluster
    pkg_parent = str(Path(__file__).resolve().parents[3])
    path = os.pathsep.join([pkg_parent] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
    n = workers or os.cpu_count() or 1
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                        dashboard_address=":0", silence_logs=logging.ERROR,
                        env={"PYTHONPATH": path, "OMP_NUM_THREADS": "1",
                             "OPENBLAS_NUM_THREADS": "1"})


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="variant", file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, leave=True)


def _finish(store: Store, study: Study, computed: int, skipped: int, t0: float,
            parquet: bool) -> SweepResult:
    store.close()
    points, variants = store.tables()
    paths = dict(store.paths)
    if parquet:
        paths.update(store.write_parquet(points, variants))
    return SweepResult(study, points, variants, store.extras(), paths, computed, skipped,
                       time.perf_counter() - t0)


def sweep(study: Union[Study, str, os.PathLike], client=None, *, workers: Optional[int] = None,
          outdir: Union[str, os.PathLike] = "out/sweep", resume: bool = False,
          limit: Optional[int] = None, progress: bool = True) -> SweepResult:
    """Run every variant of `study` (a Study or a TOML path); see the module docstring.

    client: None (a LocalCluster of `workers` processes, closed at the end), a
    distributed.Client, a scheduler address, or 'serial'.  resume: keep what
    `outdir` holds of this study and run only the missing variants.  limit:
    run at most this many new variants in this call (the rest stay missing).
    KeyboardInterrupt: the finished variants stay on disk; the exception carries
    the partial SweepResult as `.result`.
    """
    t0 = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study)
    if limit is not None and limit < 0:
        raise StudyError("limit must be >= 0")
    store = Store(Path(outdir), study, resume=resume)
    todo = [v for v in study.variants() if v.id not in store.done]
    skipped = len(study.variants()) - len(todo)
    if limit is not None:
        todo = todo[:limit]
    out = str(Path(outdir).resolve())
    computed = 0
    bar = _progress(len(todo), study.name, progress)
    own_cluster = own_client = None
    try:
        if client == "serial":
            for v in todo:
                store.add(run_variant(study, v, out))
                computed += 1
                bar.update(1)
        elif todo:
            from distributed import Client, as_completed
            if client is None:
                own_cluster = local_cluster(workers)
                client = own_client = Client(own_cluster)
            elif isinstance(client, str):
                client = own_client = Client(client, timeout="20s")
            futures = {client.submit(run_variant, study, v, out, pure=False,
                                     key=f"abhv-sweep-{study.name}-{v.id}-{os.getpid()}-{t0:.0f}"): v
                       for v in todo}
            for fut in as_completed(futures):
                v = futures[fut]
                try:
                    outcome = fut.result()
                except Exception as exc:  # the task itself died (KilledWorker, ...)
                    outcome = {"variant": v.id, "values": v.as_dict(), "status": "failed",
                               "message": f"{type(exc).__name__}: {exc}".splitlines()[0],
                               "rows": [], "extra": {}, "seconds": math.nan}
                store.add(outcome)
                computed += 1
                bar.update(1)
    except KeyboardInterrupt as exc:
        bar.close()
        computed = len(store.done) - skipped   # what reached the disk, the last one included
        exc.result = _finish(store, study, computed, skipped, t0, parquet=False)
        print(f"abhv-auto: sweep interrupted: {computed} variants finished now, kept in "
              f"{store.dir} (resume with --resume)", file=sys.stderr)
        raise
    finally:
        bar.close()
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()
    return _finish(store, study, computed, skipped, t0, parquet=True)
