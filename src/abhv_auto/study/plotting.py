"""Bifurcation diagrams from result objects, in the one style of study/figures/.

Equilibria blue, periodic orbits orange (their max and min over the orbit, as the paper
draws them); solid = stable, dashed (equilibria) / dotted (orbits) = unstable; every part
of a branch outside the model's validity envelope (vehicle/envelope.py, paper Table 1)
grey in the same line style.  Special points are marked and labelled by the label placer
(LP fold, H Hopf, LPC fold of periodic orbits, BP, PD, TR); user output points (UZ) are
not drawn.  Quantities are named as a flight-dynamics reader would ('de', 'phi', 'Ma',
'alpha', 'theta', 'Q', 'gamma'); angles in degrees, theta continuous along each branch
(its first point in (-180, 180]).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, List, Optional, Sequence

import numpy as np

from ..engine.branches import label, split_branches, values  # noqa: F401 (re-exported)
from ..vehicle import quantities  # noqa: F401 (registers the vehicle's names)
from ..vehicle.envelope import envelope
from .figures import figure_legend, mark, new_figure, place_inset, save_figure
from .figures.placement import zoom_box
from .figures.style import (EQUILIBRIUM_COLOR, OUTSIDE_COLOR, PERIODIC_COLOR, break_jumps,
                            wrap_deg)

DEG = 180.0 / math.pi

#: marker, colour, text beside the point, legend entry -- per special-point type.
SPECIAL = {
    "LP": ("s", "tab:red", "LP", "LP: fold"),
    "HB": ("D", "tab:purple", "H", "H: Hopf bifurcation"),
    "BP": ("^", "tab:green", "BP", "BP: branch point"),
    "PD": ("v", "tab:orange", "PD", "PD: period doubling"),
    "TR": ("P", "tab:brown", "TR", "TR: torus bifurcation"),
}
#: the fold of a periodic branch (a limit point of cycles)
LPC = ("s", "tab:red", "LPC", "LPC: fold of periodic orbits")
MARKERS = {k: (v[0], v[1]) for k, v in SPECIAL.items()}   # kept for older callers

#: Legend entries of the branch styles, and the order the legend lists everything in.
STYLE_LABELS = {("eq", True): "stable equilibria", ("eq", False): "unstable equilibria",
                ("po", True): "stable periodic orbits (max/min)",
                ("po", False): "unstable periodic orbits (max/min)",
                }
MAXMIN = " (max/min)"
OUTSIDE_SUFFIX = ", outside the validity envelope"
LEGEND_ORDER = (["start"] + [v + s for v in STYLE_LABELS.values() for s in ("", OUTSIDE_SUFFIX)]
                + [v.replace(MAXMIN, "") + s for v in STYLE_LABELS.values() if MAXMIN in v
                   for s in ("", OUTSIDE_SUFFIX)]
                + [v[3] for v in SPECIAL.values()]
                + [LPC[3]])
WRAPPED = {"theta"}   # angles: continuous along a branch, its first point in (-180, 180]


def quantity_values(points, name: str, which: str = "max") -> np.ndarray:
    """values() with the figures' angle convention: theta unwrapped along the branch (one
    connected branch stays one curve where it passes +-180 deg), shifted by whole turns so
    that its first point lies in (-180, 180]; a single point wrapped to (-180, 180]."""
    v = values(points, name, which)
    if name not in WRAPPED:
        return v
    if len(v) < 2:
        return wrap_deg(v)
    u = np.degrees(np.unwrap(np.radians(np.asarray(v, float))))
    return u - (u[0] - float(wrap_deg(u[0])))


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


def _runs(points, inside: Sequence[bool]):
    """(start, end, stable, inside) index runs of equal segment style; each run ends on the
    first point of the next, so the drawn curve has no gaps.  A segment is inside the
    envelope when both its ends are."""
    seg = _segment_stability(points)
    if not seg:
        return [(0, 0, bool(points[0].stable), bool(inside[0]))]
    style = [(seg[k], bool(inside[k] and inside[k + 1])) for k in range(len(seg))]
    runs, a = [], 0
    for k in range(1, len(style)):
        if style[k] != style[a]:
            runs.append((a, k) + style[a])
            a = k
    runs.append((a, len(style)) + style[a])
    return runs


def plot_branch(ax, points, x: str, y: str, *, annotate=True, texts=True, env=None):
    """One branch section y(x): styled runs and (annotate) its special points, labelled
    (texts) by the placer."""
    env = env or envelope()
    xs = values(points, x)
    periodic = points[0].ips == 2
    ys_list = ([quantity_values(points, y, "max"), quantity_values(points, y, "min")]
               if periodic else [quantity_values(points, y)])
    # a quantity of the whole orbit (the period, a parameter) has max = min: one curve
    scalar = periodic and np.allclose(ys_list[0], ys_list[1], rtol=0, atol=0, equal_nan=True)
    if scalar:
        ys_list = ys_list[:1]
    inside = [env.point_inside(p) for p in points]
    kind = "po" if periodic else "eq"
    col = PERIODIC_COLOR if periodic else EQUILIBRIUM_COLOR
    for ys in ys_list:
        for a, b, st, ok in _runs(points, inside):
            ls = "-" if st else (":" if periodic else "--")
            lab = STYLE_LABELS[(kind, st)]
            lab = (lab.replace(MAXMIN, "") if scalar else lab) + ("" if ok else OUTSIDE_SUFFIX)
            px, py = xs[a:b + 1], ys[a:b + 1]
            if y in WRAPPED:
                px, py = break_jumps(px, py)
            ax.plot(px, py, ls=ls, color=col if ok else OUTSIDE_COLOR,
                    lw=(1.7 if st else 1.3) if ok else 1.1, label=lab,
                    zorder=3 if ok else 2)
    if not annotate:
        return
    for k, p in enumerate(points):
        name = p.type_name
        if not p.lab or name not in SPECIAL:
            continue
        marker, mcol, text, leg = LPC if (name == "LP" and periodic) else SPECIAL[name]
        mark(ax, xs[k], ys_list[0][k], text if texts else None, color=mcol, marker=marker,
             label=leg)


def plot_diagram(ax, sections: Iterable, x: str, y: str, *, start=None,
                 start_label="start: nominal trim", marks=(), texts=True, title=None):
    """Every branch section of one or more runs on `ax`; `start` a Point marked 'o';
    marks: extra (Point, text, legend entry, marker, colour) to mark."""
    env = envelope()
    for sec in sections:
        plot_branch(ax, sec, x, y, texts=texts, env=env)
    if start is not None:
        mark(ax, values([start], x)[0], quantity_values([start], y)[0], None, color="k",
             marker="o", mfc="white", ms=8, label=start_label, zorder=6)
    for p, text, leg, marker, color in marks:
        mark(ax, values([p], x)[0], quantity_values([p], y)[0], text if texts else None,
             color=color, marker=marker, ms=7, label=leg, zorder=6)
    ax.set_xlabel(label(x))
    ax.set_ylabel(label(y))
    if title:
        ax.set_title(title)


def _constant(sections, y: str) -> bool:
    v = np.concatenate([np.concatenate([quantity_values(s, y, "max"), quantity_values(s, y, "min")])
                        for s in sections])
    return float(np.ptp(v)) <= 1e-9 * max(1.0, float(np.max(np.abs(v))))


def _zoom(ax, sections, x: str, y: str, xr, marks=()) -> None:
    """An inset magnifying x in xr, placed where it covers no data, its region boxed."""
    ins = place_inset(ax)
    for sec in sections:
        plot_branch(ins, sec, x, y)
    for p, text, leg, marker, color in marks:
        mark(ins, values([p], x)[0], quantity_values([p], y)[0], None, color=color,
             marker=marker, ms=6)
    inside = []
    for sec in sections:
        xs = values(sec, x)
        for which in (("max", "min") if sec[0].ips == 2 else ("max",)):
            yv = quantity_values(sec, y, which)
            inside.extend(yv[(xs >= xr[0]) & (xs <= xr[1])])
    ins.set_xlim(*xr)
    if inside:
        lo, hi = min(inside), max(inside)
        pad = 0.12 * (hi - lo or 1.0)
        ins.set_ylim(lo - pad, hi + pad)
    ins.xaxis.set_major_locator(__import__("matplotlib.ticker").ticker.MaxNLocator(4))
    ins.yaxis.set_major_locator(__import__("matplotlib.ticker").ticker.MaxNLocator(4))
    zoom_box(ax, ins)


def diagram_figure(sections, x: str, ys: Sequence[str], path: Path, *, start=None,
                   start_label="start: nominal trim", title=None, xlim=None, ylims=None,
                   zoom=None, marks=(), notes: Sequence[str] = (), periodic=False) -> Path:
    """Panels y(x) for y in ys, saved to `path` (suffix: the current format).

    A quantity constant along every branch (Q at equilibria) gets no panel; the title says
    so.  zoom = {y: (x0, x1)} adds an inset magnifying that x range in panel y.  With an
    odd number of panels (> 1) the legend fills the free grid slot, else it goes below.
    `periodic` is accepted for older callers (the legend lists what is drawn anyway)."""
    sections = [s for s in sections if len(s)]
    shown = [y for y in ys if not _constant(sections, y)]
    dropped = [y for y in ys if y not in shown]
    n = len(shown)
    ncols = 2 if n > 1 else 1
    nrows = math.ceil(n / ncols)
    fig, axes = new_figure(nrows, ncols, figsize=(6.0 * ncols + (0.6 if ncols == 1 else 0),
                                                  3.9 * nrows + (0.9 if ncols == 1 else 0.3)))
    for k, y in enumerate(shown):
        ax = axes[k]
        plot_diagram(ax, sections, x, y, start=start, start_label=start_label, marks=marks)
        if xlim:
            ax.set_xlim(*xlim)
        if ylims and y in ylims:
            ax.set_ylim(*ylims[y])
        if n > 1:
            ax.set_title(f"({'abcdefgh'[k]})", loc="left")
    for k, y in enumerate(shown):
        if zoom and y in zoom:
            _zoom(axes[k], sections, x, y, zoom[y], marks)
    slot = axes[n] if n < len(axes) else None
    for extra in axes[n + 1:]:
        extra.axis("off")
    figure_legend(fig, axes=axes[:n], slot=slot, order=LEGEND_ORDER)
    lines = [title] if title else []
    for y in dropped:
        lines.append(f"({label(y).split(' [')[0]} = 0 on every branch: no panel)")
    lines.extend(notes)
    if lines:
        fig.suptitle("\n".join(lines))
    return save_figure(fig, path)


def draw_styled(ax, x, y, stable, inside, *, color=EQUILIBRIUM_COLOR, what="equilibria",
                zs=None, lw=1.7):
    """y(x) (and z, on 3-D axes) from per-point arrays: solid where stable, dashed where
    not, grey where outside the validity envelope; legend entries '<stable|unstable>
    <what>[, outside the validity envelope]'.  For branches without Point objects."""
    stable = [bool(s) for s in stable]
    inside = [bool(s) for s in inside]
    n = len(x)
    style = [(stable[k] and stable[min(k + 1, n - 1)], inside[k] and inside[min(k + 1, n - 1)])
             for k in range(max(n - 1, 1))]
    a = 0
    for k in range(1, len(style) + 1):
        if k == len(style) or style[k] != style[a]:
            st, ok = style[a]
            seg = slice(a, k + 1)
            lab = f"{'stable' if st else 'unstable'} {what}" + ("" if ok else OUTSIDE_SUFFIX)
            kw = dict(ls="-" if st else "--", color=color if ok else OUTSIDE_COLOR,
                      lw=lw if st else lw * 0.8, label=lab, zorder=3 if ok else 2)
            if zs is None:
                ax.plot(x[seg], y[seg], **kw)
            else:
                ax.plot(x[seg], y[seg], zs[seg], **kw)
            a = k
