"""A prepared figure saved by redrawing only what its finish changes (blitting).

A figure built from the run's preview (:mod:`pfdem.plots.prepared`) keeps most of its pixels
when the record arrives: the fields map of the main job changes its four meshes, three of its
colour bars and its title, not its axes, ticks, labels or the phase field's bar. Drawing the
whole figure again spends most of its time on those (matplotlib's tick and text layout of 8
axes). :func:`predraw_without` draws the figure once with the changing artists hidden and keeps
those pixels (the *background*); after the finish has updated the artists, :func:`redraw` puts
the background back and draws them alone, as a full draw would, to the same pixels. Where
there is time before the record comes, :func:`warm_up` draws them once beforehand, so that the
redraw finds their ticks and text layouts made (docs/performance.md, "Sixth pass: the fields
map redrawn where it changed").

The figure needs a fixed layout (a layout engine would place the axes anew without the
hidden artists). The same pixels hold when every changed artist is listed, each drawn after
all that it covers (an axes' spines after its mesh, as the axes draws them), and nothing else
overlaps them; ``tests/unit/plots/test_prepared_figures.py`` checks it against a fresh draw of the
record, ``tests/unit/plots/test_redraw.py`` on a figure of its own.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import matplotlib
import numpy as np
from numpy.typing import NDArray

from pfdem.plots.style import STYLE, own_canvas, render_pixels

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class Background:
    """A figure's pixels without its changing artists, and those artists in drawing order."""

    pixels: NDArray[np.uint8]
    """RGBA, rows × columns × 4 at the saving resolution (``savefig.dpi`` of the style)."""
    changing: tuple[Artist, ...]


@contextlib.contextmanager
def _hidden(artists: Sequence[Artist]) -> Iterator[None]:
    for artist in artists:
        artist.set_visible(False)
    try:
        yield
    finally:
        for artist in artists:
            artist.set_visible(True)


def predraw_without(fig: Figure, changing: Sequence[Artist]) -> Background:
    """Draw ``fig`` into memory (as :func:`pfdem.plots.style.predraw`) without the visible
    artists of ``changing``, and keep those pixels as the background. The artists are drawn
    first by :func:`redraw` (their tick objects and text layouts made then), unless
    :func:`warm_up` has drawn them once over the background already."""
    if fig.get_layout_engine() is not None:
        raise ValueError(
            "a figure with a layout engine places its axes by what is drawn: it cannot be "
            "drawn without some of its artists; give it fixed margins (new_figure(margins=...))"
        )
    shown = tuple(artist for artist in changing if artist.get_visible())
    own_canvas(fig)
    with _hidden(shown):
        pixels = render_pixels(fig).copy()
    return Background(pixels, shown)


def warm_up(fig: Figure, background: Background, stop: Callable[[], bool] = lambda: False) -> bool:
    """Draw the changing artists once each (over whatever the buffer holds: the pixels are
    not kept), for what matplotlib keeps of a draw (tick objects, text layouts, fonts), until
    ``stop()``, asked before each; True when all were drawn. The main job's fields map is
    then finished in 0.110-0.132 s of CPU instead of 0.142-0.151 s
    (``python benchmarks/fields_map_finish.py``)."""
    with matplotlib.rc_context(STYLE), _saving_resolution(fig):
        renderer = own_canvas(fig).get_renderer()
        for artist in background.changing:
            if stop():
                return False
            artist.draw(renderer)
    return True


def redraw(fig: Figure, background: Background) -> NDArray[np.uint8]:
    """The pixels of ``fig`` as :func:`pfdem.plots.style.render_pixels` gives them, drawn as
    the background with its changing artists over it (a view of the canvas's buffer, valid
    until its next draw)."""
    with matplotlib.rc_context(STYLE), _saving_resolution(fig):
        renderer = own_canvas(fig).get_renderer()
        buffer = np.asarray(renderer.buffer_rgba())
        if buffer.shape != background.pixels.shape:
            raise ValueError(
                f"the figure is {buffer.shape[1]} x {buffer.shape[0]} pixels, its background "
                f"{background.pixels.shape[1]} x {background.pixels.shape[0]}: resized since"
            )
        buffer[...] = background.pixels
        for artist in background.changing:
            artist.draw(renderer)
        return buffer


@contextlib.contextmanager
def _saving_resolution(fig: Figure) -> Iterator[None]:
    """``fig`` at the resolution ``savefig`` draws it at (its transforms follow)."""
    dpi = fig.dpi
    fig.dpi = STYLE["savefig.dpi"]
    try:
        yield
    finally:
        fig.dpi = dpi
