"""Figures built before the run ends: from a preview of the run, finished with its record.

Most of a figure's drawing time does not depend on the run's results: the figure, its axes
and colour bars, their labels and tick objects, the fonts' text layouts (cached by the
figure's own Agg canvas, :func:`pfdem.plots.style.predraw`). The figure process
(:mod:`pfdem.plots.figure_process`) gets a *preview* of the run when it starts: a
:class:`~pfdem.io.run_data.RunRecord` holding the initial state as its first and last
snapshot (:func:`pfdem.io.run_data.preview_record`: empty summary and series). While the run
steps it builds each figure that can be prepared and draws it once into memory; at the end
it applies the final record (data, colour limits, labels, legends) and saves. That leaves
only what changed to draw: the main job's fields map is finished in 0.21 s of CPU against
0.50-0.57 s for a fresh draw (docs/performance.md, "Fifth pass").

A figure module lists its figures as ``FIGURES``, one :class:`FigureSpec` each, in the order its
``draw`` writes them. A figure with ``prepare`` (``prepare(preview) -> finish``, ``finish
(record, out) -> Path``) is prepared; the others are drawn as they are without a preview. A
figure whose frame does not depend on the run (``frame_only``: a time series' axes and labels)
is prepared before the preview comes, while the run still builds its scenario and the figure
process would otherwise wait (``prepare(None)``).
A prepared figure is finished to the same pixels as ``draw`` on the same record (tested in
``tests/unit/plots/test_prepared_figures.py``); ``finish`` draws afresh what it cannot
update (another grid).
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pfdem.plots.redraw import predraw_without, redraw, warm_up
from pfdem.plots.style import has_note, predraw, save, write_png

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure

    from pfdem.io.run_data import RunRecord

DrawOne = Callable[["RunRecord", Path], Path]
"""Draws one figure of a record into a folder; returns the file."""


@dataclass(frozen=True)
class FigureSpec:
    """One entry of a figure module's ``FIGURES``."""

    draw: DrawOne
    """Draws the figure from a record alone."""
    seconds: float
    """Its measured draw time [s] (balances two drawers, :mod:`pfdem.plots.drawers`)."""
    prepare: Callable[[RunRecord | None], DrawOne] | None = None
    """Builds the figure from a preview (None for a ``frame_only`` one) and draws it into
    memory; returns its ``finish``."""
    finish_seconds: float | None = None
    """The measured time of ``finish`` once prepared [s] (``seconds`` when None)."""
    frame_only: bool = False
    """``prepare`` uses nothing of the preview (it is called with None, before the preview)."""


def prepare_figures(
    figures: Sequence[FigureSpec],
    preview: RunRecord | None,
    stop: Callable[[], bool] = lambda: False,
    done: Collection[int] = (),
) -> dict[int, DrawOne]:
    """``finish`` of each figure that has ``prepare``, by index, the figure that saves the
    most time first, leaving out those in ``done`` (prepared already); with ``preview`` None
    only the ``frame_only`` ones. Before each, ``stop()`` (the record, or the preview, has
    come: the rest is drawn afresh, no later than by waiting for their preparation). Then,
    until ``stop()``, each prepared figure's :meth:`PreparedFigure.warm_up` (asking
    ``stop()`` before each artist it draws). A
    figure whose preparation fails is drawn afresh at the end; its traceback goes to the
    error output (the run shows it), since a failure here is a bug of the figure, not of
    the run."""
    prepared: dict[int, DrawOne] = {}
    for index in sorted(range(len(figures)), key=lambda i: -_saved_seconds(figures[i])):
        figure = figures[index]
        if figure.prepare is None or index in done:
            continue
        if preview is None and not figure.frame_only:
            continue
        if stop():
            break
        try:
            prepared[index] = figure.prepare(None if figure.frame_only else preview)
        except Exception:
            sys.stderr.write(f"preparing {figure.draw.__name__} from the preview failed:\n")
            traceback.print_exc()
    for finish in prepared.values():  # then, with time left, what makes their finish faster
        if isinstance(finish, PreparedFigure):
            finish.warm_up(stop)
    return prepared


def _saved_seconds(figure: FigureSpec) -> float:
    """How much sooner the figure is drawn once prepared [s]."""
    if figure.prepare is None or figure.finish_seconds is None:
        return 0.0
    return figure.seconds - figure.finish_seconds


def drawing_functions(
    figures: Sequence[FigureSpec], prepared: Mapping[int, DrawOne]
) -> list[tuple[DrawOne, float]]:
    """For each figure, what draws it now (its ``finish`` when prepared, else ``draw``) and
    how long that takes [s]."""
    chosen: list[tuple[DrawOne, float]] = []
    for index, figure in enumerate(figures):
        finish = prepared.get(index)
        if finish is None:
            chosen.append((figure.draw, figure.seconds))
        else:
            seconds = figure.seconds if figure.finish_seconds is None else figure.finish_seconds
            chosen.append((finish, seconds))
    return chosen


class PreparedFigure:
    """The ``finish`` of a figure built from a preview (:func:`finished_once`): called as
    ``finish(record, out)``, once; :meth:`warm_up` uses time left before the record."""

    def __init__(
        self,
        fig: Figure,
        fill: Callable[[RunRecord], bool],
        name: str,
        draw: DrawOne,
        changing: Callable[[], Sequence[Artist]] | None,
    ) -> None:
        self.fig, self.fill, self.name, self.draw = fig, fill, name, draw
        self.background = None
        if changing is not None and name.endswith(".png"):
            self.background = predraw_without(fig, changing())
        else:
            predraw(fig)
        self.warm = self.background is None  # a predrawn figure has nothing left to warm
        self.used = False

    def warm_up(self, stop: Callable[[], bool] = lambda: False) -> None:
        """Draw the changing artists once each until ``stop()`` (:func:`redraw.warm_up`): the
        finish then draws them faster. Nothing to do for a figure drawn whole."""
        if not self.warm and self.background is not None:
            self.warm = warm_up(self.fig, self.background, stop)

    def __call__(self, record: RunRecord, out: Path) -> Path:
        if self.used:
            raise RuntimeError(f"the prepared {self.name} has already been finished")
        self.used = True
        if not self.fill(record):
            return self.draw(record, out)
        if self.background is not None and not has_note():
            return write_png(redraw(self.fig, self.background), out / self.name)
        return save(self.fig, out / self.name)


def finished_once(
    fig: Figure,
    fill: Callable[[RunRecord], bool],
    name: str,
    draw: DrawOne,
    changing: Callable[[], Sequence[Artist]] | None = None,
) -> PreparedFigure:
    """The ``finish`` of a figure built from a preview: draws ``fig`` into memory now
    (:func:`~pfdem.plots.style.predraw`); ``finish(record, out)`` then calls ``fill(record)``
    (puts the record's data, limits and labels on the figure; False when it cannot: the
    figure is then drawn afresh with ``draw``) and saves ``fig`` as ``out/name``. Once only:
    the figure holds the record's data afterwards.

    With ``changing`` (the artists ``fill`` may change, in drawing order, for a PNG ``name``),
    the figure is drawn now without them and kept (:func:`pfdem.plots.redraw.predraw_without`),
    and ``finish`` redraws them alone on those pixels (:func:`~pfdem.plots.redraw.redraw`);
    the whole figure is drawn again where a banner is to be added
    (:func:`~pfdem.plots.style.figure_note`). Drawn now is only what does not change: the
    changing artists' first draw waits for :meth:`PreparedFigure.warm_up` or the finish,
    whichever comes first (the figure process warms up only while the record has not come,
    :func:`prepare_figures`)."""
    return PreparedFigure(fig, fill, name, draw, changing)
