"""A parallel and a serial numba build of one kernel, cached apart.

The thread policy (:mod:`pfdem.thread_policy`) runs a kernel serially on small grids or a
loaded machine and in parallel otherwise, so each such kernel is compiled twice from one
Python function: ``numba.njit(parallel=True, cache=True)`` and ``numba.njit(cache=True)``.
numba names a function's cache files after its module, qualified name and first line, and
keys the entries by signature and CPU, not by the ``parallel`` option: the two builds of one
function shared one cache entry, and whichever was compiled first was loaded by both. On a
cache written by the main job (11 395 cells: the serial build first), the "parallel" fused
Allen-Cahn step ran on one thread: ``pfdem bench --only allen_cahn_step`` measured two threads
at 0.93-1.02 of one, and 0.49 of one on a cache whose parallel build came first
(docs/performance.md, "The two builds of a kernel shared one cache entry").

:func:`parallel_and_serial` compiles the parallel build from a copy of the function whose
qualified name ends in :data:`PARALLEL_SUFFIX`, so it has cache files of its own.
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numba

PARALLEL_SUFFIX = "__parallel"
"""Appended to the qualified name of the parallel build's function (its cache file name)."""


def _renamed(py_func: Callable[..., Any], suffix: str) -> Callable[..., Any]:
    """A copy of ``py_func`` (same code, globals, defaults and closure) whose ``__name__``
    and ``__qualname__`` end in ``suffix``."""
    copy = types.FunctionType(
        py_func.__code__,
        py_func.__globals__,
        py_func.__name__ + suffix,
        py_func.__defaults__,
        py_func.__closure__,
    )
    copy.__qualname__ = py_func.__qualname__ + suffix
    copy.__kwdefaults__ = py_func.__kwdefaults__
    copy.__doc__ = py_func.__doc__
    copy.__module__ = py_func.__module__
    copy.__annotations__ = dict(py_func.__annotations__)
    return copy


def parallel_and_serial(py_func: Callable[..., Any]) -> tuple[Any, Any]:
    """``(numba.njit(parallel=True, cache=True), numba.njit(cache=True))`` of ``py_func``,
    each with cache files of its own (see the module)."""
    parallel = numba.njit(parallel=True, cache=True)(_renamed(py_func, PARALLEL_SUFFIX))
    serial = numba.njit(cache=True)(py_func)
    return parallel, serial
