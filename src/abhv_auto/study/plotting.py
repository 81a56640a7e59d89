"""Bifurcation diagrams from result objects: solid = stable, dashed =
unstable, special points marked and labelled, the start point 'o'.

Quantities are named as a flight-dynamics reader would ('de', 'phi', 'Ma',
'alpha', 'theta', 'Q', 'gamma'); angles are shown in degrees.  Anything else
is looked up as 'PAR(i)' / 'U(i)'.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, Optional, Sequence

import numpy as np

from ..engine.branches import label, split_branches, values  # noqa: F401 (re-exported)
from ..vehicle import quantities  # noqa: F401 (registers the vehicle's names)

DEG = 180.0 / math.pi

MARKERS = {"LP": ("s", "tab:red"), "HB": ("D", "tab:purple"), "BP": ("^", "tab:green"),
           "UZ": ("o", "tab:gray"), "PD": ("v", "tab:orange"), "TR": ("P", "tab:brown"),
           "EP": (None, None), "MX": ("x", "black"), "RG": (None, None)}


def _segment_stability(points) -> list:
    """Stability of each segment (k, k+1).  A located bifurcation point sits
    exactly where stability changes, so a segment touching one takes the
    stability of its other end."""
    special = [p.lab > 0 and p.type_name in ("LP", "HB", "BP", "PD", "TR") for p in points]
    stab = [p.stable for p in points]
    seg = []
    for k in range(len(points) - 1):
        a, b = stab[k], stab[k + 1]
        st = b if special[k] and b is not None else a
        if st is None or (special[k + 1] and not special[k]):
            st = a if a is not None else b
        seg.append(bool(st))
    return seg


def _stability_runs(points):
    """(start, end, stable) index runs of equal segment stability; each run
    ends on the first point of the next, so the drawn curve has no gaps."""
    seg = _segment_stability(points)
    if not seg:
        return [(0, 0, bool(points[0].stable))]
    runs, a = [], 0
    for k in range(1, len(seg)):
        if seg[k] != seg[a]:
            runs.append((a, k, seg[a]))
            a = k
    runs.append((a, len(seg), seg[a]))
    return runs


def plot_branch(ax, points, x: str, y: str, *, color="C0", periodic_color="C1",
                annotate=True, label_prefix=""):
    xs = values(points, x)
    periodic = points[0].ips == 2
    ys_list = [values(points, y, "max"), values(points, y, "min")] if periodic else [values(points, y)]
    col = periodic_color if periodic else color
    for ys in ys_list:
        for a, b, st in _stability_runs(points):
            ls = "-" if st else (":" if periodic else "--")
            ax.plot(xs[a:b + 1], ys[a:b + 1], ls, color=col, lw=1.6 if st else 1.2)
    if not annotate:
        return
    for k, p in enumerate(points):
        name = p.type_name
        if not p.lab or name in ("", "RG", "EP"):
            continue
        marker, mcol = MARKERS.get(name, ("o", "k"))
        if marker is None:
            continue
        if name == "UZ":      # user output points: a small mark, no text (they are not bifurcations)
            ax.plot(xs[k], ys_list[0][k], marker, color=mcol, ms=4, mfc="none", zorder=5)
            continue
        ax.plot(xs[k], ys_list[0][k], marker, color=mcol, ms=6, mfc=mcol, zorder=5)
        text = "H" if name == "HB" else name
        ax.annotate(f"{label_prefix}{text}", (xs[k], ys_list[0][k]), textcoords="offset points",
                    xytext=(5, 5), fontsize=8, color=mcol)


def plot_diagram(ax, sections: Iterable, x: str, y: str, *, start=None, title=None):
    """Draw every branch section of one or more runs.  `start` is a Point
    marked 'o' (the nominal trim)."""
    for sec in sections:
        plot_branch(ax, sec, x, y)
    if start is not None:
        ax.plot(values([start], x), values([start], y), "o", color="k", mfc="white", ms=8, zorder=6)
    ys = [l.get_ydata() for l in ax.get_lines()]
    if ys:
        span = max(abs(float(np.max(np.abs(y)))) for y in ys if len(y))
        if span < 1e-9:   # identically zero up to round-off (e.g. Q at equilibria): show it as 0
            ax.set_ylim(-1.0, 1.0)
    ax.set_xlabel(label(x))
    ax.set_ylabel(label(y))
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title, fontsize=10)


def legend_handles():
    from matplotlib.lines import Line2D
    return [Line2D([], [], ls="", marker="o", color="k", mfc="white", label="start (nominal trim)"),
            Line2D([], [], ls="", marker="s", color="tab:red", label="LP"),
            Line2D([], [], ls="", marker="D", color="tab:purple", label="HB (H)"),
            Line2D([], [], ls="-", color="C0", label="stable equilibria"),
            Line2D([], [], ls="--", color="C0", label="unstable equilibria"),
            Line2D([], [], ls="-", color="C1", label="stable periodic (max/min)"),
            Line2D([], [], ls=":", color="C1", label="unstable periodic (max/min)")]


def _zoom_inset(ax, sections, x: str, y: str, xr, where):
    """An inset magnifying x in xr (e.g. the fold with its Hopf points)."""
    ins = ax.inset_axes(where)
    for sec in sections:
        plot_branch(ins, sec, x, y)
    inside = []
    for sec in sections:
        xs = values(sec, x)
        for which in (("max", "min") if sec[0].ips == 2 else ("max",)):
            yv = values(sec, y, which)
            inside.extend(yv[(xs >= xr[0]) & (xs <= xr[1])])
    ins.set_xlim(*xr)
    if inside:
        lo, hi = min(inside), max(inside)
        pad = 0.08 * (hi - lo or 1.0)
        ins.set_ylim(lo - pad, hi + pad)
    ins.tick_params(labelsize=7)
    ins.grid(True, alpha=0.3)
    ax.indicate_inset_zoom(ins, edgecolor="0.5")


def diagram_figure(sections, x: str, ys: Sequence[str], path: Path, *, start=None, title=None,
                   xlim=None, ylims=None, periodic=False, zoom=None):
    """A grid of panels y(x) written to `path` (PNG).  `zoom` = {y: ((x0, x1),
    [left, bottom, width, height])} adds a magnifying inset to panel y."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(ys)
    ncols = 2 if n > 1 else 1
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.2 * ncols, 4.2 * nrows), squeeze=False)
    sections = list(sections)
    for k, y in enumerate(ys):
        ax = axes[k // ncols][k % ncols]
        plot_diagram(ax, sections, x, y, start=start)
        if xlim:
            ax.set_xlim(*xlim)
        if ylims and y in ylims:
            ax.set_ylim(*ylims[y])
        if zoom and y in zoom:
            _zoom_inset(ax, sections, x, y, *zoom[y])
    for k in range(n, nrows * ncols):
        axes[k // ncols][k % ncols].axis("off")
    handles = legend_handles() if periodic else legend_handles()[:5]
    if start is None:
        handles = handles[1:]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9, frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path
