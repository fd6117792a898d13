"""Cap the threads of the OpenBLAS libraries loaded in this process (numerics only).

Vector reductions inside the Krylov solvers (``np.linalg.norm``, ``np.dot``) run on OpenBLAS,
which by default starts one thread per core for every call. On a loaded machine those threads
wait for cores and an AMG V-cycle of a 512² system ran up to 38× slower (issue 11). The
vectors of a solute solve are far too short to gain from threads, so the solvers run inside
:func:`limited_blas_threads`.

The OpenBLAS copies that NumPy and SciPy ship are found in ``/proc/self/maps`` (Linux) and set
through their ``*openblas_set_num_threads*`` entry points; elsewhere the context does nothing.
"""

from __future__ import annotations

import ctypes
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_SYMBOLS = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
)

_lock = threading.Lock()
_controls: list[tuple[object, object]] | None = None


def _find_controls() -> list[tuple[object, object]]:
    """(setter, getter) of every loaded OpenBLAS, found once per process."""
    global _controls
    if _controls is not None:
        return _controls
    paths: set[str] = set()
    maps = Path("/proc/self/maps")
    if maps.exists():
        for line in maps.read_text().splitlines():
            name = line.rsplit(maxsplit=1)[-1]
            if "openblas" in name.lower() and ".so" in name:
                paths.add(name)
    controls: list[tuple[object, object]] = []
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in _SYMBOLS:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes, setter.restype = [ctypes.c_int], None
                getter.argtypes, getter.restype = [], ctypes.c_int
                controls.append((setter, getter))
                break
    _controls = controls
    return controls


def blas_thread_counts() -> list[int]:
    """Current thread count of each loaded OpenBLAS (empty if none was found)."""
    return [int(getter()) for _, getter in _find_controls()]  # type: ignore[operator]


@contextmanager
def limited_blas_threads(n_threads: int = 1) -> Iterator[None]:
    """Run the block with at most ``n_threads`` OpenBLAS threads, then restore the counts."""
    if n_threads < 1:
        raise ValueError(f"n_threads must be >= 1, got {n_threads}")
    with _lock:
        controls = _find_controls()
        previous = [int(getter()) for _, getter in controls]  # type: ignore[operator]
        for (setter, _), old in zip(controls, previous, strict=True):
            setter(min(old, n_threads))  # type: ignore[operator]
    try:
        yield
    finally:
        with _lock:
            for (setter, _), old in zip(controls, previous, strict=True):
                setter(old)  # type: ignore[operator]
