"""``main_job_startup``: the import time is the sum of the top-level entries of the report."""

from __future__ import annotations

import subprocess
import sys

import pfdem.bench as bench
from pfdem.bench.startup import top_level_import_s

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
