"""Figure layout shared by the figure families: where legends go, readable log ticks."""
from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import Locator, LogLocator, MaxNLocator


def _renderer(fig: Figure):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return FigureCanvasAgg(fig).get_renderer()


def legends_right(fig: Figure, legends: list, right: float = 0.66) -> None:
    """Lay the axes out in the left ``right`` of the figure, then give each (axes, legend
    options) a legend just right of everything that axes draws (its labels included): never
    over a curve or a label. A legend wider than the room left is given room: the figure is
    widened by the overflow, the axes keeping their width."""
    renderer = _renderer(fig)
    for _ in range(3):
        for ax, _options in legends:
            if ax.get_legend() is not None:
                ax.get_legend().remove()
        fig.tight_layout(rect=(0, 0, right, 1))
        placed = []
        for ax, options in legends:
            x1 = ax.get_tightbbox(renderer).x1
            x = ax.transAxes.inverted().transform((x1, 0.0))[0]
            placed.append(ax.legend(loc="upper left", bbox_to_anchor=(x + 0.01, 1.0), borderaxespad=0.0, **options))
        over = max((leg.get_window_extent(renderer).x1 for leg in placed), default=0.0) - fig.bbox.x1
        if over <= 0:
            return
        width = fig.get_figwidth()
        grown = width + (over + 6.0) / fig.dpi
        right *= width / grown
        fig.set_figwidth(grown)


def legend_below(fig: Figure, *groups: tuple[list, list], fontsize: float = 7, wrap: tuple = (62,)) -> None:
    """Lay the axes out over the whole width of the figure and give it legends below them,
    one per (handles, labels) group, stacked in order from the top down: each in as many
    columns (up to four) as fit the width, its labels wrapped at ``wrap[i]`` characters (the
    last for the rest). The figure is made taller by the legends' height, so the axes keep
    theirs and no canvas is left empty beside a short legend."""
    renderer = _renderer(fig)
    placed = []
    for i, (handles, labels) in enumerate(g for g in groups if g[0]):
        width = wrap[min(i, len(wrap) - 1)]
        labels = [textwrap.fill(lab, width, subsequent_indent="  ", break_on_hyphens=False, break_long_words=False)
                  for lab in labels]
        for ncol in (4, 3, 2, 1):
            legend = fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=fontsize, frameon=False,
                                borderaxespad=0.2)
            box = legend.get_window_extent(renderer)
            if box.width <= fig.bbox.width - 8 or ncol == 1:
                break
            legend.remove()
        if box.width > fig.bbox.width - 8:
            fig.set_figwidth((box.width + 12) / fig.dpi)
        placed.append((legend, box.height / fig.dpi))
    height = fig.get_figheight()
    extra = sum(h for _, h in placed) + (6 / fig.dpi if placed else 0.0)
    fig.set_figheight(height + extra)
    y = 0.0
    for legend, h in reversed(placed):  # the last group at the bottom
        legend.set_bbox_to_anchor((0.5, y / (height + extra)), transform=fig.transFigure)
        y += h
    fig.tight_layout(pad=0.5, h_pad=1.2, rect=(0, extra / (height + extra), 1, 1))


class ReadableLogTicks(Locator):
    """Major ticks of a log axis that label at least three values in view: the 1-2-5 steps of
    each decade where the view holds three of them, else every whole multiple of a decade,
    else (a view well inside one decade) evenly spaced round values."""

    def __call__(self):
        return self.tick_values(*self.axis.get_view_interval())

    def tick_values(self, vmin, vmax):
        lo, hi = sorted((vmin, vmax))
        for subs in ((1.0, 2.0, 5.0), np.arange(1.0, 10.0)):
            ticks = LogLocator(subs=subs, numticks=12).tick_values(lo, hi)
            inside = ticks[(ticks >= lo) & (ticks <= hi)]
            if len(inside) >= 3:
                return ticks
        return MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
