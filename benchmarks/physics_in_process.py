"""The main job's stepping timed warm, in one process (figures off).

    python benchmarks/physics_in_process.py [ROUNDS] [--profile]

Runs ``pfdem.run("examples/indentation.toml", ..., ["output.figures=false"])`` ROUNDS times
(default 4) and prints each round's wall and CPU time, ``wall_time_s`` of its summary (the
stepping loop) and the rate; the first round includes numba's cache loads. With
``--profile``, the last round under cProfile (40 entries by own time).
"""

from __future__ import annotations

import cProfile
import logging
import pstats
import shutil
import sys
import tempfile
import time

from pfdem.api import run


def main(argv: list[str]) -> None:
    logging.disable(logging.WARNING)
    rounds = int(argv[0]) if argv and argv[0].isdigit() else 4
    profile = "--profile" in argv
    out = tempfile.mkdtemp() + "/run"
    profiler = cProfile.Profile()
    for k in range(rounds):
        shutil.rmtree(out, ignore_errors=True)
        if profile and k == rounds - 1:
            profiler.enable()
        wall, cpu = time.perf_counter(), time.process_time()
        result = run("examples/indentation.toml", out, ["output.figures=false"], progress=False)
        profiler.disable()
        print(
            f"round {k}: wall {time.perf_counter() - wall:.3f} s, "
            f"cpu {time.process_time() - cpu:.3f} s, "
            f"stepping {result.summary['wall_time_s']:.3f} s, "
            f"rate {result.summary['rate_m_per_s']!r}"
        )
    if profile:
        pstats.Stats(profiler).sort_stats("tottime").print_stats(40)


if __name__ == "__main__":
    main(sys.argv[1:])
