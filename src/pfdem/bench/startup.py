"""Where the main job's wall time goes besides the physics: start-up imports and figures.

``pfdem run examples/indentation.toml`` runs in a fresh interpreter under ``python -X
importtime`` (what a user's command pays; the OS file cache is warm). Three times of that
one run are compared:

- imports: the sum of the top-level entries of the import-time report, i.e. every module
  import of the whole command, lazy ones included (the report's own overhead counts too, so
  this is an upper bound);
- physics: ``wall_time_s`` of ``summary.json`` (the stepping loop with its outputs);
- figures: ``figures_wall_time_s`` of ``meta.json`` (drawing and saving them at the end).

The ratios imports/physics and figures/physics are what the benchmark reports, with
targets; before issue 11 they were about 1.4 and 1.5 (imports 1.4 s, figures 1.5 s,
physics about 1 s on a quiet machine).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

IMPORT_RATIO_TARGET = 0.75
"""Start-up imports at most 3/4 of the physics time of the same run."""
FIGURE_RATIO_TARGET = 0.5
"""Figures at most half of the physics time of the same run."""

_TOP_LEVEL = re.compile(r"^import time:\s+\d+ \|\s+(\d+) \| (\S+)$")


def top_level_import_s(report: str) -> float:
    """Seconds spent importing, from a ``-X importtime`` report: the sum of the cumulative
    times (µs) of the entries that no other import contains (one space before the name)."""
    total_us = 0
    for line in report.splitlines():
        match = _TOP_LEVEL.match(line)
        if match:
            total_us += int(match.group(1))
    return total_us * 1e-6


def _root() -> Path:
    return Path(__file__).resolve().parents[3]


def startup_benchmark(quick: bool = False) -> dict[str, Any]:
    """Imports and figures of the main job as ratios of its physics time (one run)."""
    overrides = ["--set", "run.end_time_s=21600"] if quick else []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        command = [
            sys.executable,
            "-X",
            "importtime",
            "-m",
            "pfdem.cli",
            "run",
            str(_root() / "examples" / "indentation.toml"),
            "--out",
            str(out),
            "--no-progress",
            *overrides,
        ]
        t0 = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            tail = done.stderr.strip().splitlines()[-5:]
            raise RuntimeError(f"the main job failed (exit {done.returncode}): {tail}")
        summary = json.loads((out / "summary.json").read_text())
        meta = json.loads((out / "meta.json").read_text())
    imports = top_level_import_s(done.stderr)
    physics = float(summary["wall_time_s"])
    figures = float(meta["figures_wall_time_s"])
    import_ratio, figure_ratio = imports / physics, figures / physics
    passed = None
    if not quick:  # 6 simulated hours: too little physics for the ratios to mean much
        passed = import_ratio <= IMPORT_RATIO_TARGET and figure_ratio <= FIGURE_RATIO_TARGET
    return {
        "value": imports + figures,
        "unit": "s wall (imports + figures)",
        "baseline": physics,
        "baseline_is": "physics (summary wall_time_s) of the same run",
        "ratio": (imports + figures) / physics,
        "target": IMPORT_RATIO_TARGET + FIGURE_RATIO_TARGET,
        "passed": passed,
        "config": "examples/indentation.toml" + (" (quick: 6 h simulated)" if quick else ""),
        "imports_s": imports,
        "figures_s": figures,
        "physics_s": physics,
        "command_wall_s": wall,
        "import_ratio": import_ratio,
        "import_ratio_target": IMPORT_RATIO_TARGET,
        "figure_ratio": figure_ratio,
        "figure_ratio_target": FIGURE_RATIO_TARGET,
        "figures_from": "memory (the run's own arrays, no snapshot re-read)",
    }
