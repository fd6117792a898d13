r"""Stress and fabric of a packing from its contacts (Love–Weber, Satake).

Average stress over a volume :math:`V` (m³; the box area times the thickness t) holding the
grains p, each with contacts c at points :math:`\mathbf{x}_c` carrying the force
:math:`\mathbf{f}_c` on p (N):

.. math::

    \bar\sigma_{ab} = \frac{1}{V} \sum_p \sum_{c \in p} (x_c - x_p)_a\, f_{c,b}
    \quad (\text{Pa; tension positive}),\qquad
    p = -\tfrac12 (\bar\sigma_{xx} + \bar\sigma_{yy})\ (\text{compression positive}),

with :math:`\mathbf{x}_p` the grain centroid; walls are not grains (their side of a grain–wall
contact is the boundary traction, counted through the grain). Coordination number
:math:`Z = (2 N_{gg} + N_{gw}) / N_g` (contacts per grain; an overlap region is one contact) and
Satake's fabric tensor :math:`\phi = \frac{1}{N_{gg}} \sum_c \mathbf{n}_c \otimes \mathbf{n}_c`
over grain–grain contacts (trace 1); the contact-normal distribution is the histogram of the
normal orientation θ = atan2(n_y, n_x) folded to [0, π).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from pfdem.dem.errors import DEMInputError, require_positive

if TYPE_CHECKING:
    from pfdem.dem.system import DEMSystem

__all__ = ["PackingFabric", "packing_fabric"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PackingFabric:
    """Stress and fabric of the last step's contacts.

    Attributes
    ----------
    stress : ndarray, shape (2, 2)
        Average stress σ̄ (Pa), tension positive.
    mean_stress : float
        p = -tr σ̄ / 2 (Pa), compression positive.
    coordination_number : float
        Z = (2 N_gg + N_gw) / N_g (-).
    fabric : ndarray, shape (2, 2)
        Satake fabric tensor of grain–grain normals (zeros when there are none).
    normal_histogram : ndarray, shape (n_bins,)
        Fraction of grain–grain contacts per orientation bin on [0, π).
    bin_edges : ndarray, shape (n_bins + 1,)
        rad.
    n_grain_contacts, n_wall_contacts, n_grains : int
    """

    stress: FloatArray
    mean_stress: float
    coordination_number: float
    fabric: FloatArray
    normal_histogram: FloatArray
    bin_edges: FloatArray
    n_grain_contacts: int
    n_wall_contacts: int
    n_grains: int


def packing_fabric(system: DEMSystem, volume_m3: float, n_bins: int = 18) -> PackingFabric:
    """Stress and fabric of ``system`` (module doc) over the volume ``volume_m3`` (m³)."""
    v = require_positive("volume_m3", volume_m3, "m^3")
    if int(n_bins) < 1:
        raise DEMInputError(f"n_bins must be >= 1, got {n_bins}")
    wall = system.arrays.wall
    n_grains = int(np.count_nonzero(~wall))
    stress = np.zeros((2, 2))
    normals = []
    n_wall = 0
    for c in system.contacts(with_polygons=False):
        for body, sign in ((c.body_j, 1.0), (c.body_i, -1.0)):
            if not wall[body]:
                stress += np.outer(c.point - system.position[body], sign * c.force_on_j)
        if wall[c.body_i] or wall[c.body_j]:
            n_wall += 1
        else:
            normals.append(c.normal)
    stress /= v
    n_gg = len(normals)
    fabric = np.zeros((2, 2))
    edges = np.linspace(0.0, math.pi, int(n_bins) + 1)
    hist = np.zeros(int(n_bins))
    if n_gg:
        n = np.asarray(normals)
        fabric = n.T @ n / n_gg
        theta = np.mod(np.arctan2(n[:, 1], n[:, 0]), math.pi)
        hist = np.histogram(theta, bins=edges)[0] / n_gg
    return PackingFabric(
        stress=stress,
        mean_stress=float(-0.5 * np.trace(stress)),
        coordination_number=(2 * n_gg + n_wall) / n_grains if n_grains else math.nan,
        fabric=fabric,
        normal_histogram=hist,
        bin_edges=edges,
        n_grain_contacts=n_gg,
        n_wall_contacts=n_wall,
        n_grains=n_grains,
    )
