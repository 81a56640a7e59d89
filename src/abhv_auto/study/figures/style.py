"""The style, the output format and the save step shared by every figure."""
from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

import numpy as np

DEG = 180.0 / math.pi
FORMATS = ("png", "pdf", "svg")
DPI = 200

#: Branch colours: equilibria, periodic orbits, anything outside the validity envelope.
EQUILIBRIUM_COLOR = "C0"
PERIODIC_COLOR = "C1"
OUTSIDE_COLOR = "0.68"

RC = {
    "font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 8.5,
    "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.titlesize": 11,
    "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": DPI,
    # fonts embedded in vector output: TrueType in PDF/PS, text as paths in SVG
    "pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "path",
    "axes.formatter.useoffset": False,
}

_state = {"format": "png", "captured": None}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def use_style() -> None:
    """Apply the shared rcParams (idempotent)."""
    _plt().rcParams.update(RC)


def set_format(fmt: str) -> None:
    """The file format every later `save_figure` writes: 'png' (200 dpi), 'pdf' or 'svg'."""
    fmt = fmt.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    _state["format"] = fmt


def current_format() -> str:
    return _state["format"]


@contextlib.contextmanager
def output_format(fmt: Optional[str]):
    """`with output_format('pdf'): ...` -- the format for the figures made inside."""
    old = _state["format"]
    if fmt:
        set_format(fmt)
    try:
        yield
    finally:
        _state["format"] = old


@contextlib.contextmanager
def capture():
    """Keep the figures `save_figure` writes open and collect them: yields a list of
    (path, Figure) that the layout tests inspect (close them with plt.close)."""
    old = _state["captured"]
    got: List[Tuple[Path, object]] = []
    _state["captured"] = got
    try:
        yield got
    finally:
        _state["captured"] = old


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize=None, flat: bool = True, **kw):
    """(fig, axes) in the shared style with constrained layout; axes flattened to a list
    when flat (a single Axes still comes as a one-element list)."""
    use_style()
    plt = _plt()
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, squeeze=False,
                             layout="constrained", **kw)
    return fig, (list(axes.ravel()) if flat else axes)


def save_figure(fig, path) -> Path:
    """Lay the figure out, place the pending point labels, write it in the current format
    (the suffix of `path` is replaced) and close it -- or, inside `capture()`, keep it."""
    from .placement import finalize
    path = Path(path).with_suffix("." + _state["format"])
    path.parent.mkdir(parents=True, exist_ok=True)
    finalize(fig)
    fig.savefig(path, dpi=DPI, format=_state["format"])
    if _state["captured"] is not None:
        _state["captured"].append((path, fig))
    else:
        _plt().close(fig)
    return path


def wrap_deg(a):
    """Angles [deg] wrapped to (-180, 180] (the one angle convention of every figure)."""
    w = np.mod(np.asarray(a, dtype=float) + 180.0, 360.0) - 180.0
    return np.where(w == -180.0, 180.0, w)


def break_jumps(x: np.ndarray, y: np.ndarray, jump: float = 180.0):
    """x, y with NaN inserted where y jumps by more than `jump` (a wrapped angle passing
    +-180 deg), so the drawn line is broken there instead of crossing the panel."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    cut = np.nonzero(np.abs(np.diff(y)) > jump)[0]
    if cut.size == 0:
        return x, y
    return np.insert(x, cut + 1, np.nan), np.insert(y, cut + 1, np.nan)


def spans_decade(values: Sequence[float]) -> bool:
    """A log axis only when positive values span at least a decade."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return v.size > 1 and v.min() > 0 and v.max() / v.min() >= 10.0


def unit_label(text: str, unit: str) -> str:
    """'text [unit]' -- every axis label carries its unit ('-' if none)."""
    return f"{text} [{unit}]"
