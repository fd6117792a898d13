r"""Step 4 of the packing's coupling loop: the contact zones, pressures and solid activity.

Per body pair in contact at a DEM equilibrium (grain–grain or grain–wall, one per pair
whatever its overlap regions, forces summed):

* the zone: grain–grain, both η ≥ η_criterion; grain–wall, η ≥ η_criterion inside the wall;
* its width S_c/t across the DEM normal of the pair's strongest overlap (m;
  :func:`~pfdem.coupling.dem_to_pf.contact_width`);
* the pressure P = F_n / S_c (Pa) and the solid activity a_s = exp(P V_m / RT) in the zone,
  the largest where two zones overlap, 1 elsewhere.

:class:`ContactPass` holds the result and the coupling's contact measures.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.config import ChemistrySection
from pfdem.coupling.dem_to_pf import contact_pressure, contact_width
from pfdem.phasefield.activity import solid_activity
from pfdem.scenarios.packing.phase_maps import GrainBoxes

__all__ = ["WALLS", "ContactPass", "contact_pass", "contact_zone"]

BoolArray = NDArray[np.bool_]
WALLS = ("floor", "left", "right", "piston")
"""The wall bodies after the grains, in DEM body order."""


@dataclass(frozen=True)
class ContactPass:
    """The contacts of one equilibrium.

    Attributes
    ----------
    activity : a_s on the grid (1 outside the zones)
    zones : union of the contact zones on the grid
    pairs : body pairs (i, j) in contact, i < j, grain–grain and grain–wall
    pressures_pa, widths_m : P (Pa) and S_c/t (m) of the pairs with a zone and F_n > 0
    grain_forces_n : F_n (N) of every grain–grain pair
    n_grain_contacts, n_wall_contacts : pairs in contact, grain–grain and grain–wall
    """

    activity: NDArray[np.float64]
    zones: BoolArray
    pairs: set[tuple[int, int]]
    pressures_pa: list[float]
    widths_m: list[float]
    grain_forces_n: list[float]
    n_grain_contacts: int
    n_wall_contacts: int

    def measures(self, n_grains: int) -> dict[str, float]:
        """``coordination_number`` (2 N_gg + N_gw)/N, the counts, and the mean, 10/50/90 %
        quantiles and maximum of P (Pa) and the mean and median width (m); NaN without any."""
        p = np.array(self.pressures_pa) if self.pressures_pa else np.full(1, np.nan)
        wd = np.array(self.widths_m) if self.widths_m else np.full(1, np.nan)
        return {
            "n_grain_contacts": float(self.n_grain_contacts),
            "n_wall_contacts": float(self.n_wall_contacts),
            "coordination_number": (2 * self.n_grain_contacts + self.n_wall_contacts) / n_grains,
            "mean_pressure_pa": float(np.mean(p)),
            "p10_pressure_pa": float(np.percentile(p, 10)),
            "p50_pressure_pa": float(np.percentile(p, 50)),
            "p90_pressure_pa": float(np.percentile(p, 90)),
            "max_pressure_pa": float(np.max(p)),
            "mean_contact_width_m": float(np.mean(wd)),
            "p50_contact_width_m": float(np.percentile(wd, 50)),
        }


def contact_zone(
    eta: NDArray[np.float64],
    boxes: GrainBoxes,
    masks: dict[str, BoolArray],
    n_grains: int,
    a: int,
    b: int,
    criterion: float,
) -> tuple[BoolArray, tuple[slice, slice]]:
    """Contact zone of grain ``a`` with body ``b`` (grain, or wall ``WALLS[b - n_grains]``)
    and the grid window it lies on (a's box for a wall, the boxes' intersection for a grain)."""
    if b >= n_grains:
        i0, i1, j0, j1 = boxes.box[a]
        window = (slice(i0, i1), slice(j0, j1))
        mask = masks[WALLS[b - n_grains]][window]
        return (boxes.view(eta, a) >= criterion) & mask, window
    ba, bb = boxes.box[a], boxes.box[b]
    i0, i1 = max(ba[0], bb[0]), min(ba[1], bb[1])
    j0, j1 = max(ba[2], bb[2]), min(ba[3], bb[3])
    window = (slice(i0, max(i1, i0)), slice(j0, max(j1, j0)))
    za = eta[(boxes.colour[a], *window)] >= criterion
    zb = eta[(boxes.colour[b], *window)] >= criterion
    return za & zb, window


def contact_pass(
    contacts: list[Any],
    eta: NDArray[np.float64],
    boxes: GrainBoxes,
    masks: dict[str, BoolArray],
    n_grains: int,
    *,
    criterion: float,
    cell_size_m: float,
    thickness_m: float,
    chemistry: ChemistrySection,
) -> ContactPass:
    """The module doc's pass over the DEM ``contacts`` (``DEMSystem.contacts()``: one per
    overlap region, with ``body_i``, ``body_j``, ``normal_force`` (N), ``normal``)."""
    pairs: dict[tuple[int, int], list[Any]] = {}
    for c in contacts:
        pairs.setdefault((c.body_i, c.body_j), []).append(c)
    activity = np.ones(eta.shape[1:])
    zones = np.zeros(eta.shape[1:], dtype=bool)
    pressures, widths, grain_forces, n_gg, n_gw = [], [], [], 0, 0
    current: set[tuple[int, int]] = set()
    for (i, j), group in pairs.items():
        grain, other = (i, j) if i < n_grains else (j, i)
        if grain >= n_grains:
            continue  # wall-wall
        current.add((i, j))
        force = float(sum(c.normal_force for c in group))
        if other < n_grains:
            grain_forces.append(force)
            n_gg += 1
        else:
            n_gw += 1
        normal = max(group, key=lambda c: c.normal_force).normal
        zone, window = contact_zone(eta, boxes, masks, n_grains, grain, other, criterion)
        width = contact_width(zone, normal, cell_size_m)
        if width <= 0.0 or force <= 0.0:
            continue
        pressure = contact_pressure(force, width, thickness_m)
        act = float(solid_activity(pressure, chemistry.molar_volume_m3_per_mol,
                                   chemistry.temperature_k,
                                   chemistry.gas_constant_j_per_mol_k))  # fmt: skip
        sub = activity[window]
        sub[zone] = np.maximum(sub[zone], act)
        zones[window] |= zone
        pressures.append(pressure)
        widths.append(width)
    return ContactPass(activity, zones, current, pressures, widths, grain_forces, n_gg, n_gw)
