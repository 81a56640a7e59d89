"""The layout rules of every figure, checked on the rendered figure (Agg, window extents).

`check_layout(fig)` draws the figure, records every text and legend as actually drawn,
and returns one sentence per broken rule (an empty list when the figure is fine):

* no two texts overlap, and no legend covers a text that is not its own;
* no text or legend reaches beyond the figure;
* every legend entry names an artist drawn in the figure (visible, with data);
* every axis with tick labels has a label with a unit in brackets ('[deg]', '[-]');
* no panel is constant (all of its data on one horizontal line);
* no inset (an Axes labelled 'inset') covers data of the panel it sits in.
"""
from __future__ import annotations

import re
from typing import List

import numpy as np

_UNIT = re.compile(r"\[[^\]]+\]")


def _drawn(fig):
    """(texts, legends) with their window extents, as drawn by a full Agg draw."""
    import matplotlib.legend
    import matplotlib.text
    texts, legends = [], []
    orig_text, orig_leg = matplotlib.text.Text.draw, matplotlib.legend.Legend.draw

    def text_draw(self, renderer):
        orig_text(self, renderer)
        if self.get_visible() and self.get_text().strip():
            # the text alone: an Annotation's own extent includes its leader line
            texts.append((self, matplotlib.text.Text.get_window_extent(self, renderer)))

    def legend_draw(self, renderer):
        orig_leg(self, renderer)
        if self.get_visible():
            legends.append((self, self.get_window_extent(renderer)))

    matplotlib.text.Text.draw = text_draw
    matplotlib.legend.Legend.draw = legend_draw
    try:
        fig.canvas.draw()
    finally:
        matplotlib.text.Text.draw = orig_text
        matplotlib.legend.Legend.draw = orig_leg
    return texts, legends


def _name(t) -> str:
    s = t.get_text().replace("\n", " ")
    return repr(s if len(s) < 40 else s[:37] + "...")


def _overlap(a, b, tol: float = 1.0) -> bool:
    return (a.x0 + tol < b.x1 and b.x0 + tol < a.x1 and a.y0 + tol < b.y1 and b.y0 + tol < a.y1)


def _has_data(artist) -> bool:
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    if not artist.get_visible():
        return False
    if isinstance(artist, Line2D):
        x = np.asarray(artist.get_xdata(), float)
        return bool(np.any(np.isfinite(x)))
    if isinstance(artist, Collection):
        return len(artist.get_offsets()) > 0 or len(artist.get_paths()) > 0
    if isinstance(artist, Patch):
        return True
    return True


def _labelled_artists(fig) -> dict:
    out: dict = {}
    for ax in fig.axes:
        for a in list(ax.lines) + list(ax.collections) + list(ax.patches) + list(ax.images):
            lab = a.get_label()
            if lab and not lab.startswith("_") and _has_data(a):
                out.setdefault(lab, a)
    return out


def _panel_data_y(ax) -> List[np.ndarray]:
    ys = []
    for ln in ax.lines:
        if ln.get_visible() and ln.get_transform() == ax.transData:
            y = np.asarray(ln.get_ydata(), float)
            y = y[np.isfinite(y)]
            if y.size:
                ys.append(y)
    for col in ax.collections:
        off = np.asarray(col.get_offsets(), float)
        if col.get_visible() and off.size:
            ys.append(off[:, 1])
    return ys


def _is_colorbar(ax) -> bool:
    return ax.get_label() == "<colorbar>"


def check_layout(fig) -> List[str]:
    """Every broken layout rule of `fig` as a sentence (see the module docstring)."""
    from .placement import data_samples
    problems: List[str] = []
    texts, legends = _drawn(fig)
    fb = fig.bbox
    own = {}
    for leg, _ in legends:
        for t in list(leg.get_texts()) + [leg.get_title()]:
            own[id(t)] = leg
    # 1. texts against texts, legends against foreign texts
    for i in range(len(texts)):
        ti, bi = texts[i]
        for j in range(i + 1, len(texts)):
            tj, bj = texts[j]
            if _overlap(bi, bj):
                problems.append(f"texts {_name(ti)} and {_name(tj)} overlap")
    for leg, lb in legends:
        for t, b in texts:
            if own.get(id(t)) is not leg and _overlap(lb, b):
                problems.append(f"a legend covers the text {_name(t)}")
    # 2. inside the figure
    for t, b in texts:
        if b.x0 < fb.x0 - 1 or b.y0 < fb.y0 - 1 or b.x1 > fb.x1 + 1 or b.y1 > fb.y1 + 1:
            problems.append(f"text {_name(t)} extends beyond the figure")
    for leg, b in legends:
        if b.x0 < fb.x0 - 1 or b.y0 < fb.y0 - 1 or b.x1 > fb.x1 + 1 or b.y1 > fb.y1 + 1:
            problems.append("a legend extends beyond the figure")
    # 3. legend entries are drawn artists
    drawn = _labelled_artists(fig)
    for leg, _ in legends:
        for t in leg.get_texts():
            if t.get_text() not in drawn:
                problems.append(f"legend entry {_name(t)} names nothing drawn")
    # 4. axis labels with units; 5. constant panels; 6. insets over data
    renderer = fig.canvas.get_renderer()
    drawn_ids = {id(t) for t, _ in texts}
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        inset = ax.get_label() == "inset"
        axes_ = [("x", ax.xaxis), ("y", ax.yaxis)]
        if hasattr(ax, "zaxis"):
            axes_.append(("z", ax.zaxis))
        for which, axis in axes_:
            ticks = any(id(t) in drawn_ids for t in axis.get_ticklabels(which="both"))
            if ticks and not inset and not _UNIT.search(axis.get_label_text()):
                problems.append(f"the {which} axis of panel {ax.get_title(loc='left') or ax.get_title() or ax.get_label() or '?'}"
                                f" has no label with a unit ({axis.get_label_text()!r})")
        if inset or _is_colorbar(ax) or hasattr(ax, "zaxis"):
            continue
        ys = _panel_data_y(ax)
        if ys:
            y = np.concatenate(ys)
            scale = max(1.0, float(np.max(np.abs(y))))
            if float(np.ptp(y)) <= 1e-9 * scale:
                problems.append(f"panel {ax.get_ylabel()!r} is constant ({y[0]:.6g})")
        for child in ax.child_axes:
            if child.get_label() != "inset":
                continue
            cb = child.get_tightbbox(renderer)
            s = data_samples(ax)
            if len(s):
                pb = ax.get_window_extent(renderer)
                s = s[(s[:, 0] >= pb.x0) & (s[:, 0] <= pb.x1) & (s[:, 1] >= pb.y0)
                      & (s[:, 1] <= pb.y1)]
                n = np.count_nonzero((s[:, 0] > cb.x0 + 1) & (s[:, 0] < cb.x1 - 1)
                                     & (s[:, 1] > cb.y0 + 1) & (s[:, 1] < cb.y1 - 1))
                if n:
                    problems.append(f"an inset covers data of panel {ax.get_ylabel()!r} "
                                    f"({n} samples)")
    return problems


def _pixels(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(np.int16).copy()


def visible_fractions(fig, ax) -> dict:
    """{legend label: fraction of its pixels that show} for the labelled lines and
    collections of `ax` (artists of one label taken together): the pixels that change when
    the label's artists are hidden, over the pixels they change when drawn alone.  A curve
    drawn under another one of the same shape scores near 0."""
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D
    groups: dict = {}
    for a in list(ax.lines) + list(ax.collections):
        lab = a.get_label()
        if isinstance(a, (Line2D, Collection)) and lab and not lab.startswith("_") \
                and a.get_visible() and _has_data(a):
            groups.setdefault(lab, []).append(a)
    everything = [a for a in list(ax.lines) + list(ax.collections) if a.get_visible()]
    full = _pixels(fig)
    out = {}
    for lab, arts in groups.items():
        for a in arts:
            a.set_visible(False)
        without = _pixels(fig)
        others = [a for a in everything if a not in arts]
        for a in others:
            a.set_visible(False)
        blank = _pixels(fig)
        for a in arts:
            a.set_visible(True)
        alone = _pixels(fig)
        for a in others:
            a.set_visible(True)
        shown = int(np.count_nonzero(np.any(np.abs(full - without) > 24, axis=-1)))
        own = int(np.count_nonzero(np.any(np.abs(alone - blank) > 24, axis=-1)))
        out[lab] = shown / own if own else 1.0
    return out


def _group_samples(ax, arts, step_px: float = 2.0) -> np.ndarray:
    """Display coordinates along the artists of one label (lines resampled, scatter points)."""
    from matplotlib.collections import Collection
    pts = []
    for a in arts:
        if isinstance(a, Collection):
            off = np.asarray(a.get_offsets(), float)
            if off.size:
                pts.append(a.get_offset_transform().transform(off))
            continue
        xy = np.column_stack([np.asarray(a.get_xdata(), float), np.asarray(a.get_ydata(), float)])
        d = ax.transData.transform(xy)
        for s, e in zip(d[:-1], d[1:]):
            if np.all(np.isfinite(s)) and np.all(np.isfinite(e)):
                n = max(1, int(np.hypot(*(e - s)) / step_px))
                pts.append(s + np.outer(np.arange(n) / n, e - s))
        if len(d) and np.all(np.isfinite(d[-1])):
            pts.append(d[-1:])
    return np.vstack(pts) if pts else np.empty((0, 2))


def _width_pt(a) -> float:
    """How wide an artist draws [points]: a line's width, a scatter's marker diameter."""
    from matplotlib.collections import Collection
    if isinstance(a, Collection):
        s = np.asarray(a.get_sizes(), float)
        return float(np.sqrt(s.max())) if s.size else 0.0
    return float(a.get_linewidth())


def _has_markers(a) -> bool:
    from matplotlib.lines import Line2D
    return isinstance(a, Line2D) and a.get_marker() not in (None, "", " ", "None", "none") \
        and a.get_markersize() > 0


def hidden_curves(fig, ax, px: float = 2.5, share: float = 0.8) -> List[str]:
    """Sentences naming each labelled curve of `ax` that another curve drawn above it covers:
    at least `share` of its length lies within `px` pixels of the upper curve, and it shows
    neither markers nor a wider line than the one on top (a curve under another of the same
    shape and width cannot be seen, e.g. C_D at delta_e = -15 under +15 deg)."""
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D
    fig.canvas.draw()
    order = {id(a): k for k, a in enumerate(ax.get_children())}
    groups: dict = {}
    for a in list(ax.lines) + list(ax.collections):
        lab = a.get_label()
        if not (lab and not lab.startswith("_") and a.get_visible() and _has_data(a)):
            continue
        if isinstance(a, Line2D) and a.get_linestyle() in ("None", "", " ", "none") \
                and not _has_markers(a):
            continue
        if isinstance(a, (Line2D, Collection)):
            groups.setdefault(lab, []).append(a)
    samples = {lab: _group_samples(ax, arts) for lab, arts in groups.items()}
    rank = {lab: max((a.get_zorder(), order.get(id(a), 0)) for a in arts)
            for lab, arts in groups.items()}
    out = []
    for low, arts_low in groups.items():
        s_low = samples[low]
        if not len(s_low) or any(_has_markers(a) for a in arts_low):
            continue
        for top, arts_top in groups.items():
            if top == low or rank[top] <= rank[low] or not len(samples[top]):
                continue
            s_top = samples[top]
            near = np.zeros(len(s_low), bool)
            for k in range(0, len(s_low), 2000):   # chunks: the pairwise distances stay small
                blk = s_low[k:k + 2000]
                d = np.min(np.hypot(blk[:, None, 0] - s_top[None, :, 0],
                                    blk[:, None, 1] - s_top[None, :, 1]), axis=1)
                near[k:k + 2000] = d <= px
            wider = max(_width_pt(a) for a in arts_low) >= max(_width_pt(a) for a in arts_top) + 0.8
            if near.mean() >= share and not wider:
                out.append(f"{low!r} is hidden under {top!r} ({100 * near.mean():.0f} % of it "
                           f"within {px:g} px)")
    return out
