"""Shared matplotlib set-up: headless backend, readable publication style, atomic saving.

Figures are :class:`~matplotlib.figure.Figure` objects made without pyplot (no global figure
manager to close, and pyplot's import, a third of matplotlib's, stays off the run path). A
figure built early and drawn once into memory (:func:`predraw`, :mod:`pfdem.plots.prepared`)
gets an Agg canvas of its own: its renderer, and the text layouts cached for it, then last
to the draw that saves it.
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any, cast

import matplotlib

matplotlib.use("Agg")
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from pfdem.io.atomic import atomic_path
from pfdem.plots.png import png_bytes

STYLE = {
    "figure.dpi": 120,
    "savefig.dpi": 200,
    "font.size": 10,
    "axes.labelsize": 11,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.frameon": False,
}


PNG_COMPRESS_LEVEL = 1
"""zlib level of the PNG files (lossless at any level: the same pixels). Pillow's default, 6,
spent 0.06 s of CPU of the main job's 0.65 s of figures for files 15-30 % smaller
(docs/performance.md, "Start-up and figures of the main job"); the rows' filter is
:mod:`pfdem.plots.png`'s."""

NOTE_ROOM = 0.08
"""Fraction of a fixed-layout figure's height given up to the banner of :func:`figure_note`."""

_NOTE: contextvars.ContextVar[str | None] = contextvars.ContextVar("figure_note", default=None)


@contextlib.contextmanager
def figure_note(text: str | None) -> Iterator[None]:
    """Every figure saved inside the block carries ``text`` as a red banner on top (e.g. that
    it shows a partial run)."""
    token = _NOTE.set(text)
    try:
        yield
    finally:
        _NOTE.reset(token)


def new_figure(
    ncols: int = 1,
    nrows: int = 1,
    width: float = 5.0,
    height: float = 3.6,
    margins: Mapping[str, float] | None = None,
) -> tuple[Figure, Any]:
    """A figure of ``nrows`` × ``ncols`` axes, each ``width`` × ``height`` inches.

    By default matplotlib's constrained layout places the axes at every draw (it measures
    every tick label, about half of a simple figure's cost); ``margins`` (keywords of
    :meth:`~matplotlib.figure.Figure.subplots_adjust`: ``left``, ``right``, ``bottom``,
    ``top``, ``wspace``, ``hspace``, as fractions of the figure) fixes the layout instead,
    for figures whose labels have a known extent.
    """
    with matplotlib.rc_context(STYLE):
        fig = Figure(
            figsize=(width * ncols, height * nrows),
            layout="constrained" if margins is None else None,
        )
        if margins is not None:
            fig.subplots_adjust(**margins)
        axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


class _Capture:
    """A file that keeps (a view of) the last thing written to it: the RGBA buffer that
    matplotlib's ``rgba`` format writes."""

    def __init__(self) -> None:
        self.data: Any = None

    def write(self, data: Any) -> int:
        self.data = data
        return len(data)

    def seek(self, offset: int, whence: int = 0) -> int:  # marks a file object for matplotlib
        return 0


def render_pixels(fig: Figure) -> NDArray[np.uint8]:
    """``fig`` drawn as ``savefig`` draws it (style, resolution, canvas): its RGBA pixels, rows
    × columns × 4 (a view of the canvas's buffer, valid until its next draw)."""
    sink = _Capture()
    with matplotlib.rc_context(STYLE):
        fig.savefig(cast(IO[bytes], sink), format="rgba")
    return np.asarray(sink.data)


def predraw(fig: Figure) -> None:
    """Draw ``fig`` as :func:`save` does (style, resolution, canvas) into memory, without a
    file and without the banner of :func:`figure_note`: the canvas keeps its renderer and
    text layouts, and the axes their tick objects, for the draw that saves the figure."""
    own_canvas(fig)
    render_pixels(fig)


def own_canvas(fig: Figure) -> FigureCanvasAgg:
    """``fig``'s Agg canvas, made where it has none: ``savefig`` then draws on it (keeping its
    renderer and text layouts), not on a temporary one."""
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    return cast(FigureCanvasAgg, fig.canvas)


def save(fig: Figure, path: Path) -> Path:
    """Save ``fig`` as ``path`` (its suffix the format; atomically), with the banner of
    :func:`figure_note` where one is set. A PNG is encoded by :func:`pfdem.plots.png.png_bytes`
    from the pixels matplotlib renders for it (the same image as ``savefig``'s file, in a
    third of the encoding time); other formats by ``savefig``."""
    note = _NOTE.get()
    if note:
        title = fig.get_suptitle()
        fig.suptitle(f"{note}\n{title}" if title else note, color="tab:red", fontsize=9)
        if fig.get_layout_engine() is None:  # a fixed layout: make room for the banner
            fig.subplots_adjust(top=fig.subplotpars.top - NOTE_ROOM)
    fmt = path.suffix.lstrip(".")
    if fmt == "png":
        return write_png(render_pixels(fig), path)
    with matplotlib.rc_context(STYLE), atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt)
    return path


def has_note() -> bool:
    """Whether figures saved now carry the banner of :func:`figure_note` (which changes
    their title and, for a fixed layout, their axes' positions)."""
    return bool(_NOTE.get())


def write_png(pixels: NDArray[np.uint8], path: Path) -> Path:
    """The RGBA ``pixels`` of a figure rendered at the style's resolution as the PNG file
    ``path`` (atomically), as :func:`save` writes it."""
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    data = png_bytes(pixels, STYLE["savefig.dpi"], {"Software": software}, PNG_COMPRESS_LEVEL)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path
