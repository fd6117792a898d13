"""Where the main job's wall time goes besides the physics: start-up imports and figures.

``pfdem run examples/indentation.toml`` runs in a fresh interpreter under ``python -X
importtime`` (what a user's command pays; the OS file cache and numba's cache are warm).
Three times of that one run are compared:

- imports: the sum of the top-level entries of the import-time report of the command's
  process, i.e. every module import on its critical path, lazy ones included (numba's
  typing and lowering modules, loaded with the first cached kernel, among them; the
  report's own overhead counts too, so this is an upper bound). Where a second core is
  free, the figure process (:mod:`pfdem.plots.figure_process`) imports matplotlib beside
  the run, off that path (its cost shows in the command's CPU time, reported too); on a
  loaded machine the run draws them itself and the import counts here
  (``figures_drawn_by``);
- physics: ``wall_time_s`` of ``summary.json`` (the stepping loop with its outputs);
- figures: ``figures_wall_time_s`` of ``meta.json`` (from the end of the stepping until the
  figures are on disk: handing the record over, drawing and saving).

The ratios imports/physics and figures/physics are what the benchmark reports, with
targets; before issue 11 they were about 1.4 and 1.5 (imports 1.4 s, figures 1.5 s,
physics about 1 s on a quiet machine). The issue's goal for the whole command, 3× faster
than its ≈ 4 s (quiet machine), is reported beside them (``issue_goal_command_s``,
``issue_goal_met``) but not made a target: the wall time of one command depends on the
machine's load, the ratios much less.
"""

from __future__ import annotations

import json
import re
import resource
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
ISSUE_COMMAND_S = 4.0
"""The whole command on a quiet machine when issue 11 was filed [s]."""
ISSUE_GOAL_SPEEDUP = 3.0
"""Issue 11's goal for the main job."""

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
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - children.ru_utime) + (after.ru_stime - children.ru_stime)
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
        "command_cpu_s": cpu,
        "command_cpu_is": "user + system of the command and its figure process",
        "issue_goal_command_s": ISSUE_COMMAND_S / ISSUE_GOAL_SPEEDUP,
        "issue_goal_met": wall <= ISSUE_COMMAND_S / ISSUE_GOAL_SPEEDUP,
        "import_ratio": import_ratio,
        "import_ratio_target": IMPORT_RATIO_TARGET,
        "figure_ratio": figure_ratio,
        "figure_ratio_target": FIGURE_RATIO_TARGET,
        "figures_from": "memory (the run's own arrays, no snapshot re-read)",
        "figures_drawn_by": meta.get("figures_drawn_by"),
    }
