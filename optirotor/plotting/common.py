"""What every figure module of :mod:`optirotor.plotting` shares: figure and panel
factories (matplotlib imported when a figure is made) and the operating-band shading."""

from __future__ import annotations

import functools


def plain_text(figure_function):
    """Decorate a figure function so that every text of its figure is shown as written:
    names come from problem files, and matplotlib would parse "$...$" in them as mathtext
    (a name such as "d$^$" made the figure, and the report, fail)."""

    @functools.wraps(figure_function)
    def draw(*args, **kwargs):
        from matplotlib.text import Text

        figure = figure_function(*args, **kwargs)
        numbers = set()  # tick labels and offsets are the axes' own (log ticks are mathtext)
        for ax in figure.axes:
            for axis in (ax.xaxis, ax.yaxis):
                numbers.add(axis.offsetText)
                for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                    numbers.update((tick.label1, tick.label2))
        for text in figure.findobj(Text):
            if text not in numbers:
                text.set_parse_math(False)
        return figure

    return draw


def _figure(size=(7.0, 4.5)):
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    return figure, figure.add_subplot()


def _two_panels(size=(7.0, 6.0)):
    """A figure with two panels sharing the x axis."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    return figure, top, bottom


def _finish_two_panels(figure, top, bottom, top_label: str, bottom_label: str, x_label: str,
                       title: str, legend_columns: int = 1):
    """Axis labels, title, grids and legends of a two-panel figure; returns the figure."""
    top.set_ylabel(top_label)
    bottom.set_ylabel(bottom_label)
    bottom.set_xlabel(x_label)
    top.set_title(title)
    for ax in (top, bottom):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8 if legend_columns == 1 else 7, ncol=legend_columns)
    return figure


def _shade(ax, bands: list[tuple[str, float, float, float | str]],
           vertical: bool = False) -> None:
    """Shade each (name, min_hz, max_hz, margin) band and, lighter, its margin ("api684":
    none drawn, the margin depends on the critical)."""
    span = ax.axvspan if vertical else ax.axhspan
    for i, (name, lo, hi, margin) in enumerate(bands):
        margin = margin if isinstance(margin, float) else 0.0
        span(lo * (1 - margin), hi * (1 + margin), color="tab:orange", alpha=0.12, lw=0,
             label="band with margin" if i == 0 else None)
        span(lo, hi, color="tab:orange", alpha=0.3, lw=0,
             label=f"operating band {name}" if i == 0 else None)
