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
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pfdem.io.atomic import atomic_path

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
(docs/performance.md, "Start-up and figures of the main job")."""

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


class _Discard:
    """A file that forgets what is written to it."""

    def write(self, data: Any) -> int:
        return len(data)

    def seek(self, offset: int, whence: int = 0) -> int:  # marks a file object for matplotlib
        return 0


def predraw(fig: Figure) -> None:
    """Draw ``fig`` as :func:`save` does (style, resolution, canvas) into memory, without a
    file and without the banner of :func:`figure_note`: the canvas keeps its renderer and
    text layouts, and the axes their tick objects, for the draw that saves the figure."""
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)  # its own: savefig then draws on it, not on a temporary one
    with matplotlib.rc_context(STYLE):
        fig.savefig(cast(IO[bytes], _Discard()), format="rgba")


def save(fig: Figure, path: Path) -> Path:
    note = _NOTE.get()
    if note:
        title = fig.get_suptitle()
        fig.suptitle(f"{note}\n{title}" if title else note, color="tab:red", fontsize=9)
        if fig.get_layout_engine() is None:  # a fixed layout: make room for the banner
            fig.subplots_adjust(top=fig.subplotpars.top - NOTE_ROOM)
    fmt = path.suffix.lstrip(".")
    options: dict[str, Any] = {}
    if fmt == "png":
        options["pil_kwargs"] = {"compress_level": PNG_COMPRESS_LEVEL}
    with matplotlib.rc_context(STYLE), atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, **options)
    return path
