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

__all__ = [
    "contact_changes",
    "pair_array",
    "series_measures",
    "strong_network",
]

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


def series_measures(series: dict[str, NDArray[np.float64]]) -> dict[str, float]:
    """Run totals of the measures above from a packing's series (columns of series.csv).

    ``rearrangement_couplings``: rows where a contact was made or lost; ``contacts_made_total``
    and ``contacts_lost_total``; ``largest_strain_step_share``: the largest axial-strain
    increment between two rows as a share of the final strain; ``mean_p90_over_p10``: the
    contact-pressure spread (90 % over 10 % quantile) averaged over the rows;
    ``mean_strong_force_share``. Rows with the same coupling repeat its values: the totals
    count each coupling once (a change of ``dem_iterations`` or of the contact columns marks a
    new one).
    """
    made = np.asarray(series["contacts_made"], dtype=float)
    lost = np.asarray(series["contacts_lost"], dtype=float)
    keys = np.column_stack([series[k] for k in ("dem_iterations", "contacts_made",
                                                "contacts_lost", "max_grain_move_m")])  # fmt: skip
    new = np.ones(len(made), dtype=bool)
    new[1:] = np.any(keys[1:] != keys[:-1], axis=1)
    eps = np.asarray(series["axial_strain"], dtype=float)
    steps = np.diff(eps)
    spread = np.asarray(series["p90_pressure_pa"]) / np.asarray(series["p10_pressure_pa"])
    return {
        "rearrangement_couplings": float(np.sum(new & ((made + lost) > 0))),
        "contacts_made_total": float(made[new].sum()),
        "contacts_lost_total": float(lost[new].sum()),
        "largest_strain_step_share": float(steps.max() / eps[-1])
        if steps.size and eps[-1] > 0
        else float("nan"),
        "mean_p90_over_p10": float(np.nanmean(spread)),
        "mean_strong_force_share": float(np.nanmean(series["strong_force_share"])),
    }
