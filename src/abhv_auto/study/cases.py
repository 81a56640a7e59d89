"""The paper's continuation cases as runs of shipped constants files.

Each case is a short list of AUTO runs (constants file + where it restarts
from), run in dependency order by `run_cases`, which then draws the
diagrams and the summary table of every labelled point.

    Case 1  delta_e continuation at phi = 0.268, both directions     c.case1a, c.case1b
    Case 2  phi continuation at delta_e = 12.5, Hopf -> periodic      c.case2a, c.case2b, c.case2po
    Case 3  phi continuation at delta_e = 8.79 (alpha ~ 0 start)      c.case3a, c.case3b
            and its second branch (the alpha ~ -15.8 deg Case 1 trim)   c.case3s, c.case3c, c.case3d
    Case 4  level flight by EBA (see eba.py)
    Case 5  stability map: fold / Hopf curves in (de, phi) (see stability_map.py)  c.case5a .. h
"""
from __future__ import annotations

import csv
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .restarts import CASE_STARTS

DEG = 180.0 / math.pi


def constants_dir() -> Path:
    return Path(__file__).resolve().parents[3] / "constants"


@dataclass(frozen=True)
class CaseRun:
    name: str                       # constants/c.NAME
    restart: Optional[str] = None   # the run whose s. file it restarts from


CASES = {
    "1": [CaseRun("case1a"), CaseRun("case1b")],
    # the second Case 3 branch starts on the lower Case 1 sheet: c.case3s reaches that
    # trim itself (its second and last UZ), so no label of another run decides the start
    "3": [CaseRun("case3a", "case1a"), CaseRun("case3b", "case1a"),
          CaseRun("case3s"), CaseRun("case3c", "case3s"), CaseRun("case3d", "case3s")],
    "2": [CaseRun("case2a", "case1a"), CaseRun("case2b", "case1a"), CaseRun("case2po", "case2a")],
    # Case 5: fold and Hopf curves in (de, phi) from the special points of Cases 1 and 2
    "5": [CaseRun(n, r) for n, r in (("case5a", "case1a"), ("case5b", "case1a"), ("case5c", "case2a"),
                                     ("case5d", "case2a"), ("case5s", "case1a"), ("case5e", "case5s"),
                                     ("case5f", "case5s"), ("case5g", "case5s"), ("case5h", "case5s"))],
}
ORDER = ["1", "3", "2", "4", "5"]
#: What `run_cases(only=...)` and `abhv-auto cases --only` accept ('model': the model figures).
VALID_ONLY = ("1", "2", "3", "4", "5", "model")


def check_only(only) -> list:
    """The `only` selection as a list of names; ValueError naming the valid ones otherwise."""
    names = [str(s).strip() for s in only]
    bad = [n for n in names if n not in VALID_ONLY]
    if bad or not names:
        raise ValueError(f"unknown case(s) {', '.join(repr(b) for b in bad) or '(none given)'}; "
                         f"valid: {', '.join(VALID_ONLY)} (comma-separated, e.g. 1,3)")
    return names


def _log(msg: str):
    print(msg, flush=True)


def run_case_runs(case: str, outdir: Path, results: dict) -> list:
    """Run the constants files of one case; results maps run name -> Result."""
    from ..engine.runner import run
    done = []
    for cr in CASES[case]:
        if cr.restart and cr.restart not in results:
            raise RuntimeError(f"{cr.name} restarts from {cr.restart}, which has not been run")
        t0 = time.perf_counter()
        n = [0]

        def progress(p, n=n):
            n[0] += 1
            if n[0] % 500 == 0:
                _log(f"    ... {cr.name}: {n[0]} points, {p.type_name or 'at'} PAR={p.par[0]:.4f}")

        # a restart from a chosen Case 1 point (delta_e = 12.5, 8.79) takes it by value,
        # verified unique (restarts.py); the constants' IRS is the same point for the
        # nominal vehicle, for the stock AUTO-07p
        res = run(constants_dir() / f"c.{cr.name}", restart=results.get(cr.restart),
                  restart_at=CASE_STARTS.get(cr.name) if cr.restart else None,
                  outdir=outdir, progress=progress)
        results[cr.name] = res
        kinds = ", ".join(f"{p.type_name}{p.lab}" for p in res.labelled)
        # the run's time without the one-off model generation/compile (reported beside it)
        seconds = time.perf_counter() - t0 - res.build_seconds
        built = f" (+ {res.build_seconds:.1f} s building the model)" if res.build_seconds > 0.5 else ""
        _log(f"  {cr.name}: {len(res.points)} points in {seconds:.2f} s{built}; labels {kinds}")
        done.append(res)
    return done


# ------------------------------------------------------------------ summary
SUMMARY_COLUMNS = ["run", "BR", "PT", "TY", "LAB", "de_deg", "phi", "Ma", "alpha_deg", "theta_deg",
                   "Q_deg_s", "gamma_deg", "stable", "period_s", "inside"]


def _wrap(a: float) -> float:
    """An angle [deg] in (-180, 180], the convention of every table and figure."""
    w = math.fmod(a + 180.0, 360.0)
    w = w + 360.0 if w < 0 else w
    return 180.0 if w == 0.0 else w - 180.0


def inside_text(p, env=None) -> str:
    """'yes' inside the validity envelope (vehicle/envelope.py, paper Table 1), else
    'no:' and the ranges the point (its whole orbit, if periodic) leaves."""
    from ..vehicle.envelope import envelope
    out = (env or envelope()).point_violations(p)
    return "yes" if not out else "no:" + ",".join(out)


def summary_rows(results: dict) -> list:
    from ..vehicle.envelope import envelope
    env = envelope()
    rows = []
    for name, res in results.items():
        for p in res.labelled:
            u = p.u[0] if p.ips != 2 else p.umax
            periodic = p.ips == 2 or p.type_name == "HB"
            # phi from PAR(7) (pvls): PAR(2) for NDIM 4, the state U(5) for the EBA problem.
            # Stability of the augmented EBA system says nothing about the vehicle: left blank.
            rows.append([name, p.ibr, p.ntot, p.type_name, p.lab, p.par[0], p.par[6], u[0],
                         u[1] * DEG, _wrap(u[2] * DEG), u[3] * DEG, _wrap(p.par[3]),
                         "" if p.stable is None or p.ndim != 4 else ("S" if p.stable else "U"),
                         p.par[10] if periodic else float("nan"), inside_text(p, env)])
    return rows


SUMMARY_LEGEND = (
    "Units: angles in deg, Q in deg/s, Ma and phi dimensionless, period in s (the AUTO files keep\n"
    "U(2..4) in rad and rad/s).  Periodic-orbit rows give the maximum over the orbit.\n"
    "Blank 'st': stability not computed, or not the vehicle's (the EBA runs' augmented NDIM 5\n"
    "system).  Blank 'period[s]': an equilibrium (only periodic orbits and HB points have one).\n")


def format_summary(rows: list, legend: bool = True) -> str:
    """The labelled-point table in flight units (see SUMMARY_LEGEND, appended with `legend`)."""
    head = (f"{'run':<9}{'BR':>4}{'PT':>6} {'TY':<3}{'LAB':>4}{'de[deg]':>12}{'phi':>10}{'Ma':>10}"
            f"{'alpha[deg]':>12}{'theta[deg]':>12}{'Q[deg/s]':>11}{'gamma[deg]':>12}{'st':>3}"
            f"{'period[s]':>12}  inside")
    from ..vehicle.envelope import envelope
    lines = [f"inside: the validity envelope of the model (paper Table 1): {envelope().describe()};"
             " 'no:' lists the ranges a point leaves (over the whole orbit if periodic)",
             head, "-" * len(head)]
    for r in rows:
        per = f"{'':12}" if math.isnan(r[13]) else f"{r[13]:12.4f}"
        lines.append(f"{r[0]:<9}{r[1]:4d}{r[2]:6d} {r[3]:<3}{r[4]:4d}{r[5]:12.6f}{r[6]:10.6f}"
                     f"{r[7]:10.5f}{r[8]:12.5f}{r[9]:12.4f}{r[10]:11.2e}{r[11]:12.5f}{r[12]:>3}{per}  {r[14]}")
    return "\n".join(lines) + "\n" + ("\n" + SUMMARY_LEGEND if legend else "")


def write_summary(results: dict, outdir: Path, notes: Optional[list] = None) -> str:
    rows = summary_rows(results)
    text = format_summary(rows)
    if notes:
        text += "\n" + "\n".join(notes) + "\n"
    (outdir / "summary.txt").write_text(text)
    with open(outdir / "summary.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SUMMARY_COLUMNS)
        w.writerows(rows)
    return text


# ------------------------------------------------------------------ figures
# drawn in case_figures.py (re-exported here for older callers)
from .case_figures import case_figures, periodic_figures  # noqa: E402,F401


# ------------------------------------------------------------------ driver
def run_cases(outdir: Path, only=None, fmt: str = "png") -> dict:
    """Run the cases (all, or `only`), write their files, figures (in `fmt`: png, pdf or
    svg), figures.md and the summary into outdir; returns {run name: Result}.
    `only`: a subset of VALID_ONLY (None: everything; Cases 2 and 3 also run Case 1,
    which they restart from; Case 5 runs 1, 2, 3)."""
    from .figures import output_format
    with output_format(fmt):
        return _run_cases(Path(outdir), only)


def _run_cases(outdir: Path, only=None) -> dict:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    results: dict = {}
    wanted = set(check_only(only)) if only is not None else set(ORDER)
    # Cases 2 and 3 restart from Case 1.
    needed = set(wanted)
    if wanted & {"2", "3"}:
        needed.add("1")
    if "5" in wanted:
        needed |= {"1", "2", "3"}
    figures = []
    notes: list = []
    t0 = time.perf_counter()
    for case in ORDER:
        if case not in needed:
            continue
        _log(f"Case {case}")
        if case == "4":
            from .eba import run_case4
            figures.extend(run_case4(outdir, results))
            continue
        if case == "5":
            from .stability_map import findings, run_case5
            figures.extend(run_case5(outdir, results))
            notes = findings(results)
            continue
        run_case_runs(case, outdir, results)
        figures.extend(case_figures(case, results, outdir))
    try:
        from .model_figures import make_model_figures
    except ImportError:
        make_model_figures = None
    if make_model_figures is not None and (only is None or "model" in wanted):
        _log("Model figures (aerodynamics, modal analysis, simulations)")
        figures.extend(make_model_figures(outdir))
    from .figure_list import write_figure_list
    write_figure_list(outdir, figures)
    text = write_summary(results, outdir, notes)
    _log("\nLabelled points of every run (also in summary.txt / summary.csv):\n")
    print(text)
    _log(f"figures: {', '.join(Path(f).name for f in figures)}")
    _log(f"all runs in {time.perf_counter() - t0:.1f} s; output in {outdir}/")
    return results
