"""A pool worker whose main module loaded numba before the initializer can still compile.

Spawn imports the parent's main module (the ``pfdem`` script) in each worker before the pool
initializer runs; when that import loads numba, its pool size is already fixed, and numba
re-reads NUMBA_NUM_THREADS at every compilation. The first compilation in such a worker (a
fresh install, no numba cache) used to fail with "Cannot set NUMBA_NUM_THREADS to a different
value once the threads have been launched".
"""

from __future__ import annotations

import os
import subprocess
import sys

_WORKER = """
import os
import numba
from pfdem.campaigns.executors import _init_worker

_init_worker(1, os.getppid())


@numba.njit(parallel=True)  # not cached: compiled here, so numba re-reads its environment
def total(x):
    s = 0.0
    for i in numba.prange(x.size):
        s += x[i]
    return s


import numpy as np

print(total(np.ones(1000)), numba.get_num_threads(), os.environ["OMP_NUM_THREADS"])
"""


def test_worker_with_numba_loaded_before_its_initializer_compiles_on_one_thread():
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    done = subprocess.run(
        [sys.executable, "-c", _WORKER], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    total, numba_threads, omp_threads = done.stdout.split()
    assert float(total) == 1000.0
    assert int(numba_threads) == 1
    assert omp_threads == "1"
