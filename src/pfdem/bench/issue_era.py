"""The main job against the issue-era code, measured side by side in one run (opt-in).

Issue 11 asks for the default indentation run 3× faster in time to solution than when it was
filed. ``main_job_startup`` (:mod:`pfdem.bench.startup`) compares the command with a fixed
budget, 4/3 s, which a host that runs 20 % slower for a few minutes misses whatever the code.
This benchmark measures the ratio instead: it extracts the issue-era code
(:data:`ISSUE_ERA_COMMIT`, ``git archive`` of ``src`` and ``examples`` from this checkout's
history into a temporary folder), warms its numba and bytecode caches and this checkout's
with one untimed run each (the era's first run compiles its kernels: about a minute), then
runs ``python -m pfdem.cli run examples/indentation.toml`` of each :data:`ROUNDS` times,
alternated (the order reversed every other round), with this interpreter and packages. Each
round's ratio (era / this code, runs seconds apart: the host's drift cancels) is kept; the
benchmark passes when their median reaches :data:`ISSUE_GOAL_SPEEDUP`. Both codes write the
same run folder; the rates are reported (bit-identical on this code across runs).

It needs the repository's history (a git checkout, not an installed package): without it the
result says so (``passed: None``).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

from pfdem.bench.startup import (
    ISSUE_GOAL_SPEEDUP,
    compile_bytecode,
    repository_root,
    timed_command,
)

ISSUE_ERA_COMMIT = "44d9e3f"
"""The code when issue 11 was filed (before its first pass)."""
ROUNDS = 6
"""Alternated rounds of the two commands (3 in quick mode)."""


def extract_issue_era(root: Path, into: Path, commit: str = ISSUE_ERA_COMMIT) -> Path | None:
    """``src`` and ``examples`` of ``commit`` extracted into ``into``; None where ``root`` is
    no git checkout holding that commit."""
    archive = into / "era.tar"
    with archive.open("wb") as fh:
        done = subprocess.run(
            ["git", "-C", str(root), "archive", "--format=tar", commit, "src", "examples"],
            stdout=fh,
            stderr=subprocess.DEVNULL,
            check=False,
        )
    if done.returncode != 0:
        return None
    tree = into / "era"
    with tarfile.open(archive) as tar:
        if hasattr(tarfile, "data_filter"):  # Python >= 3.11.4: refuse links out of the tree
            tar.extractall(tree, filter="data")
        else:  # git's own archive of this repository
            tar.extractall(tree)
    return tree


def _command(tree: Path, out: Path) -> tuple[list[str], dict[str, str]]:
    config = str(tree / "examples" / "indentation.toml")
    command = [sys.executable, "-m", "pfdem.cli", "run", config, "--out", str(out), "--force"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return [*command, "--no-progress"], {**env, "PYTHONPATH": str(tree / "src")}


def _run(tree: Path, out: Path) -> tuple[float, float]:
    """Wall time [s] of one command of ``tree``, and its rate [m/s]."""
    command, env = _command(tree, out)
    wall, _, _ = timed_command(command, env=env)
    return wall, float(json.loads((out / "summary.json").read_text())["rate_m_per_s"])


def era_result(walls: dict[str, list[float]], rates: dict[str, list[float]]) -> dict[str, Any]:
    """The benchmark's result from the alternated rounds' wall times of ``"this"`` and
    ``"era"`` (same length, round by round) and their rates."""
    ratios = [e / t for e, t in zip(walls["era"], walls["this"], strict=True)]
    median = statistics.median(ratios)
    return {
        "value": median,
        "unit": "x, the issue-era command's wall time over this code's (median of rounds)",
        "baseline": ISSUE_GOAL_SPEEDUP,
        "baseline_is": "issue 11's goal for the main job's time to solution",
        "ratio": median / ISSUE_GOAL_SPEEDUP,
        "target": 1.0,
        "passed": median >= ISSUE_GOAL_SPEEDUP,
        "rounds": len(ratios),
        "round_ratios": ratios,
        "ratio_of_bests": min(walls["era"]) / min(walls["this"]),
        "this_wall_s": walls["this"],
        "era_wall_s": walls["era"],
        "this_rates_m_per_s": sorted(set(rates["this"])),
        "era_rates_m_per_s": sorted(set(rates["era"])),
        "issue_era_commit": ISSUE_ERA_COMMIT,
        "bytecode": "cached for both codes (written by their first, untimed run)",
    }


def issue_era_benchmark(quick: bool = False) -> dict[str, Any]:
    """This checkout's main job against :data:`ISSUE_ERA_COMMIT`'s, alternated rounds."""
    root = repository_root()
    with tempfile.TemporaryDirectory() as tmp:
        era = extract_issue_era(root, Path(tmp))
        if era is None:
            return {
                "value": None,
                "unit": "x",
                "baseline": ISSUE_GOAL_SPEEDUP,
                "baseline_is": "issue 11's goal for the main job's time to solution",
                "ratio": None,
                "target": 1.0,
                "passed": None,
                "skipped": f"no git history with {ISSUE_ERA_COMMIT} at {root}",
            }
        compile_bytecode()
        trees = {"this": root, "era": era}
        outs = {name: Path(tmp) / f"run-{name}" for name in trees}
        for name, tree in trees.items():  # numba's and Python's caches of each code
            _run(tree, outs[name])
        walls: dict[str, list[float]] = {"this": [], "era": []}
        rates: dict[str, list[float]] = {"this": [], "era": []}
        for k in range(3 if quick else ROUNDS):
            for name in ("this", "era") if k % 2 == 0 else ("era", "this"):
                wall, rate = _run(trees[name], outs[name])
                walls[name].append(wall)
                rates[name].append(rate)
    return era_result(walls, rates)
