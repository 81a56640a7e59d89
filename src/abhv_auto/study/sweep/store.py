"""The study's table on disk, written as results arrive, so an interrupted study
keeps everything it finished and `resume` recomputes only what is missing.

Files in the output folder:
  study.json     the study's identity (content hash, variant count)
  points.csv     one row per variant x labelled point
  variants.csv   one row per finished variant (status, message, seconds, values)
  extra.jsonl    per-variant extras (e.g. the EBA schedule nodes)
  points.parquet, variants.parquet   the same tables, written at the end

A variant counts as done once its variants.csv row is written; that row is
written after its point rows, so a variant cut short by a crash has no status
row and its stray point rows are dropped on resume.
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .spec import Study, StudyError
from .task import POINT_COLUMNS, VEHICLE_COLUMNS

__all__ = ["Store"]

VARIANT_COLUMNS = ["variant", "status", "reason", "message", "seconds", "n_points"]


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float) and math.isnan(v):
        return ""
    return v


class Store:
    def __init__(self, outdir: Path, study: Study, *, resume: bool):
        self.dir = Path(outdir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.study = study
        self.varied = sorted({n for v in study.variants() for n, _ in v.values})
        self.point_columns = (["variant"] + self.varied + POINT_COLUMNS
                              + (VEHICLE_COLUMNS if study.is_vehicle else []))
        self.variant_columns = VARIANT_COLUMNS + self.varied
        self.paths = {k: self.dir / f for k, f in (("study", "study.json"), ("points", "points.csv"),
                                                   ("variants", "variants.csv"),
                                                   ("extra", "extra.jsonl"))}
        ident = {"name": study.name, "hash": study.content_hash(),
                 "variants": len(study.variants())}
        self.done: Dict[str, str] = {}
        if resume and self.paths["study"].exists():
            old = json.loads(self.paths["study"].read_text())
            if old.get("hash") != ident["hash"]:
                raise StudyError(f"{self.dir}: holds results of a different study "
                                 f"({old.get('name')!r}, hash {old.get('hash')}); --resume "
                                 "needs the same study file (or use another --out)")
            self._load_done()
        else:
            for p in self.paths.values():
                if p.exists():
                    p.unlink()
        self.paths["study"].write_text(json.dumps(ident, indent=1) + "\n")
        self._open()

    # -------------------------------------------------------------- resume
    def _load_done(self) -> None:
        p = self.paths["variants"]
        if p.exists():
            with open(p, newline="") as f:
                for row in csv.DictReader(f):
                    if row.get("variant") and row.get("status"):
                        self.done[row["variant"]] = row["status"]
        # drop rows of variants that never finished (cut by a crash or an interrupt)
        pts = self.paths["points"]
        if pts.exists():
            with open(pts, newline="") as f:
                rows = [r for r in csv.DictReader(f) if r.get("variant") in self.done]
            self._rewrite(pts, self.point_columns, rows)
        ex = self.paths["extra"]
        if ex.exists():
            keep = []
            for line in ex.read_text().splitlines():
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue  # a line cut by the interruption
                if rec.get("variant") in self.done:
                    keep.append(line)
            ex.write_text("".join(k + "\n" for k in keep))
        self._rewrite(self.paths["variants"], self.variant_columns,
                      self._read(self.paths["variants"]))

    @staticmethod
    def _read(path: Path) -> List[dict]:
        if not path.exists():
            return []
        with open(path, newline="") as f:
            return [r for r in csv.DictReader(f) if r.get("variant") and r.get("status", "x")]

    @staticmethod
    def _rewrite(path: Path, columns: Sequence[str], rows: List[dict]) -> None:
        tmp = path.with_suffix(".tmp")
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, columns, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
        os.replace(tmp, path)

    # -------------------------------------------------------------- writing
    def _open(self) -> None:
        def writer(key, columns):
            path = self.paths[key]
            new = not path.exists() or path.stat().st_size == 0
            fh = open(path, "a", newline="")
            w = csv.DictWriter(fh, columns, extrasaction="ignore")
            if new:
                w.writeheader()
                fh.flush()
            return fh, w
        self._pf, self._pw = writer("points", self.point_columns)
        self._vf, self._vw = writer("variants", self.variant_columns)
        self._ef = open(self.paths["extra"], "a")

    def add(self, outcome: Dict[str, Any]) -> None:
        """Write one finished variant: its points, extras, then its status row."""
        vid, values = outcome["variant"], outcome["values"]
        for r in outcome["rows"]:
            self._pw.writerow({k: _cell(v) for k, v in {"variant": vid, **values, **r}.items()})
        self._pf.flush()
        if outcome.get("extra"):
            self._ef.write(json.dumps({"variant": vid, **outcome["extra"]}) + "\n")
            self._ef.flush()
        self._vw.writerow({"variant": vid, "status": outcome["status"],
                           "reason": outcome.get("reason", ""),
                           "message": outcome["message"].splitlines()[0] if outcome["message"] else "",
                           "seconds": f"{outcome.get('seconds', math.nan):.4f}",
                           "n_points": len(outcome["rows"]), **values})
        self._vf.flush()
        os.fsync(self._vf.fileno())
        self.done[vid] = outcome["status"]

    def close(self) -> None:
        for fh in (self._pf, self._vf, self._ef):
            if not fh.closed:
                fh.close()

    # -------------------------------------------------------------- reading
    def tables(self):
        """(points, variants) as pandas DataFrames, ordered by variant."""
        import pandas as pd
        order = {v.id: k for k, v in enumerate(self.study.variants())}
        pts = pd.read_csv(self.paths["points"])
        var = pd.read_csv(self.paths["variants"], dtype={"message": str, "status": str,
                                                          "reason": str})
        var["message"] = var["message"].fillna("")
        if "reason" in var:
            var["reason"] = var["reason"].fillna("").astype(str)

        pts, var = (df.assign(_o=df["variant"].map(order)).sort_values("_o", kind="stable")
                    .drop(columns="_o").reset_index(drop=True) if len(df) else df
                    for df in (pts, var))
        if "stable" in pts:
            pts["stable"] = pts["stable"].map({True: True, False: False, "True": True,
                                               "False": False})
        return pts, var

    def extras(self) -> Dict[str, dict]:
        out = {}
        p = self.paths["extra"]
        if p.exists():
            for line in p.read_text().splitlines():
                try:
                    rec = json.loads(line)
                except ValueError:
                    continue
                out[rec.pop("variant")] = rec
        return out

    def write_parquet(self, points, variants) -> Dict[str, Path]:
        paths = {"points_parquet": self.dir / "points.parquet",
                 "variants_parquet": self.dir / "variants.parquet"}
        points.to_parquet(paths["points_parquet"], index=False)
        variants.to_parquet(paths["variants_parquet"], index=False)
        return paths
