"""A figure redrawn on its background (:mod:`pfdem.plots.redraw`) has the pixels of a full
draw when every changed artist is listed and keeps the background elsewhere (it is a redraw
of those artists alone); that the prepared fields map is saved from one is tested in
``test_prepared_figures.py``."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

from pfdem.plots.redraw import Background, predraw_without, redraw, warm_up
from pfdem.plots.style import new_figure, render_pixels

MARGINS = {"left": 0.15, "right": 0.95, "bottom": 0.15, "top": 0.85}


def _figure(values: np.ndarray, title: str) -> tuple[Figure, list[Artist]]:
    """A line from spine to spine, and a title: what changes, in drawing order (the spines,
    which the line's ends touch, after it)."""
    fig, axes = new_figure(margins=MARGINS)
    ax = axes[0, 0]
    (line,) = ax.plot(np.arange(values.size), values)
    ax.set_xlim(0, 9)
    ax.set_ylim(-1, 1)
    ax.set_xlabel("x [m]")
    return fig, [line, *ax.spines.values(), fig.suptitle(title)]


def test_a_redraw_of_every_changed_artist_has_the_pixels_of_a_full_draw() -> None:
    start, end = np.zeros(10), np.sin(np.arange(10.0))
    fig, changing = _figure(start, "t = 0")
    background = predraw_without(fig, changing)
    line, title = changing[0], changing[-1]
    assert isinstance(line, Line2D) and isinstance(title, Text)
    line.set_ydata(end)
    title.set_text("t = 3 day")
    fresh, _ = _figure(end, "t = 3 day")
    assert np.array_equal(redraw(fig, background), render_pixels(fresh))


def test_a_redraw_keeps_the_background_where_nothing_listed_changed() -> None:
    fig, changing = _figure(np.zeros(10), "t = 0")
    background = predraw_without(fig, changing)
    fig.axes[0].set_xlabel("another label, not listed")
    redrawn = redraw(fig, background).copy()
    assert not np.array_equal(redrawn, render_pixels(fig))  # a full draw shows the label
    assert np.array_equal(redraw(fig, background), redrawn)


def test_a_background_of_another_size_is_refused() -> None:
    fig, changing = _figure(np.zeros(10), "t = 0")
    background = predraw_without(fig, changing)
    smaller = Background(background.pixels[:-1], background.changing)
    with pytest.raises(ValueError, match="resized since"):
        redraw(fig, smaller)


def test_a_figure_with_a_layout_engine_is_refused() -> None:
    fig, axes = new_figure()
    (line,) = axes[0, 0].plot([0, 1], [0, 1])
    with pytest.raises(ValueError, match="layout engine"):
        predraw_without(fig, [line])


def test_a_warm_up_stops_when_asked_and_the_redraw_is_the_same() -> None:
    start, end = np.zeros(10), np.cos(np.arange(10.0))
    fig, changing = _figure(start, "t = 0")
    background = predraw_without(fig, changing)
    asked: list[int] = []

    def stop() -> bool:  # the record comes once two artists are drawn
        asked.append(len(asked))
        return len(asked) > 2

    assert not warm_up(fig, background, stop) and len(asked) == 3
    assert warm_up(fig, background)  # nothing asks it to stop: every artist drawn
    line = changing[0]
    assert isinstance(line, Line2D)
    line.set_ydata(end)
    fresh, _ = _figure(end, "t = 0")
    assert np.array_equal(redraw(fig, background), render_pixels(fresh))
