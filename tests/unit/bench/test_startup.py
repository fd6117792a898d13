"""``main_job_startup``: the import time is the sum of the top-level entries of the report."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import pfdem.bench as bench
from pfdem.bench.startup import COMMAND_BUDGET_S, startup_result, top_level_import_s

REPORT = """\
import time: self [us] | cumulative | imported package
import time:       100 |        100 |   encodings.aliases
import time:       200 |        300 | encodings
import time:        50 |       1000 |     numpy.core
import time:       400 |       2000 |   numpy
import time:      1000 |       5000 | pfdem.cli
junk line
import time:        10 |         10 | netCDF4
"""


def test_import_time_counts_top_level_entries_once() -> None:
    assert abs(top_level_import_s(REPORT) - 5310e-6) < 1e-12


def test_import_time_of_a_real_report_is_positive_and_below_the_wall_time() -> None:
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import json, csv"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert 0.0 < top_level_import_s(done.stderr) < 10.0


def test_startup_benchmark_is_registered_by_default() -> None:
    assert "main_job_startup" in bench.benchmark_names()


def _split(imports: float, physics: float, figures: float) -> dict[str, object]:
    return {
        "imports_s": imports,
        "physics_s": physics,
        "files_wait_s": 0.0,
        "figures_s": figures,
        "figures_drawn_by": "child process",
    }


def test_the_verdict_is_the_best_command_wall_time_against_the_issue_budget() -> None:
    # imports and figures twice the physics, yet within budget: time to solution is met
    fast = startup_result(
        [1.5, 1.3, 1.4], [2.0, 2.0, 2.0], _split(0.4, 0.2, 0.4), quick=False, library_floor=0.8
    )
    assert fast["passed"] is True and fast["value"] == 1.3
    assert fast["baseline"] == COMMAND_BUDGET_S == 4.0 / 3.0
    assert abs(fast["speedup_vs_issue_era"] - 4.0 / 1.3) < 1e-12
    assert fast["imports_over_physics"] == 2.0
    # the time above the libraries' floor, against the issue-era command's above the same
    assert abs(fast["above_library_floor_s"] - 0.5) < 1e-12
    assert abs(fast["above_floor_speedup_vs_issue_era"] - (4.0 - 0.8) / 0.5) < 1e-12
    # small imports and figures next to a long physics: still the whole command that counts
    slow = startup_result(
        [2.5, 2.4, 2.6], [3.0, 3.0, 3.0], _split(0.1, 2.0, 0.1), quick=False, library_floor=0.8
    )
    assert slow["passed"] is False and slow["ratio"] == 2.4 / COMMAND_BUDGET_S
    quick = startup_result([2.5], [3.0], _split(0.1, 2.0, 0.1), quick=True, library_floor=0.8)
    assert quick["passed"] is None


def test_the_library_floor_is_a_fresh_interpreter_with_a_cached_kernel() -> None:
    from pfdem.bench.startup import library_floor_s

    floor = library_floor_s(repeats=1)
    assert 0.05 < floor < 60.0  # an interpreter started, imported numba and ran a kernel


def test_the_bytecode_cache_is_written_before_the_timed_runs() -> None:
    import importlib.util

    import pfdem.cli
    from pfdem.bench.startup import compile_bytecode

    cached = Path(importlib.util.cache_from_source(pfdem.cli.__file__))
    if not os.access(cached.parent.parent, os.W_OK):
        pytest.skip("a read-only install: its bytecode comes from the installer")
    cached.unlink(missing_ok=True)
    assert compile_bytecode() and cached.exists()
