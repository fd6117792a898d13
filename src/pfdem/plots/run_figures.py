"""Redraw a run's figures from its folder (no re-run): dispatch on the scenario name."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from pfdem.io.run_folder import FIGURES_DIR, META_FILE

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
    written: list[Path] = module.draw(run_dir)
    return written
