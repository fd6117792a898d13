"""Redraw a run's figures from its folder (no re-run): dispatch on the scenario name.

A run that did not reach its end (interrupted, failed, killed, still running) is drawn from
what it has (its series so far, its snapshots), and every figure says so in a red banner.
"""

from __future__ import annotations

import importlib
import json
import logging
from pathlib import Path

from pfdem.io.lock import RunFolderBusyError, RunFolderLock
from pfdem.io.run_folder import FIGURES_DIR, META_FILE, RunFolder
from pfdem.plots.style import figure_note

log = logging.getLogger(__name__)

_FIGURE_MODULES = {
    "grain_on_plate": "pfdem.plots.grain_on_plate",
    "indentation": "pfdem.plots.indentation",
    "packing": "pfdem.plots.packing",
    "planar_front": "pfdem.plots.planar_front",
}


def redraw_run(run_dir: str | Path) -> list[Path]:
    """Draw every figure of the run in ``run_dir/figures``; returns the files written."""
    run_dir = Path(run_dir)
    meta = json.loads((run_dir / META_FILE).read_text())
    scenario = meta["scenario"]
    if scenario not in _FIGURE_MODULES:
        raise ValueError(f"no figures registered for scenario {scenario!r}")
    module = importlib.import_module(_FIGURE_MODULES[scenario])
    (run_dir / FIGURES_DIR).mkdir(exist_ok=True)
    note = partial_note(RunFolder(run_dir))
    if note:
        log.warning("%s: %s", run_dir, note)
    with figure_note(note):
        written: list[Path] = module.draw(run_dir)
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
