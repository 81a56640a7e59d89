"""One plotting style for every figure of the study.

    style     rcParams, colours, the output format (png/pdf/svg), `new_figure`,
              `save_figure` (lays out, places labels, saves, or hands the figure to
              `capture()` for the layout tests), angle wrapping, axis-scale choice.
    placement `mark` (a special point with a label the placer moves clear of data and
              of other labels, with a leader), `place_inset` (an inset where no data is),
              `figure_legend` (legend outside the axes from the artists actually drawn).
    layout    `check_layout(fig)`: the layout rules as a list of problems (empty = good).

A new figure module draws with matplotlib as usual and then:

    from abhv_auto.study.figures import new_figure, save_figure, mark, figure_legend
    fig, axes = new_figure(1, 2, figsize=(11, 4))
    ln, = axes[0].plot(x, y, label="stable equilibria")
    mark(axes[0], x0, y0, "H", color="tab:purple", marker="D")   # placed at save time
    figure_legend(fig)                                             # below the axes
    save_figure(fig, outdir / "name.png")                          # -> name.<format>
"""
from .style import (DEG, FORMATS, capture, current_format, new_figure, output_format,
                    save_figure, set_format, unit_label, use_style, wrap_deg)
from .placement import figure_legend, mark, place_inset
from .layout import check_layout

__all__ = ["DEG", "FORMATS", "capture", "current_format", "new_figure", "output_format",
           "save_figure", "set_format", "unit_label", "use_style", "wrap_deg", "figure_legend",
           "mark", "place_inset", "check_layout"]
