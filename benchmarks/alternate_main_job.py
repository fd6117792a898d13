"""The main job of several checkouts, alternated: time to solution side by side.

    python benchmarks/alternate_main_job.py ROUNDS NAME=SRC [NAME=SRC ...]

``SRC`` is a checkout's ``src`` folder (e.g. ``git worktree add --detach /tmp/era 44d9e3f``,
then ``era=/tmp/era/src``; warm each checkout's numba cache with one round first). Each
round runs, from each checkout's root, ``PYTHONPATH=SRC python -m pfdem.cli run
examples/indentation.toml --out DIR --force --no-progress`` with this interpreter, the order
reversed every other round, and prints the command's wall time, the stepping
(``wall_time_s`` of summary.json), the figures (``figures_wall_time_s`` of meta.json), who
drew them, the rate and the load; then the best and median per checkout and, for each
checkout after the first, its ratio to the first: of the bests, and the median and range of
the ratios within a round (runs taken seconds apart, so the host's drift cancels).

Python's bytecode cache: the command imports ~76 of pfdem's modules and the figure process
more. Where ``PYTHONDONTWRITEBYTECODE`` is set (as in the development sandbox) and a checkout
has no ``__pycache__/*.pyc`` yet, each run compiles them (~0.1-0.2 s of CPU per process).
Run each checkout once with the variable unset to write them (``env -u
PYTHONDONTWRITEBYTECODE``), as any install that compiles (``pip install .``) or a first run
does.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one_run(src: Path) -> tuple[float, dict, dict]:
    """Wall time [s], summary and meta of one main job of the checkout ``src``."""
    out = Path(tempfile.mkdtemp()) / "run"
    command = [sys.executable, "-m", "pfdem.cli", "run", "examples/indentation.toml"]
    command += ["--out", str(out), "--force", "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    subprocess.run(command, cwd=src.parent, env=env, capture_output=True, check=True)
    wall = time.perf_counter() - t0
    summary = json.loads((out / "summary.json").read_text())
    meta = json.loads((out / "meta.json").read_text())
    return wall, summary, meta


def main(argv: list[str]) -> None:
    rounds = int(argv[0])
    trees = [(name, Path(src)) for name, src in (arg.split("=", 1) for arg in argv[1:])]
    walls: dict[str, list[float]] = {name: [] for name, _ in trees}
    for k in range(rounds):
        for name, src in trees if k % 2 == 0 else trees[::-1]:
            wall, summary, meta = one_run(src)
            walls[name].append(wall)
            print(
                f"{k} {name:8s} wall {wall:.3f} stepping {summary['wall_time_s']:.3f} "
                f"figures {meta.get('figures_wall_time_s', float('nan')):.3f} "
                f"{meta.get('figures_drawn_by')} x{meta.get('figure_drawers')} "
                f"rate {summary['rate_m_per_s']!r} load {os.getloadavg()[0]:.2f}",
                flush=True,
            )
    first = trees[0][0]
    for name, values in walls.items():
        line = f"{name}: best {min(values):.3f} median {statistics.median(values):.3f} s"
        if name != first:  # each round's ratio to the first checkout: the host's drift cancels
            ratios = [v / w for v, w in zip(values, walls[first], strict=True)]
            line += (
                f"; / {first}: best {min(values) / min(walls[first]):.2f}, per-round median "
                f"{statistics.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f})"
            )
        print(line)


if __name__ == "__main__":
    main(sys.argv[1:])
