"""Where things go: point labels clear of the data and of each other, insets over empty
parts of a panel, legends outside the axes and built from what is drawn.

Labels are placed when the figure is saved (`finalize`, called by `save_figure`), after
the layout engine has fixed the axes, so the placer works in the final pixel positions.
"""
from __future__ import annotations

import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

#: Candidate label distances from the point [points] and directions (first tried first).
_RADII = (6, 11, 18, 27, 38, 52, 70, 92)
_ANGLES = (45, 135, -45, -135, 90, -90, 0, 180, 22, 158, -22, -158, 67, 113, -67, -113)
#: A leader line is drawn when the label sits farther than this [points].
_LEADER_FROM = 10.0
#: Labelled points closer than this [points] share one label ("LP, 2 H", "3 LPC"): one
#: label each would pile up around the same spot ("LPC LPC LPC") or, with no clean place
#: left, be put over each other.
_CLUSTER = 14.0


def mark(ax, x: float, y: float, text: Optional[str], *, color="k", marker="o", ms=6.0,
         mfc=None, label: Optional[str] = None, zorder: float = 5, fontsize: float = 8):
    """Draw a special point (marker now) and queue its text label, which `finalize` places
    where it overlaps neither the data, nor other labels, nor insets, inside the axes, with
    a thin leader line when it had to move away.  `label` names the marker in the legend
    (None: not in the legend).  Returns the marker's Line2D."""
    (ln,) = ax.plot([x], [y], ls="", marker=marker, color=color, ms=ms,
                    mfc=color if mfc is None else mfc, zorder=zorder,
                    label=label if label else "_nolegend_")
    if text:
        pending = ax.__dict__.setdefault("_abhv_marks", [])
        pending.append(dict(x=float(x), y=float(y), text=text, color=color, fontsize=fontsize))
    return ln


def figure_legend(fig, *, axes: Optional[Sequence] = None, slot=None, order=None):
    """Queue the legend of the figure, built at save time from the labelled artists drawn in
    `axes` (default: all), one entry per label.  slot: an empty Axes of the grid to hold it
    (it is switched off); otherwise it goes below the axes, outside them, in as many columns
    as fit the figure width.  order: labels to put first (others follow as drawn)."""
    fig.__dict__["_abhv_legend"] = dict(axes=axes, slot=slot, order=order)


def _legend_entries(fig, axes, order):
    handles, labels = [], []
    for ax in (axes if axes is not None else fig.axes):
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if order:
        def rank(lab: str) -> int:   # exact entry, else the first entry it starts with
            for i, o in enumerate(order):
                if lab == o:
                    return i
            return next((i for i, o in enumerate(order) if lab.startswith(o)), len(order))
        pairs = sorted(zip(handles, labels), key=lambda hl: rank(hl[1]))
        handles, labels = [h for h, _ in pairs], [lab for _, lab in pairs]
    return handles, labels


def _build_legend(fig):
    req = fig.__dict__.pop("_abhv_legend", None)
    if req is None:
        return
    handles, labels = _legend_entries(fig, req["axes"], req["order"])
    if req["slot"] is not None:
        slot = req["slot"]
        slot.axis("off")
        if handles:
            slot.legend(handles, labels, loc="center", frameon=False)
        return
    if not handles:
        return
    width = fig.bbox.width - 8
    ncol = _columns_that_fit(fig, labels, width)
    while True:
        leg = fig.legend(handles, labels, loc="outside lower center", ncol=ncol, frameon=False)
        fig.draw_without_rendering()
        got = leg.get_window_extent().width
        if got <= width or ncol == 1:
            return
        leg.remove()
        ncol -= 1


def _columns_that_fit(fig, labels, width: float) -> int:
    """The most legend columns (of equal width, as matplotlib draws them) within `width`
    pixels, from the label widths -- so the legend is built once, not by trial draws."""
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties
    renderer = fig.canvas.get_renderer()
    fp = FontProperties(size=mpl.rcParams["legend.fontsize"])
    em = fp.get_size_in_points() * fig.dpi / 72.0
    widths = []
    for lab in labels:
        t = fig.text(0, 0, lab, fontproperties=fp)
        widths.append(t.get_window_extent(renderer).width)
        t.remove()
    extra = em * (mpl.rcParams["legend.handlelength"] + mpl.rcParams["legend.handletextpad"]
                  + mpl.rcParams["legend.columnspacing"])
    for ncol in range(len(labels), 0, -1):
        cols = [max(widths[i::ncol]) if widths[i::ncol] else 0 for i in range(ncol)]
        # matplotlib fills columns top to bottom: column j holds labels j*rows..
        rows = math.ceil(len(labels) / ncol)
        cols = [max(widths[j * rows:(j + 1) * rows] or [0]) for j in range(ncol)]
        if sum(cols) + ncol * extra <= width:
            return ncol
    return 1


def finalize(fig) -> None:
    """Build the queued legend, fix the layout, then place every queued point label."""
    _build_legend(fig)
    fig.draw_without_rendering()
    if fig.get_layout_engine() is not None:
        fig.set_layout_engine("none")   # the placer works in these final positions
    renderer = fig.canvas.get_renderer()
    for ax in [a for top in fig.axes for a in [top] + list(top.child_axes)]:
        pending = ax.__dict__.pop("_abhv_marks", None)
        if pending:
            _place(ax, pending, renderer)


# ---------------------------------------------------------------------------
# the label placer

def data_samples(ax, step_px: float = 3.0, cap: int = 200000) -> np.ndarray:
    """Display coordinates of what is drawn in `ax` in data coordinates: every line
    resampled every ~step_px pixels, every marker and scatter point."""
    pts: List[np.ndarray] = []
    for ln in ax.lines:
        if not ln.get_visible() or ln.get_transform() != ax.transData:
            continue
        xy = np.column_stack([np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)])
        if xy.size == 0:
            continue
        d = ax.transData.transform(xy)
        d = d[np.all(np.isfinite(d), axis=1)] if ln.get_linestyle() in ("None", "", " ", "none") \
            else d
        if ln.get_linestyle() in ("None", "", " ", "none") or len(d) == 1:
            pts.append(d)
            continue
        a, b = d[:-1], d[1:]
        ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
        a, b = a[ok], b[ok]
        if not len(a):
            continue
        n = np.clip(np.hypot(*(b - a).T) / step_px, 1, 2000).astype(int)
        seg = np.repeat(np.arange(len(a)), n)
        frac = (np.arange(seg.size) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        pts.append(a[seg] + frac[:, None] * (b[seg] - a[seg]))
        pts.append(b[-1:])
    for col in ax.collections:
        if col.get_visible() and len(col.get_offsets()):
            d = col.get_offset_transform().transform(np.asarray(col.get_offsets(), float))
            pts.append(d)
    if not pts:
        return np.empty((0, 2))
    allp = np.vstack(pts)
    return allp[:cap]


def _bbox_for(anchor, dx, dy, w, h):
    """(x0, y0, x1, y1) of a text of size w x h px put at anchor + (dx, dy) px, aligned
    away from the anchor (left of it when dx < 0, ...)."""
    x = anchor[0] + dx
    y = anchor[1] + dy
    x0 = x if dx > 0.5 else (x - w if dx < -0.5 else x - w / 2)
    y0 = y if dy > 0.5 else (y - h if dy < -0.5 else y - h / 2)
    return (x0, y0, x0 + w, y0 + h)


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def merge_crowded(pending, anchors: np.ndarray, radius_px: float):
    """Group labelled points whose markers lie within `radius_px` of another of the group
    (single linkage) into one label each: the texts in the order drawn with their counts
    ("LP, 2 H"), at the group's first point, in its colour when the group shares one (else
    black).  Returns (labels, anchors)."""
    n = len(pending)
    group = list(range(n))

    def root(i):
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i
    for i in range(n):
        for j in range(i + 1, n):
            if np.hypot(*(anchors[i] - anchors[j])) < radius_px:
                group[root(j)] = root(i)
    members: dict = {}
    for i in range(n):
        members.setdefault(root(i), []).append(i)
    out, where = [], []
    for idx in members.values():
        counts: dict = {}
        for i in idx:
            counts[pending[i]["text"]] = counts.get(pending[i]["text"], 0) + 1
        text = ", ".join(t if c == 1 else f"{c} {t}" for t, c in counts.items())
        colors = {str(pending[i]["color"]) for i in idx}
        first = dict(pending[idx[0]])
        first.update(text=text, color=pending[idx[0]]["color"] if len(colors) == 1 else "k")
        out.append(first)
        where.append(anchors[idx[0]])
    return out, np.array(where)


def _place(ax, pending, renderer) -> None:
    fig = ax.figure
    ppx = fig.dpi / 72.0
    box = ax.get_window_extent(renderer)
    inner = (box.x0 + 2, box.y0 + 2, box.x1 - 2, box.y1 - 2)
    samples = data_samples(ax)
    hard = []   # insets, legends inside the axes: never cover them
    for child in ax.child_axes:
        b = child.get_tightbbox(renderer)
        hard.append((b.x0 - 2, b.y0 - 2, b.x1 + 2, b.y1 + 2))
    if ax.get_legend() is not None:
        b = ax.get_legend().get_window_extent(renderer)
        hard.append((b.x0, b.y0, b.x1, b.y1))
    placed: List[Tuple[float, float, float, float]] = []
    anchors = np.array([ax.transData.transform((p["x"], p["y"])) for p in pending])
    # only the points inside the axes get a label (a marker outside is not drawn)
    keep = [k for k, a in enumerate(anchors) if box.x0 <= a[0] <= box.x1 and box.y0 <= a[1] <= box.y1]
    pending, anchors = [pending[k] for k in keep], anchors[keep]
    if not pending:
        return
    # an inset is there to pull crowded points apart: merge only nearly coincident ones
    radius = _CLUSTER * ppx * (0.4 if ax.get_label() == "inset" else 1.0)
    pending, anchors = merge_crowded(pending, anchors, radius)
    # labels of crowded points first: they have the fewest good places
    crowd = [int(np.sum(np.hypot(*(anchors - a).T) < 40 * ppx)) for a in anchors]
    for i in sorted(range(len(pending)), key=lambda k: -crowd[k]):
        p = pending[i]
        t = ax.text(0, 0, p["text"], fontsize=p["fontsize"])
        ext = t.get_window_extent(renderer)
        w, h = ext.width + 2, ext.height + 1
        t.remove()
        best, best_cost = None, math.inf
        a = anchors[i]
        reach = _RADII[-1] * ppx + w + h
        near_s = samples[(np.abs(samples[:, 0] - a[0]) < reach)
                         & (np.abs(samples[:, 1] - a[1]) < reach)] if len(samples) else samples
        for r in _RADII:
            for ang in _ANGLES:
                dx = r * ppx * math.cos(math.radians(ang))
                dy = r * ppx * math.sin(math.radians(ang))
                bb = _bbox_for(a, dx, dy, w, h)
                if not (bb[0] >= inner[0] and bb[1] >= inner[1] and bb[2] <= inner[2]
                        and bb[3] <= inner[3]):
                    continue
                if any(_overlap(bb, o) for o in placed) or any(_overlap(bb, o) for o in hard):
                    continue   # never over another label: that is what piled them up
                pad = 2.5
                if len(near_s):
                    inside = ((near_s[:, 0] > bb[0] - pad) & (near_s[:, 0] < bb[2] + pad)
                              & (near_s[:, 1] > bb[1] - pad) & (near_s[:, 1] < bb[3] + pad))
                    hits = int(np.count_nonzero(inside))
                else:
                    hits = 0
                # other anchors (markers) count heavily: a label must not hide a point
                near = np.hypot(anchors[:, 0] - np.clip(anchors[:, 0], bb[0], bb[2]),
                                anchors[:, 1] - np.clip(anchors[:, 1], bb[1], bb[3]))
                hits += 50 * int(np.count_nonzero(near < 5 * ppx))
                cost = 100.0 * hits + r
                if cost < best_cost:
                    best, best_cost = (dx, dy, bb), cost
            if best is not None and best_cost < 100.0:
                break   # nothing covered at this distance: the nearest clean place wins
        if best is None:   # no room at all: the nearest place inside the axes
            best = (6 * ppx, 6 * ppx, _bbox_for(a, 6 * ppx, 6 * ppx, w, h))
        dx, dy, bb = best
        ha = "left" if dx > 0.5 else ("right" if dx < -0.5 else "center")
        va = "bottom" if dy > 0.5 else ("top" if dy < -0.5 else "center")
        far = math.hypot(dx, dy) / ppx > _LEADER_FROM
        ax.annotate(p["text"], (p["x"], p["y"]), xytext=(dx / ppx, dy / ppx),
                    textcoords="offset points", ha=ha, va=va, fontsize=p["fontsize"],
                    color=p["color"], zorder=7,
                    arrowprops=dict(arrowstyle="-", color=p["color"], lw=0.6, shrinkA=0,
                                    shrinkB=3) if far else None)
        placed.append(bb)


# ---------------------------------------------------------------------------
# insets

def place_inset(ax, width: float = 0.38, height: float = 0.36, *, margin=(0.075, 0.07),
                grid: int = 13, shrink: Sequence[float] = (1.0, 0.85, 0.7, 0.58)):
    """An inset Axes (label 'inset') of the given size (axes fractions) where it covers the
    least drawn data of `ax` -- none if there is room, shrinking it (factors `shrink`)
    until there is -- its tick labels (margin: left, bottom, as axes fractions) included.
    Call after the panel's data and limits are final.
    """
    ax.get_xlim(), ax.get_ylim()   # the panel's final limits (no draw needed: fractions)
    samples = data_samples(ax)
    if len(samples):
        frac = ax.transAxes.inverted().transform(samples)
        frac = frac[(frac[:, 0] >= 0) & (frac[:, 0] <= 1) & (frac[:, 1] >= 0) & (frac[:, 1] <= 1)]
    else:
        frac = np.empty((0, 2))
    ml, mb = margin
    w0, h0 = width, height
    for f in shrink:
        width, height = w0 * f, h0 * f
        best, best_cost = None, math.inf
        for x0 in np.linspace(0.015 + ml, 0.985 - width, grid):
            for y0 in np.linspace(0.015 + mb, 0.985 - height, grid):
                lo = (x0 - ml - 0.01, y0 - mb - 0.01)
                hi = (x0 + width + 0.01, y0 + height + 0.01)
                inside = ((frac[:, 0] > lo[0]) & (frac[:, 0] < hi[0]) & (frac[:, 1] > lo[1])
                          & (frac[:, 1] < hi[1]))
                corner = min(math.hypot(cx - (x0 + width / 2), cy - (y0 + height / 2))
                             for cx in (0, 1) for cy in (0, 1))
                cost = 1000.0 * np.count_nonzero(inside) + corner
                if cost < best_cost:
                    best, best_cost = (x0, y0), cost
        if best_cost < 1000.0:
            break
    ins = ax.inset_axes([best[0], best[1], width, height])
    ins.set_label("inset")
    ins.tick_params(labelsize=7)
    ins.grid(True, alpha=0.3)
    return ins


def zoom_box(ax, ins, color="0.45") -> None:
    """Mark on `ax` the region `ins` magnifies (a rectangle; no connector lines, which would
    cross the data), and frame the inset in the same colour."""
    from matplotlib.patches import Rectangle
    x0, x1 = ins.get_xlim()
    y0, y1 = ins.get_ylim()
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec=color, lw=0.8, zorder=4,
                           label="_nolegend_"))
    for s in ins.spines.values():
        s.set_edgecolor(color)
