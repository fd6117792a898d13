"""The main job with its figure process and without, alternated: is the child worth it here?

    python benchmarks/figure_process_choice.py [ROUNDS]
    taskset -c 0 python benchmarks/figure_process_choice.py [ROUNDS]   # one allowed core

Each round runs ``pfdem run examples/indentation.toml --out DIR --force --no-progress`` twice
in fresh interpreters, with :func:`pfdem.thread_policy.allowed_cores` forced to 2 (the figure
process and two drawers) and to 1 (the figures drawn in the run's process after the
stepping), the order swapped every other round, and prints each command's wall and CPU time
(user + system of it and its children) and the load; then the range per choice. Load the
machine from outside (other work, ``yes > /dev/null &``) to see the choice under load.
"""

from __future__ import annotations

import os
import sys
import tempfile

from pfdem.bench.startup import timed_command

_FORCED_RUN = """
import sys
import pfdem.thread_policy as policy
policy.allowed_cores = lambda: {cores}
import pfdem.driver.runner as runner
runner.allowed_cores = policy.allowed_cores
import pfdem.cli as cli
sys.argv = ["pfdem", "run", "examples/indentation.toml", "--out", {out!r}, "--force",
            "--no-progress"]
sys.exit(cli.console_main())
"""


def one_run(cores: int) -> tuple[float, float]:
    """Wall and CPU time [s] of one main job with the choice forced to ``cores``
    (:func:`pfdem.bench.startup.timed_command`)."""
    out = os.path.join(tempfile.mkdtemp(), "run")
    command = [sys.executable, "-c", _FORCED_RUN.format(cores=cores, out=out)]
    wall, cpu, _ = timed_command(command)
    return wall, cpu


def main(rounds: int) -> None:
    walls: dict[int, list[float]] = {2: [], 1: []}
    for k in range(rounds):
        for cores in (2, 1) if k % 2 == 0 else (1, 2):
            wall, cpu = one_run(cores)
            walls[cores].append(wall)
            label = "figure process" if cores == 2 else "run's process "
            print(f"{k} {label} wall {wall:.3f} s cpu {cpu:.3f} s load {os.getloadavg()[0]:.2f}")
    for cores, label in ((2, "figure process"), (1, "run's process")):
        print(f"{label}: {min(walls[cores]):.3f}-{max(walls[cores]):.3f} s")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
