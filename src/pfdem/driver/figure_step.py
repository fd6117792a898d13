"""The figures at the end of a run, drawn while the run's last files are being written.

After the last step the run has queued its final snapshot, checkpoint and series.csv
(:mod:`pfdem.io.background`); their fsyncs and renames wait on the disk. The figures need
none of them when they are drawn from memory (:class:`~pfdem.io.run_data.RunRecord`), so
:meth:`FigureStep.start` starts them at once, in the figure process (handed over, the run
goes on) or in the run's own process (drawn now, the writer thread finishing beside it), and
:meth:`FigureStep.finish`, called once the files and ``summary.json`` are on disk, waits for
them and records ``figures_wall_time_s`` (from the end of the stepping until the figures are
on disk), ``figures_drawn_by``, ``figure_drawers`` (1, or 2 where the figure process
split them, :mod:`pfdem.plots.drawers`) and ``figures_prepared`` (how many the figure
process had built from the run's preview, :mod:`pfdem.plots.prepared`) in ``meta.json``.
A run without a record in memory (a resumed one) is drawn from its folder in
:meth:`FigureStep.finish`, after ``summary.json``.
An error of the figures is raised by :meth:`FigureStep.finish`, after the run's results are
written, as before the figures were started early.

Before a fresh run steps, :func:`send_preview` gives the figure process the initial state,
from which it builds the figures and draws them into memory during the run
(:mod:`pfdem.plots.prepared`), so that at the end it only applies the final record.
"""

from __future__ import annotations

import logging
import time
from typing import TYPE_CHECKING

from pfdem.io.run_data import RunRecord, preview_record, snapshot_in_memory
from pfdem.io.run_folder import RunFolder
from pfdem.plots.figure_process import import_figure_modules

if TYPE_CHECKING:
    from pfdem.plots.figure_process import FigureProcess
    from pfdem.scenarios.base import Scenario

log = logging.getLogger(__name__)


def send_preview(child: FigureProcess, scenario: Scenario) -> None:
    """Send ``child`` the scenario's current state (a fresh run's first snapshot, as
    :class:`~pfdem.driver.simulation.Simulation` will write it) as the run's preview
    (:meth:`~pfdem.plots.figure_process.FigureProcess.preview`); ~2 ms here, the writing is
    done by a thread. The figures do not need it: a failure is logged, not raised."""
    try:
        coords, fields = scenario.snapshot()
        initial = snapshot_in_memory(0, scenario.time_s, coords, fields, scenario.snapshot_attrs())
        child.preview(preview_record(scenario.name, initial))
    except Exception as exc:  # the figures are drawn at the end without it
        log.warning("no preview for the figure process (%s: %s)", type(exc).__name__, exc)


class FigureStep:
    """One run's figures: :meth:`start` after the last step, :meth:`finish` at the end."""

    def __init__(self, folder: RunFolder, child: FigureProcess | None) -> None:
        self.folder = folder
        self.child = child
        self._record: RunRecord | None = None
        self._t0 = 0.0
        self._error: Exception | None = None
        if child is None:  # imported before the clock starts, as in the figure process
            try:
                import_figure_modules()
            except Exception as exc:  # raised by finish(), once the results are written
                self._error = exc

    def start(self, record: RunRecord | None) -> None:
        """Start the figures of ``record`` (the run's results in memory); with None they are
        drawn from the folder by :meth:`finish`."""
        self._t0 = time.perf_counter()
        self._record = record
        if record is None or self._error is not None:
            return
        if self.child is not None:
            self.child.start_drawing(self.folder.path, record)
            return
        from pfdem.plots.run_figures import draw_finished_run

        try:
            draw_finished_run(self.folder.path, record)
        except Exception as exc:  # raised by finish(), once the results are written
            self._error = exc

    def finish(self) -> None:
        """Wait for the figures (or draw them from the folder), then record their time."""
        if self._error is not None:
            raise self._error
        if self._record is None:
            if self.child is not None:
                self.child.draw(self.folder.path, None)
            else:
                from pfdem.plots.run_figures import draw_finished_run

                draw_finished_run(self.folder.path, None)
        elif self.child is not None:
            self.child.finish_drawing()
        self.folder.update_meta(
            figures_wall_time_s=time.perf_counter() - self._t0,
            figures_drawn_by="child process" if self.child is not None else "run process",
            figure_drawers=self.child.drawers if self.child is not None else 1,
            figures_prepared=self.child.prepared if self.child is not None else 0,
        )
