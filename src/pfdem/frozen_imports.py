"""Imports kept out of the cyclic garbage collector (start-up of ``pfdem run``, issue 11).

The imports of a run (numba, scipy, matplotlib) create some 10⁵ objects that live until the
process ends. While they are imported the cyclic collector runs full passes over them that
free nothing (about 0.2 s of the main job in three passes). Inside :func:`imports_frozen` the
collector is off; at its end everything that exists is frozen out of it for good
(``gc.freeze``: only for objects that live to the end of the process) and the collector is
restored to its previous state.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def imports_frozen() -> Iterator[None]:
    """Run the block (imports) with the cyclic collector off, then freeze every object."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()
