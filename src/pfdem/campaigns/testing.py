"""A synthetic case function for testing campaigns without running a simulation.

:func:`synthetic_case` reads a ``[synthetic]`` table from the case's config and returns
``{"y": a * x**b, ...}``. It can also misbehave on purpose, for one specific case:

* ``fail_when_x = 0.3`` -- raise :class:`RuntimeError` when ``x == 0.3``;
* ``kill_when_x = 0.3`` and ``kill_flag = "/path"`` -- ``SIGKILL`` its own process at once
  when ``x == 0.3`` and the file ``kill_flag`` exists (delete the file to let a re-run finish),
  after ``kill_after_s`` seconds (default 0);
* ``sleep_s`` -- sleep before returning (to keep several cases in flight).

Use it with a resolver that does not need a registered scenario, :func:`identity_resolve`.
"""

from __future__ import annotations

import copy
import os
import signal
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pfdem.campaigns.case_run import CaseTask


def identity_resolve(mapping: Mapping[str, Any]) -> dict[str, Any]:
    """A resolver that accepts any mapping as it is (deep copy)."""
    return copy.deepcopy(dict(mapping))


def synthetic_case(task: CaseTask) -> dict[str, Any]:
    """``y = a x^b`` from ``task.config["synthetic"]``, plus the worker's thread settings."""
    p = task.config["synthetic"]
    x = float(p["x"])
    # the killer dies after ``kill_after_s`` (default at once), well before the others'
    # ``sleep_s`` ends, so that the case on the other worker is still in flight when the pool
    # breaks: the bystander path is then exercised every time
    if "kill_when_x" in p and x == float(p["kill_when_x"]) and Path(p["kill_flag"]).exists():
        time.sleep(float(p.get("kill_after_s", 0.0)))
        os.kill(os.getpid(), signal.SIGKILL)
    if p.get("sleep_s"):
        time.sleep(float(p["sleep_s"]))
    if "fail_when_x" in p and x == float(p["fail_when_x"]):
        raise RuntimeError(f"synthetic failure at x = {x}")
    Path(task.run_dir).mkdir(parents=True, exist_ok=True)
    (Path(task.run_dir) / "ran.txt").write_text(f"{os.getpid()}\n", encoding="utf-8")
    if p.get("report_numba"):
        import numba

        numba_threads = int(numba.get_num_threads())
    else:
        numba_threads = 0
    a, b = float(p.get("a", 2.0)), float(p.get("b", 1.0))
    return {
        "status": "completed",
        "y": a * x**b,
        "y_theory": a * x**b,
        "pid": os.getpid(),
        "numba_num_threads_env": int(os.environ.get("NUMBA_NUM_THREADS", "0")),
        "numba_threads": numba_threads,
        "malloc_trim_threshold_set": int("MALLOC_TRIM_THRESHOLD_" in os.environ),
    }
