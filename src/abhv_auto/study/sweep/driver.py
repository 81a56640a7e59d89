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

import contextlib
import logging
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Union

from .preflight import check_study
from .spec import Study, StudyError, load_study
from .store import Store
from .task import run_variant

#: a Dask task that has not answered this long past its variant's timeout is written off
#: (the kernel runs of a variant are killed at the timeout; this catches the rest)
TIMEOUT_GRACE = 60.0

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

    @property
    def exit_code(self) -> int:
        """The CLI's exit status: 1 when the study has variants and none of them is ok
        (or MX: it computed, and ended at NMX), else 0."""
        n = len(self.variants)
        return 1 if n and not self.variants["status"].isin(["ok", "MX"]).any() else 0

    def dropped(self) -> Dict[str, list]:
        """{reason: [variant ids]} of the failed variants (what the statistics leave out)."""
        out: Dict[str, list] = {}
        failed = self.variants[self.variants["status"] == "failed"]
        for r in failed.itertuples():
            reason = getattr(r, "reason", "") or "error"
            out.setdefault(str(reason), []).append(r.variant)
        return out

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
        dropped = self.dropped()
        if dropped:
            lines.append("  dropped from the statistics: " + "; ".join(
                f"{len(v)} {k} ({', '.join(v[:6])}{', ...' if len(v) > 6 else ''})"
                for k, v in sorted(dropped.items(), key=lambda kv: -len(kv[1]))))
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
    with _workers_ignore_sigint():
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            dashboard_address=":0", silence_logs=logging.ERROR,
                            env={"PYTHONPATH": path, "OMP_NUM_THREADS": "1",
                                 "OPENBLAS_NUM_THREADS": "1"})


@contextlib.contextmanager
def _workers_ignore_sigint():
    """Worker processes started inside inherit SIGINT ignored (a Python started with
    SIGINT ignored keeps it so): Ctrl-C at the terminal reaches the whole process group,
    and the workers would each print a KeyboardInterrupt traceback.  This process alone
    handles it and closes the cluster, which ends them quietly."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="variant", file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, leave=True)


def _failed_outcome(v, message: str, reason: str) -> Dict[str, Any]:
    return {"variant": v.id, "values": v.as_dict(), "status": "failed", "reason": reason,
            "message": message, "rows": [], "extra": {}, "seconds": math.nan}


def _collect(client, futures: Dict[Any, Any], vt: Optional[float]):
    """(variant, outcome) as the tasks finish.  When none finishes for the variant
    timeout plus TIMEOUT_GRACE, the unfinished ones are written off as failed rows
    (and cancelled) instead of stalling the study."""
    from distributed import wait
    pending = set(futures)
    patience = None if not vt else vt + TIMEOUT_GRACE
    while pending:
        try:
            done, pending = wait(pending, timeout=patience, return_when="FIRST_COMPLETED")
        except Exception as exc:  # distributed.TimeoutError (a TimeoutError subclass)
            if not isinstance(exc, TimeoutError) and "Timeout" not in type(exc).__name__:
                raise
            for fut in pending:
                fut.cancel()
                yield futures[fut], _failed_outcome(
                    futures[fut], f"timeout: no result from its worker within {patience:g} s "
                    f"(the variant timeout {vt:g} s + {TIMEOUT_GRACE:g} s)", "timeout")
            return
        for fut in done:
            v = futures[fut]
            try:
                outcome = fut.result()
            except Exception as exc:  # the task itself died (KilledWorker, ...)
                outcome = _failed_outcome(v, f"{type(exc).__name__}: {exc}".splitlines()[0],
                                          "crash" if "Killed" in type(exc).__name__ else "error")
            yield v, outcome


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
          limit: Optional[int] = None, progress: bool = True,
          timeout: Optional[float] = None) -> SweepResult:
    """Run every variant of `study` (a Study or a TOML path); see the module docstring.

    client: None (a LocalCluster of `workers` processes, closed at the end), a
    distributed.Client, a scheduler address, or 'serial'.  resume: keep what
    `outdir` holds of this study and run only the missing variants.  limit:
    run at most this many new variants in this call (the rest stay missing).
    timeout: seconds per variant (default: the study's 'timeout', 600 s unless set); a
    variant that takes longer is a failed row with reason 'timeout'.
    A configuration error (a missing or broken constants or equations file, a bad
    restart selection) raises StudyError before any variant runs.
    KeyboardInterrupt: the finished variants stay on disk; the exception carries
    the partial SweepResult as `.result`.
    """
    t0 = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study)
    if limit is not None and limit < 0:
        raise StudyError("limit must be >= 0")
    if timeout is not None and not (isinstance(timeout, (int, float)) and timeout > 0):
        raise StudyError(f"timeout must be a positive number of seconds, not {timeout!r}")
    check_study(study)       # a configuration error is one line, before any variant runs
    for w in study.warnings():
        print(f"abhv-auto: warning: {w}", file=sys.stderr)
    vt = study.timeout if timeout is None else float(timeout)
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
                store.add(run_variant(study, v, out, vt))
                computed += 1
                bar.update(1)
        elif todo:
            from distributed import Client
            if client is None:
                own_cluster = local_cluster(workers)
                client = own_client = Client(own_cluster)
            elif isinstance(client, str):
                client = own_client = Client(client, timeout="20s")
            futures = {client.submit(run_variant, study, v, out, vt, pure=False,
                                     key=f"abhv-sweep-{study.name}-{v.id}-{os.getpid()}-{t0:.0f}"): v
                       for v in todo}
            for v, outcome in _collect(client, futures, vt):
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
