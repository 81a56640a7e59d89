"""Jupyter views of the result objects: an HTML table of the labelled points
(``_repr_html_``) and a quick matplotlib plot (``.plot()``).

The result classes (Result, Bifurcation, SolutionFile) delegate here in one line, so
what a notebook shows is built in one place, from the same columns the b. file has
(engine/frames.py).
"""
from __future__ import annotations

import html
import math
from typing import TYPE_CHECKING, Any, Optional, Sequence

if TYPE_CHECKING:
    import matplotlib.axes
    import pandas

    from .frames import DiagramSource, SolutionsSource
    from .results import Bifurcation, SolutionFile
    from .runner import Result

__all__ = ["result_html", "bifurcation_html", "solutions_html", "plot_diagram",
           "plot_solutions"]

#: point types that are not bifurcations: left unmarked in a plot
_PLAIN = ("", "RG")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    if v is None or (hasattr(v, "__class__") and v.__class__.__name__ == "NAType"):
        return ""
    return str(v)


def _table(frame: "pandas.DataFrame", caption: str) -> str:
    """A plain HTML table of `frame`'s rows (no pandas styling: it renders anywhere)."""
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in frame.columns)
    body = []
    for row in frame.itertuples(index=False):
        cells = "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in row)
        body.append(f"<tr>{cells}</tr>")
    return (f"<table class='abhv-auto'><caption style='text-align:left'>{html.escape(caption)}"
            f"</caption><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>")


def _labelled(frame: "pandas.DataFrame") -> "pandas.DataFrame":
    return frame[frame["label"] > 0].drop(columns=["TY"])


def result_html(result: "Result") -> str:
    """A run: one caption line (name, points, status) and its labelled points."""
    from .frames import diagram_frame
    frame = diagram_frame(result)
    status = ""
    if result.kernel is not None:
        from .kernel import status_text
        status = "; " + status_text(result.kernel.status, "")
    caption = (f"run {result.name}: {len(result.points)} points, "
               f"{len(result.sections)} branch section(s){status}")
    return _table(_labelled(frame), caption)


def bifurcation_html(bif: "Bifurcation") -> str:
    """A b. file: its labelled points."""
    from .frames import diagram_frame
    frame = diagram_frame(bif)
    caption = f"{bif.path or 'bifurcation diagram'}: {len(frame)} points in {len(bif)} section(s)"
    return _table(_labelled(frame), caption)


def solutions_html(sols: "SolutionFile") -> str:
    """An s. file: one row per labelled solution (label, type, BR, PT, NTPL, PAR)."""
    import pandas as pd
    rows = []
    for s in sols:
        row = {"label": s.lab, "type": s.type_name, "branch": s.ibr, "point": s.ntot,
               "ntpl": s.ntpl}
        for i in range(1, min(len(s.par), 11) + 1):
            name = (s.parnames or {}).get(i, f"PAR({i})")
            if i in (s.parnames or {}) or i <= 2 or (i == 11 and s.ntpl > 1):
                row[name] = float(s.par[i - 1])
        rows.append(row)
    frame = pd.DataFrame(rows)
    caption = f"{sols.path or 'solutions'}: {len(sols)} labelled solution(s)"
    return _table(frame, caption) if rows else f"<p>{html.escape(caption)}</p>"


def plot_diagram(source: "DiagramSource", x: Optional[str] = None, y: Optional[str] = None,
                 ax: Optional["matplotlib.axes.Axes"] = None, **line_kw: Any
                 ) -> "matplotlib.axes.Axes":
    """The bifurcation diagram of a Result or a Bifurcation: `y` against `x` (default the
    b. file's first two columns: the continuation parameter and the norm), stable
    stretches solid, unstable dashed, bifurcation points marked with their type.
    Returns the matplotlib Axes."""
    import matplotlib.pyplot as plt
    import numpy as np
    from .frames import FRAME_KEYS, diagram_frame
    frame = diagram_frame(source)
    values = [c for c in frame.columns if c not in FRAME_KEYS]
    x = x or values[0]
    y = y or values[1]
    for name in (x, y):
        if name not in frame.columns:
            raise KeyError(f"no column {name!r}; the diagram has {', '.join(values)}")
    if ax is None:
        ax = plt.figure().add_subplot()
    new_section = (frame["point"].diff() != 1) | (frame["branch"].diff() != 0)
    section = np.cumsum(new_section.to_numpy())
    color = line_kw.pop("color", None)
    for k in np.unique(section):
        part = frame[section == k]
        stable = part["stable"].fillna(False).to_numpy(dtype=bool)
        c = color or f"C{(k - 1) % 10}"
        xs, ys = part[x].to_numpy(), part[y].to_numpy()
        # a run of equal stability, including the next point so the line is unbroken
        start = 0
        for i in range(1, len(part) + 1):
            if i == len(part) or stable[i] != stable[start]:
                stop = min(i + 1, len(part))
                ax.plot(xs[start:stop], ys[start:stop], color=c,
                        linestyle="-" if stable[start] else "--", **line_kw)
                start = i
    special = frame[~frame["type"].isin(_PLAIN) & (frame["label"] > 0)]
    for px, py, name in zip(special[x], special[y], special["type"]):
        ax.plot(px, py, "o", color="k", markersize=4)
        ax.annotate(name, (px, py), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    return ax


def plot_solutions(source: Any, state: Optional[str] = None,
                   labels: Optional[Sequence[int]] = None, x: str = "t",
                   ax: Optional["matplotlib.axes.Axes"] = None, **line_kw: Any
                   ) -> "matplotlib.axes.Axes":
    """The labelled solutions of a Result, a SolutionFile, an s. file or a solutions
    Dataset (`source`, a SolutionsSource or an xarray.Dataset): one
    state (default the first) against the mesh time t (or another state, x='y'), one
    line per label.  Returns the matplotlib Axes."""
    import matplotlib.pyplot as plt
    from .frames import solutions_dataset
    ds = source if hasattr(source, "data_vars") else solutions_dataset(source)
    states = [str(s) for s in ds["state"].values]
    state = state or states[0]
    if state not in states or (x != "t" and x not in states):
        raise KeyError(f"no state {state if state not in states else x!r}; states: "
                       f"{', '.join(states)}")
    if ax is None:
        ax = plt.figure().add_subplot()
    for lab in (labels if labels is not None else ds["label"].values):
        sol = ds.sel(label=lab)
        n = int(sol["ntpl"])
        xs = sol["t"].values[:n] if x == "t" else sol["u"].sel(state=x).values[:n]
        ys = sol["u"].sel(state=state).values[:n]
        ax.plot(xs, ys, "o" if n == 1 else "-", label=f"{sol['type'].item()}{int(lab)}",
                **line_kw)
    ax.set_xlabel(x)
    ax.set_ylabel(state)
    ax.legend(fontsize=8)
    return ax
