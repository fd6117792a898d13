"""A run's figures: dispatch on the scenario name, one drawing code path for two sources.

Each figure module's ``draw(record, out_dir)`` takes a :class:`~pfdem.io.run_data.RunRecord`:
at the end of a run the driver hands over the record it holds in memory
(:func:`draw_finished_run`); ``pfdem plot DIR`` reads the same record from the folder alone
(:func:`redraw_run`). A run that did not reach its end (interrupted, failed, killed, still
running) is drawn from what its folder has (its series so far, its snapshots), and every
figure says so in a red banner.

A figure module whose figures need every snapshot (the packing's movie) names the reduction
it needs of each as its ``figure_frame`` (the function its scenario's
:meth:`~pfdem.scenarios.base.Scenario.figure_frame` applies in memory).
"""

from __future__ import annotations

import importlib
import json
import logging
from pathlib import Path
from types import ModuleType

from pfdem.io.lock import RunFolderBusyError, RunFolderLock
from pfdem.io.run_data import RunRecord, read_run_record
from pfdem.io.run_folder import FIGURES_DIR, META_FILE, RunFolder
from pfdem.plots.style import figure_note

log = logging.getLogger(__name__)

_FIGURE_MODULES = {
    "grain_on_plate": "pfdem.plots.grain_on_plate",
    "indentation": "pfdem.plots.indentation",
    "packing": "pfdem.plots.packing",
    "planar_front": "pfdem.plots.planar_front",
}


def figure_module(scenario: str) -> ModuleType:
    """The figure module of ``scenario`` (imported on first use)."""
    if scenario not in _FIGURE_MODULES:
        raise ValueError(f"no figures registered for scenario {scenario!r}")
    return importlib.import_module(_FIGURE_MODULES[scenario])


def redraw_run(run_dir: str | Path) -> list[Path]:
    """Draw every figure of the run in ``run_dir/figures`` from the folder alone; returns the
    files written."""
    run_dir = Path(run_dir)
    scenario = json.loads((run_dir / META_FILE).read_text())["scenario"]
    module = figure_module(scenario)
    out = run_dir / FIGURES_DIR
    out.mkdir(exist_ok=True)
    folder = RunFolder(run_dir)
    note = partial_note(folder)
    if note:
        log.warning("%s: %s", run_dir, note)
    record = read_run_record(folder, getattr(module, "figure_frame", None))
    with figure_note(note):
        written: list[Path] = module.draw(record, out)
    return written


def draw_finished_run(run_dir: str | Path, record: RunRecord | None) -> list[Path]:
    """Draw the figures of the run that has just finished in ``run_dir`` from ``record``
    (its results in memory); from the folder when there is none (a resumed run)."""
    if record is None:
        return redraw_run(run_dir)
    out = Path(run_dir) / FIGURES_DIR
    out.mkdir(exist_ok=True)
    written: list[Path] = figure_module(record.scenario).draw(record, out)
    return written


def partial_note(folder: RunFolder) -> str | None:
    """None for a finished run, else what the figures show (status, time reached)."""
    if folder.is_finished():
        return None
    status = folder.read_summary().get("status", "unknown")
    if status == "running":
        try:
            with RunFolderLock(folder.path):
                status = "stopped without finishing (killed?)"
        except RunFolderBusyError:
            status = "still running"
    series = folder.read_series()
    reached = float(series["time_s"][-1]) if series.get("time_s") is not None else 0.0
    return f"PARTIAL: run {status}, series up to t = {reached:.4g} s"
