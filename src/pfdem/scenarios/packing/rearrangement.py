"""Measures of rearrangement and force chains between two couplings of a packing.

* contacts made / lost: the pairs of bodies (grain–grain or grain–wall, one per pair whatever
  its overlap regions) in contact at this equilibrium and not at the previous one, and the
  reverse;
* the largest grain translation |Δx| (m) and rotation |Δθ| (rad) of this equilibrium (the
  rigid motion the DEM gave each grain from the polygons of its phase field);
* the strong network (Radjai et al., PRL 80, 1998): the grain contacts whose normal force
  exceeds the mean, as a share of the contacts and of the summed normal force they carry.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

__all__ = ["contact_changes", "pair_array", "strong_network"]

Pair = tuple[int, int]


def pair_array(pairs: Iterable[Pair]) -> NDArray[np.int64]:
    """The pairs as a sorted (n, 2) integer array (for checkpoints)."""
    return np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2)


def contact_changes(previous: NDArray[np.int64] | None, current: set[Pair]) -> tuple[int, int]:
    """(made, lost) contacts since ``previous`` (None: the first equilibrium, (0, 0))."""
    if previous is None:
        return 0, 0
    before = {(int(i), int(j)) for i, j in previous}
    return len(current - before), len(before - current)


def strong_network(normal_forces_n: NDArray[np.float64]) -> tuple[float, float]:
    """(share of contacts, share of force) of the contacts with F_n above the mean."""
    f = np.asarray(normal_forces_n, dtype=float)
    f = f[f > 0.0]
    if f.size == 0:
        return float("nan"), float("nan")
    strong = f > f.mean()
    return float(strong.mean()), float(f[strong].sum() / f.sum())
