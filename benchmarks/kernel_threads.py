"""Which threads run the fused Allen-Cahn step: CPU ticks per thread of this process.

    python benchmarks/kernel_threads.py [SECONDS]

Builds the 512² two-phase model of ``pfdem bench --only allen_cahn_step``, forces the thread
policy to two threads, steps for SECONDS (default 1.5) and prints each thread's CPU ticks
(``/proc/self/task/*/stat``, Linux). With a parallel build the pool's worker has about as
many ticks as the main thread; a serial build loaded in its place (numba's shared cache
entry, fixed by :mod:`pfdem.jit_variants`) leaves the workers at 0.
"""

from __future__ import annotations

import os
import sys
import time

import pfdem.thread_policy as thread_policy
from pfdem.bench.phasefield import _coupled_model


def thread_ticks() -> dict[str, int]:
    """User + system clock ticks of every thread of this process."""
    ticks = {}
    for tid in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{tid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        ticks[tid] = int(fields[11]) + int(fields[12])
    return ticks


def main(seconds: float) -> None:
    thread_policy.parallel_threads = lambda n_items, min_items=0: 2  # type: ignore[assignment]
    model = _coupled_model(512, 2)
    model.step(1e-4)  # kernels loaded, thread pool started
    before, t0, steps = thread_ticks(), time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        model.step(1e-4)
        steps += 1
    after = thread_ticks()
    print(f"{1e3 * (time.perf_counter() - t0) / steps:.3f} ms per step over {steps} steps")
    for tid, ticks in after.items():
        print(f"thread {tid}: {ticks - before.get(tid, 0)} ticks")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 1.5)
