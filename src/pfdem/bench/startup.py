"""Time to solution of the main job: ``pfdem run examples/indentation.toml``, the whole command.

Issue 11 asks for the default indentation run 3× faster in time to solution: the command took
≈ 4 s on a quiet machine when the issue was filed, so its budget is 4/3 s
(:data:`COMMAND_BUDGET_S`), wall time of the whole command as a user runs it (a fresh
interpreter, the OS file cache, numba's cache and Python's bytecode cache warm:
:func:`compile_bytecode`), figures included. The benchmark runs
the command :data:`REPEATS` times and passes when the best wall time is within the budget
(best of several, like the other entries' timings: the load of a shared machine only ever
adds time). It fails on a loaded machine: the budget is the issue's, for a quiet one.

One more run, under ``python -X importtime``, gives the split, printed beside the verdict
(not part of it):

- imports: the sum of the top-level entries of the import-time report of the command's
  process, i.e. every module import on its critical path, lazy ones included (numba's
  typing and lowering modules, loaded with the first cached kernel, among them; the
  report's own overhead counts too, so this is an upper bound). Where a second core is
  free, the figure process (:mod:`pfdem.plots.figure_process`) imports matplotlib beside
  the run, off that path (its cost shows in the command's CPU time, reported too); on a
  loaded machine the run draws them itself and the import counts here
  (``figures_drawn_by``);
- physics: ``wall_time_s`` of ``summary.json`` (the stepping loop, its outputs queued);
- files_wait: ``files_wait_s`` of ``meta.json`` (the wait for the last queued files after
  the figures were started);
- figures: ``figures_wall_time_s`` of ``meta.json`` (from the end of the stepping until the
  figures are on disk: handing the record over, drawing and saving).

The libraries' floor, measured in the same run (:func:`library_floor_s`, best of
:data:`REPEATS`): a fresh interpreter that imports numpy, numba and the scipy modules the run
uses and calls one cached numba kernel (numba's first call loads its typing and lowering
registries and imports scipy.linalg for BLAS: ~0.2 s each on this machine). No run of this
code can start its physics earlier; ``above_library_floor_s`` is the command's time beyond
it (pfdem's own imports, the physics, the figures), compared with the issue-era command's
(:data:`ISSUE_COMMAND_S` less the same floor) in ``above_floor_speedup_vs_issue_era``.

Before this benchmark measured the command, it passed on (imports + figures)/physics
≤ 1.25, a ratio that grows when the physics gets faster; ``imports_over_physics`` and
``figures_over_physics`` are still reported.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ISSUE_COMMAND_S = 4.0
"""The whole command on a quiet machine when issue 11 was filed [s]."""
ISSUE_GOAL_SPEEDUP = 3.0
"""Issue 11's goal for the main job: 3× faster in time to solution."""
COMMAND_BUDGET_S = ISSUE_COMMAND_S / ISSUE_GOAL_SPEEDUP
"""The budget of the whole command [s]."""
REPEATS = 3
"""Timed runs of the command; the best wall time is compared with the budget."""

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


def repository_root() -> Path:
    """The checkout this package runs from (its ``examples/``, ``campaigns/``, git history)."""
    return Path(__file__).resolve().parents[3]


def _command(quick: bool, out: Path, importtime: bool = False) -> list[str]:
    overrides = ["--set", "run.end_time_s=21600"] if quick else []
    profile = ["-X", "importtime"] if importtime else []
    config = str(repository_root() / "examples" / "indentation.toml")
    return [
        sys.executable,
        *profile,
        *["-m", "pfdem.cli", "run", config, "--out", str(out), "--force", "--no-progress"],
        *overrides,
    ]


_FLOOR_KERNEL = """
import numba


@numba.njit(cache=True)
def total(values):
    s = 0.0
    for v in values:
        s += v
    return s
"""

_FLOOR_SCRIPT = (
    "import numpy, numba, scipy.sparse, scipy.sparse.csgraph, scipy.sparse.linalg, "
    "floor_kernel; floor_kernel.total(numpy.ones(4))"
)


def library_floor_s(repeats: int = REPEATS) -> float:
    """Best wall time of a fresh interpreter that imports numpy, numba and the run's scipy
    modules and calls one numba kernel from its cache (compiled by a first, untimed call):
    the libraries' start-up, which every run pays before its first step [s]."""
    with tempfile.TemporaryDirectory() as tmp:
        Path(tmp, "floor_kernel.py").write_text(_FLOOR_KERNEL)
        command = [sys.executable, "-c", _FLOOR_SCRIPT]
        env = {**os.environ, "PYTHONPATH": tmp, "NUMBA_CACHE_DIR": str(Path(tmp, "cache"))}
        subprocess.run(command, env=env, check=True, capture_output=True)  # compiles
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(command, env=env, check=True, capture_output=True)
            best = min(best, time.perf_counter() - t0)
    return best


def compile_bytecode() -> bool:
    """Write pfdem's bytecode cache (``__pycache__/*.pyc``) where it is missing or stale, as
    an install that compiles does (``pip install .``); an editable install writes it at the
    first import, unless ``PYTHONDONTWRITEBYTECODE`` is set (as in the development sandbox):
    each run then compiles the ~76 modules of the main job and the figure process's, 0.1-0.27
    s of its time (docs/performance.md, "Sixth pass"). True when the cache is complete (False,
    e.g., for a read-only install, which has its bytecode from the installer)."""
    import compileall

    import pfdem

    return bool(compileall.compile_dir(Path(pfdem.__file__).parent, quiet=1))


def timed_command(
    command: list[str], env: dict[str, str] | None = None
) -> tuple[float, float, str]:
    """Wall and CPU time (user + system of the command and its figure process) of one run
    (in ``env``, by default this process's environment), and its error output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        tail = done.stderr.strip().splitlines()[-5:]
        raise RuntimeError(f"the main job failed (exit {done.returncode}): {tail}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stderr


def startup_result(
    walls: list[float],
    cpus: list[float],
    split: dict[str, Any],
    quick: bool,
    library_floor: float,
) -> dict[str, Any]:
    """The benchmark's result from the timed runs' wall and CPU times, the split of the
    profiled run (``imports_s``, ``physics_s``, ``figures_s``, ...) and the libraries' floor
    (:func:`library_floor_s`): passed when the best wall time is within
    :data:`COMMAND_BUDGET_S` (no verdict in quick mode)."""
    best = min(walls)
    physics = float(split["physics_s"])
    return {
        "value": best,
        "unit": f"s wall, the whole command (best of {len(walls)})",
        "baseline": COMMAND_BUDGET_S,
        "baseline_is": (
            f"issue 11's budget: the issue-era command ({ISSUE_COMMAND_S:g} s, quiet machine) "
            f"/ {ISSUE_GOAL_SPEEDUP:g}"
        ),
        "ratio": best / COMMAND_BUDGET_S,
        "target": 1.0,
        "passed": None if quick else best <= COMMAND_BUDGET_S,
        "config": "examples/indentation.toml" + (" (quick: 6 h simulated)" if quick else ""),
        "command_wall_s": walls,
        "command_cpu_s": cpus,
        "command_cpu_is": "user + system of the command and its figure process",
        "speedup_vs_issue_era": ISSUE_COMMAND_S / best,
        "library_floor_s": library_floor,
        "library_floor_is": (
            "fresh python: import numpy, numba, scipy.sparse(.csgraph, .linalg), one cached "
            "numba kernel called (best of the same count)"
        ),
        "above_library_floor_s": best - library_floor,
        "above_floor_speedup_vs_issue_era": (ISSUE_COMMAND_S - library_floor)
        / (best - library_floor),
        **split,
        "imports_over_physics": float(split["imports_s"]) / physics,
        "figures_over_physics": float(split["figures_s"]) / physics,
        "split_from": "one more run under python -X importtime",
        "figures_from": "memory (the run's own arrays, no snapshot re-read)",
    }


def startup_benchmark(quick: bool = False) -> dict[str, Any]:
    """The main job's whole command against issue 11's budget (best of :data:`REPEATS`),
    with the split of one profiled run."""
    walls: list[float] = []
    cpus: list[float] = []
    bytecode = compile_bytecode()  # as a user's install has it, like numba's warm cache
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        for _ in range(1 if quick else REPEATS):
            wall, cpu, _ = timed_command(_command(quick, out))
            walls.append(wall)
            cpus.append(cpu)
        _, _, report = timed_command(_command(quick, out, importtime=True))
        floor = library_floor_s(1 if quick else REPEATS)
        summary = json.loads((out / "summary.json").read_text())
        meta = json.loads((out / "meta.json").read_text())
    split = {
        "imports_s": top_level_import_s(report),
        "physics_s": float(summary["wall_time_s"]),
        "files_wait_s": meta.get("files_wait_s"),
        "figures_s": float(meta["figures_wall_time_s"]),
        "figures_drawn_by": meta.get("figures_drawn_by"),
        "figure_drawers": meta.get("figure_drawers"),
    }
    return {**startup_result(walls, cpus, split, quick, floor), "bytecode_compiled": bytecode}
