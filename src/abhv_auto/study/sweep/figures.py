"""Figures of a study: where the fold and Hopf points go under uncertainty, and
the EBA schedule for a family of flight-path angles."""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Iterable, List, Optional

import numpy as np

from ..restarts import CASE_STARTS

__all__ = ["first_point", "make_figures"]


def first_point(points, run: str, ty: str, column: str):
    """{variant: value} of the first `ty` point (lowest label) of `run` per variant."""
    sel = points[(points["run"] == run) & (points["TY"] == ty)].sort_values(["variant", "LAB"])
    first = sel.groupby("variant", sort=False).first()
    return first[column].to_dict()


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _uncertainty_text(study) -> str:
    parts = [f"{n} ~ {d.describe()}" for n, d in study.distributions.items()]
    return "; ".join(parts)


#: the words a figure uses for a dropped variant's reason (variants.csv 'reason')
REASON_TEXT = {"no level trim": "have no level flight at their start phi (its minimum "
                                 "phi lies above; variants.csv)",
               "no restart point": "lack the Case 1 point the run restarts from",
               "timeout": "timed out", "crash": "crashed", "MX": "ended in MX",
               "error": "failed (see variants.csv)",
               "no such point": "computed no such point",
               "wrong point": "have it away from the case's delta_e"}

#: delta_e [deg] of Case 2 (where case2a restarts: study/restarts.py)
CASE2_DE = float(CASE_STARTS["case2a"]["de"])


def dropped_text(dropped: Dict[str, int], total: int) -> str:
    """'3 of 16 samples dropped: 3 no level flight ... exists for them'."""
    n = sum(dropped.values())
    if not n:
        return ""
    parts = [f"{k} {REASON_TEXT.get(r, r)}" for r, k in sorted(dropped.items(), key=lambda kv: -kv[1])]
    return f"{n} of {total} samples dropped: " + "; ".join(parts)


def _dropped(res, have: Iterable[str], bad: Iterable[str] = ()) -> Dict[str, int]:
    """{reason: count} of the non-nominal variants without a value in `have` (or in
    `bad`: a value the figure refuses): a failed variant by its reason, an ok one as
    'no such point'."""
    have, bad = set(have) - set(bad), set(bad)
    out: Dict[str, int] = {}
    for r in res.variants.itertuples():
        if r.variant == "nominal" or r.variant in have:
            continue
        if r.variant in bad:
            reason = "wrong point"
        elif r.status == "ok":
            reason = "no such point"
        else:
            reason = str(getattr(r, "reason", "") or ("MX" if r.status == "MX" else "error"))
        out[reason] = out.get(reason, 0) + 1
    return out


def _histogram(values: dict, nominal: Optional[float], xlabel: str, title: str, study,
               path: Path, fmt: str, dropped: str = "") -> Optional[Path]:
    vals = np.array([v for k, v in values.items() if k != "nominal" and np.isfinite(v)])
    if vals.size < 2:
        return None
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    bins = max(5, min(30, int(np.sqrt(vals.size)) + 3))
    ax.hist(vals, bins=bins, color="tab:blue", alpha=0.75, edgecolor="white",
            label=f"{vals.size} samples")
    if nominal is not None and np.isfinite(nominal):
        ax.axvline(nominal, color="black", lw=1.5, ls="--", label=f"nominal {nominal:.4f}")
    mu, sd = float(vals.mean()), float(vals.std(ddof=1))
    ax.axvspan(mu - sd, mu + sd, color="tab:orange", alpha=0.15,
               label=f"mean $\\pm$ sd: {mu:.4f} $\\pm$ {sd:.4f}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("variants [count]")
    ax.set_title(title, fontsize=10)
    txt = _uncertainty_text(study)
    if dropped:
        txt += "\n" + dropped

    if txt:
        fig.text(0.5, -0.02, txt, ha="center", va="top", fontsize=7, wrap=True)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    out = path.with_suffix("." + fmt)
    fig.savefig(out, dpi=200, bbox_inches="tight")
    plt.close(fig)
    return out


def _eba_family(res, path: Path, fmt: str) -> Optional[Path]:
    rows = []
    for vid, ex in res.extras.items():
        if "schedule_de" not in ex:
            continue
        vals = res.variants.loc[res.variants["variant"] == vid]
        g = float(vals["gamma_c"].iloc[0]) if "gamma_c" in vals and len(vals) else 0.0
        g = 0.0 if np.isnan(g) else g
        rows.append((g, np.array(ex["schedule_de"]), np.array(ex["schedule_phi"])))
    if not rows:
        return None
    from ...vehicle.model import VALIDITY
    plt = _mpl()
    rows.sort(key=lambda r: r[0])
    fig, ax = plt.subplots(figsize=(6.8, 4.4), layout="constrained")
    cmap = plt.get_cmap("viridis")
    gs = [r[0] for r in rows]
    lo, hi = min(gs), max(gs)
    for g, de, phi in rows:
        c = cmap(0.0 if hi == lo else (g - lo) / (hi - lo))
        inside = VALIDITY["de_deg"].contains(de)
        ax.plot(np.where(inside, de, np.nan), phi, color=c, lw=1.6)
        ax.plot(np.where(inside, np.nan, de), phi, color=c, lw=1.0, ls=":")
    dv, pv = VALIDITY["de_deg"], VALIDITY["phi"]
    ax.axhspan(pv.lo, pv.hi, color="0.85", alpha=0.35, zorder=0)
    ax.axvline(dv.lo, color="0.4", lw=0.8, ls="--")
    ax.axvline(dv.hi, color="0.4", lw=0.8, ls="--")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(lo, hi))
    fig.colorbar(sm, ax=ax, label=r"constrained flight-path angle $\gamma_c$ [deg]")
    ax.set_xlabel(r"elevator $\delta_e$ [deg]")
    ax.set_ylabel(r"fuel-equivalence ratio $\phi$ [-]")
    ax.set_title("EBA schedules $\\phi(\\delta_e)$ for trimmed flight at $\\gamma_c$\n"
                 "(dotted: outside the elevator validity range $|\\delta_e| \\leq 15$ deg; "
                 "grey band: valid $\\phi$)", fontsize=9)
    out = path.with_suffix("." + fmt)
    fig.savefig(out, dpi=200, bbox_inches="tight")
    plt.close(fig)
    return out


def make_figures(res, outdir, fmt: str = "png") -> List[Path]:
    """Every figure the study's data supports, into `outdir`."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    pts, study, figs = res.points, res.study, []
    n_var = int((res.variants["variant"] != "nominal").sum()) if len(res.variants) else 0
    if len(pts):
        lp = first_point(pts, "case1a", "LP", "de_deg") if "de_deg" in pts else {}
        if lp:
            f = _histogram(lp, lp.get("nominal"), r"fold (LP) elevator $\delta_e$ [deg]",
                           "Case 1 fold under coefficient uncertainty", study,
                           outdir / f"{study.name}_fold_de", fmt,
                           dropped=dropped_text(_dropped(res, lp), n_var))
            figs.append(f)
        hb = first_point(pts, "case2a", "HB", "phi") if "phi" in pts else {}
        if hb:
            # Case 2 is delta_e = 12.5 deg: a Hopf point anywhere else is not a sample of it
            de = first_point(pts, "case2a", "HB", "de_deg")
            wrong = [k for k, v in de.items() if not abs(v - CASE2_DE) <= 1e-6 * CASE2_DE]
            drop = _dropped(res, hb, wrong)
            f = _histogram({k: v for k, v in hb.items() if k not in wrong}, hb.get("nominal"),
                           r"Hopf (HB) fuel-equivalence ratio $\phi$ [-]",
                           r"Case 2 Hopf point ($\delta_e$ = 12.5 deg) under coefficient "
                           "uncertainty", study, outdir / f"{study.name}_hopf_phi", fmt,
                           dropped=dropped_text(drop, n_var))
            figs.append(f)
    f = _eba_family(res, outdir / f"{study.name}_eba_schedules", fmt)
    figs.append(f)
    return [f for f in figs if f is not None]
