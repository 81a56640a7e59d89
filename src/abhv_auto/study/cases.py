"""The paper's continuation cases as runs of shipped constants files.

Each case is a short list of AUTO runs (constants file + where it restarts
from), run in dependency order by `run_cases`, which then draws the
diagrams and the summary table of every labelled point.

    Case 1  delta_e continuation at phi = 0.268, both directions     c.case1a, c.case1b
    Case 2  phi continuation at delta_e = 12.5, Hopf -> periodic      c.case2a, c.case2b, c.case2po
    Case 3  phi continuation at delta_e = 8.79 (alpha ~ 0 start)      c.case3a, c.case3b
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

from .plotting import diagram_figure, values

DEG = 180.0 / math.pi


def constants_dir() -> Path:
    return Path(__file__).resolve().parents[3] / "constants"


@dataclass(frozen=True)
class CaseRun:
    name: str                       # constants/c.NAME
    restart: Optional[str] = None   # the run whose s. file it restarts from


CASES = {
    "1": [CaseRun("case1a"), CaseRun("case1b")],
    "3": [CaseRun("case3a", "case1a"), CaseRun("case3b", "case1a")],
    "2": [CaseRun("case2a", "case1a"), CaseRun("case2b", "case1a"), CaseRun("case2po", "case2a")],
    # Case 5: fold and Hopf curves in (de, phi) from the special points of Cases 1 and 2
    "5": [CaseRun(n, r) for n, r in (("case5a", "case1a"), ("case5b", "case1a"), ("case5c", "case2a"),
                                     ("case5d", "case2a"), ("case5s", "case1a"), ("case5e", "case5s"),
                                     ("case5f", "case5s"), ("case5g", "case5s"), ("case5h", "case5s"))],
}
ORDER = ["1", "3", "2", "4", "5"]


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

        res = run(constants_dir() / f"c.{cr.name}", restart=results.get(cr.restart),
                  outdir=outdir, progress=progress)
        results[cr.name] = res
        kinds = ", ".join(f"{p.type_name}{p.lab}" for p in res.labelled)
        _log(f"  {cr.name}: {len(res.points)} points in {time.perf_counter() - t0:.2f} s; labels {kinds}")
        done.append(res)
    return done


# ------------------------------------------------------------------ summary
SUMMARY_COLUMNS = ["run", "BR", "PT", "TY", "LAB", "de_deg", "phi", "Ma", "alpha_deg", "theta_deg",
                   "Q_deg_s", "gamma_deg", "stable", "period_s"]


def summary_rows(results: dict) -> list:
    rows = []
    for name, res in results.items():
        for p in res.labelled:
            u = p.u[0] if p.ips != 2 else p.umax
            periodic = p.ips == 2 or p.type_name == "HB"
            # phi from PAR(7) (pvls): PAR(2) for NDIM 4, the state U(5) for the EBA problem.
            # Stability of the augmented EBA system says nothing about the vehicle: left blank.
            rows.append([name, p.ibr, p.ntot, p.type_name, p.lab, p.par[0], p.par[6], u[0],
                         u[1] * DEG, u[2] * DEG, u[3] * DEG, p.par[3],
                         "" if p.stable is None or p.ndim != 4 else ("S" if p.stable else "U"),
                         p.par[10] if periodic else float("nan")])
    return rows


def format_summary(rows: list) -> str:
    head = (f"{'run':<9}{'BR':>4}{'PT':>6} {'TY':<3}{'LAB':>4}{'de[deg]':>12}{'phi':>10}{'Ma':>10}"
            f"{'alpha[deg]':>12}{'theta[deg]':>12}{'Q[deg/s]':>11}{'gamma[deg]':>12}{'st':>3}"
            f"{'period[s]':>12}")
    lines = [head, "-" * len(head)]
    for r in rows:
        per = "" if math.isnan(r[13]) else f"{r[13]:12.4f}"
        lines.append(f"{r[0]:<9}{r[1]:4d}{r[2]:6d} {r[3]:<3}{r[4]:4d}{r[5]:12.6f}{r[6]:10.6f}"
                     f"{r[7]:10.5f}{r[8]:12.5f}{r[9]:12.4f}{r[10]:11.2e}{r[11]:12.5f}{r[12]:>3}{per}")
    return "\n".join(lines) + "\n"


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
def _sections(results: dict, names) -> list:
    secs = []
    for n in names:
        if n in results:
            secs.extend(results[n].sections)
    return secs


def _nominal_point(results: dict):
    res = results.get("case1a")
    return res.points[0] if res and res.points else None


def case_figures(case: str, results: dict, outdir: Path) -> list:
    start = _nominal_point(results)
    made = []
    if case == "1":
        secs = _sections(results, ["case1a", "case1b"])
        fold = [p for s in secs for p in s if p.type_name == "LP"]
        zoom = None
        if fold:   # magnify the fold and the Hopf points beside it
            x0 = fold[0].par[0]
            zoom = {"alpha": ((x0 - 0.05, x0 + 0.25), [0.55, 0.12, 0.4, 0.4]),
                    "Ma": ((x0 - 0.05, x0 + 0.25), [0.55, 0.45, 0.4, 0.4])}
        made.append(diagram_figure(secs, "de", ["alpha", "Ma", "theta", "Q"], outdir / "case1_states.png",
                                   start=start, zoom=zoom,
                                   title=r"Case 1: equilibria in $\delta_e$ at $\phi$ = 0.268"))
        made.append(diagram_figure(secs, "de", ["gamma"], outdir / "case1_gamma.png", start=start,
                                   title=r"Case 1: flight-path angle, $\phi$ = 0.268"))
    elif case == "3":
        secs = _sections(results, ["case3a", "case3b"])
        made.append(diagram_figure(secs, "phi", ["alpha", "Ma", "theta", "Q"], outdir / "case3_states.png",
                                   title=r"Case 3: equilibria in $\phi$ at $\delta_e$ = 8.79 deg"))
        made.append(diagram_figure(secs, "phi", ["gamma"], outdir / "case3_gamma.png",
                                   title=r"Case 3: flight-path angle, $\delta_e$ = 8.79 deg"))
    elif case == "2":
        secs = _sections(results, ["case2a", "case2b", "case2po"])
        st2 = results["case2a"].points[0] if "case2a" in results else None
        made.append(diagram_figure(secs, "phi", ["alpha", "Ma", "theta", "Q"], outdir / "case2_states.png",
                                   start=st2, periodic=True,
                                   title=r"Case 2: equilibria and periodic orbits in $\phi$ at $\delta_e$ = 12.5 deg"))
        made.append(diagram_figure(secs, "phi", ["gamma"], outdir / "case2_gamma.png", start=st2,
                                   periodic=True, title=r"Case 2: flight-path angle, $\delta_e$ = 12.5 deg"))
        if "case2po" in results:
            made.extend(periodic_figures(results["case2po"], outdir))
    return made


def periodic_figures(res, outdir: Path) -> list:
    """Period along the branch; phase plots and time histories of labelled orbits."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    made = []
    pts = [p for p in res.points if p.ips == 2]
    if not pts:
        return made
    fig, ax = plt.subplots(figsize=(6.2, 4.2))
    from .plotting import plot_branch
    for sec in res.sections:
        plot_branch(ax, sec, "phi", "period")
    ax.set_xlabel(r"$\phi$ [-]")
    ax.set_ylabel("period [s]")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.set_title("Case 2: period of the periodic orbits")
    fig.tight_layout()
    fig.savefig(outdir / "case2_period.png", dpi=150)
    plt.close(fig)
    made.append(outdir / "case2_period.png")

    chosen = _pick_orbits(pts)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    for p in chosen:
        lab = f"phi={p.par[1]:.4f}, T={p.par[10]:.1f} s"
        axes[0].plot(p.u[:, 0], p.u[:, 1] * DEG, label=lab)
        axes[1].plot(p.u[:, 2] * DEG, p.u[:, 3] * DEG, label=lab)
    axes[0].set_xlabel("Mach number [-]")
    axes[0].set_ylabel(r"$\alpha$ [deg]")
    axes[1].set_xlabel(r"$\theta$ [deg]")
    axes[1].set_ylabel(r"$Q$ [deg/s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Case 2: periodic orbits, phase plots")
    fig.tight_layout()
    fig.savefig(outdir / "case2_phase.png", dpi=150)
    plt.close(fig)
    made.append(outdir / "case2_phase.png")

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    names = [("Mach [-]", 1.0), (r"$\alpha$ [deg]", DEG), (r"$\theta$ [deg]", DEG), (r"$Q$ [deg/s]", DEG)]
    for p in chosen:
        tt = p.t * p.par[10]
        for k, (nm, sc) in enumerate(names):
            axes[k].plot(tt, p.u[:, k] * sc, label=f"phi={p.par[1]:.4f}, T={p.par[10]:.1f} s")
    for k, (nm, _) in enumerate(names):
        axes[k].set_ylabel(nm)
        axes[k].grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(fontsize=8)
    fig.suptitle("Case 2: time histories over one period")
    fig.tight_layout()
    fig.savefig(outdir / "case2_orbits_time.png", dpi=150)
    plt.close(fig)
    made.append(outdir / "case2_orbits_time.png")
    return made


def _pick_orbits(pts, n=5):
    """A few orbits that show the branch: two small ones near the Hopf point,
    then the labelled folds of cycles (or evenly spaced ones if none)."""
    small = [pts[max(1, len(pts) // 40)], pts[max(2, len(pts) // 12)]]
    lab = [p for p in pts if p.lab > 0 and p.type_name not in ("EP", "MX", "UZ", "")]
    if not lab:
        lab = [pts[i] for i in np.linspace(len(pts) // 4, len(pts) - 1, n - 2).astype(int)]
    return (small + lab)[:n]


# ------------------------------------------------------------------ driver
def run_cases(outdir: Path, only=None) -> dict:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    results: dict = {}
    wanted = set(only) if only else set(ORDER)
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
    text = write_summary(results, outdir, notes)
    _log("\nLabelled points of every run (also in summary.txt / summary.csv):\n")
    print(text)
    _log(f"figures: {', '.join(Path(f).name for f in figures)}")
    _log(f"all runs in {time.perf_counter() - t0:.1f} s; output in {outdir}/")
    return results
