"""The parallel and serial builds of a kernel have cache entries of their own
(:mod:`pfdem.jit_variants`): numba keys a function's cache by name, line, signature and CPU,
not by ``parallel``, so two builds of one function loaded each other's code."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pfdem import operators
from pfdem.jit_variants import PARALLEL_SUFFIX, parallel_and_serial
from pfdem.phasefield import kernels

PAIRS = [
    (kernels.allen_cahn_rate, kernels.allen_cahn_rate_serial),
    (kernels.allen_cahn_rate_2d, kernels.allen_cahn_rate_2d_serial),
    (kernels.finish_exchange, kernels.finish_exchange_serial),
    (kernels.fused_step_2d, kernels.fused_step_2d_serial),
    (operators._laplacian_2d, operators._laplacian_2d_serial),
    (operators._laplacian_3d, operators._laplacian_3d_serial),
]


@pytest.mark.parametrize("parallel, serial", PAIRS, ids=lambda d: d.py_func.__name__)
def test_the_two_builds_of_each_kernel_have_their_own_cache_files(parallel, serial) -> None:
    assert parallel.targetoptions.get("parallel") is True
    assert not serial.targetoptions.get("parallel")
    assert parallel.py_func.__code__ is serial.py_func.__code__  # one source, two builds
    assert parallel.py_func.__qualname__ == serial.py_func.__qualname__ + PARALLEL_SUFFIX
    assert parallel._cache._cache_file._index_path != serial._cache._cache_file._index_path


def test_the_copy_keeps_the_function() -> None:
    def scaled(x: float, factor: float = 2.0) -> float:
        """Doc."""
        return factor * x

    parallel, serial = parallel_and_serial(scaled)
    assert parallel(3.0) == serial(3.0) == 6.0
    assert parallel(3.0, 0.5) == 1.5
    assert parallel.py_func.__doc__ == "Doc."
    assert parallel.py_func.__module__ == scaled.__module__


_MODULE = textwrap.dedent(
    """
    import numba
    import numpy as np
    from pfdem.jit_variants import parallel_and_serial

    def double_py(x):
        out = np.empty_like(x)
        for i in numba.prange(x.size):
            out[i] = 2.0 * x[i]
        return out

    double, double_serial = parallel_and_serial(double_py)
    """
)

_CALL = textwrap.dedent(
    """
    import sys
    import numpy as np
    import variants
    which = getattr(variants, sys.argv[1])
    which(np.ones(8))
    print(sum(which.stats.cache_hits.values()), sum(which.stats.cache_misses.values()))
    """
)


def test_a_serial_build_cached_first_is_not_loaded_as_the_parallel_one(tmp_path: Path) -> None:
    """A fresh cache: a process compiles the serial build; the next process's parallel
    build must compile its own (a cache miss), not load the serial code (a hit)."""
    (tmp_path / "variants.py").write_text(_MODULE)
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    src = str(Path(operators.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tmp_path), src, env.get("PYTHONPATH")]))

    def call(name: str) -> tuple[int, int]:
        done = subprocess.run(
            [sys.executable, "-c", _CALL, name],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=300,
        )
        hits, misses = done.stdout.split()
        return int(hits), int(misses)

    assert call("double_serial") == (0, 1)  # compiled and cached
    assert call("double") == (0, 1)  # its own build, not the serial one's entry
    assert call("double") == (1, 0)  # and its own entry is reused
