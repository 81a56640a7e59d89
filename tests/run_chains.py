"""Chains of runs for the loci tests: each constants file restarts from the one before
(as AUTO's two-run loci need), on our engine and on the stock AUTO-07p."""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Dict, Iterable, Optional

from abhv_auto.engine.runner import run
from abhv_auto.oracle import auto07p

EX = Path(__file__).resolve().parents[1] / "examples"


def ours(stem: str, equations: Path, ks: Iterable[int], out: Path) -> dict:
    """{k: Result} of examples/c.STEM.k, each restarting from the previous one."""
    prev = None
    runs = {}
    for k in ks:
        runs[k] = prev = run(EX / f"c.{stem}.{k}", equations, restart=prev, outdir=out)
    return runs


class _Files:
    def __init__(self, folder: Path, name: str):
        self.b, self.s = folder / f"b.{name}", folder / f"s.{name}"


def auto(stem: str, equations: Path, chain: Dict[int, Optional[int]], out: Path) -> dict:
    """{k: files (.b, .s)} of the stock AUTO-07p running c.STEM.k from the s. file of
    chain[k] (None: from stpnt), each run kept in out/STEM.k."""
    runs: dict = {}
    for k, prev in chain.items():
        r = auto07p.run(EX / f"c.{stem}.{k}", equations, name=f"{stem}.{k}",
                        restart=None if prev is None else runs[prev].s)
        dst = out / f"{stem}.{k}"
        shutil.copytree(r.rundir, dst)
        shutil.rmtree(r.rundir, ignore_errors=True)
        runs[k] = _Files(dst, f"{stem}.{k}")
    return runs
