"""What a DEM step leaves to report: contact records, rigid displacements, energy budget.

Pure functions of the state arrays of :class:`pfdem.dem.system.DEMSystem`, which calls them
from :meth:`~pfdem.dem.system.DEMSystem.contacts`, :meth:`~pfdem.dem.system.DEMSystem.energy`
and :meth:`~pfdem.dem.system.DEMSystem.displacement`:

- :class:`Contact` and :func:`contact_records`: one record per overlap region of the last
  step, from the packed contact rows (pair, key, :data:`pfdem.dem.laws.CONTACT_COLUMNS`);
- :func:`world_pieces`: the convex pieces of a body in the world frame;
- :class:`RigidDisplacement`: the rigid motion of a body since the start;
- :class:`EnergyBudget` and :func:`energy_budget`: kinetic energy, potential of the applied
  loads and gravity, and contact potential (J).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pfdem.dem.bodies import BodyArrays
from pfdem.dem.pair_geometry import region_polygons

__all__ = [
    "Contact",
    "EnergyBudget",
    "RigidDisplacement",
    "contact_records",
    "energy_budget",
    "world_pieces",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class RigidDisplacement:
    """Rigid motion of a body since the start: translation (m), shape (2,), and rotation (rad)."""

    translation: FloatArray
    rotation: float


@dataclass(frozen=True)
class Contact:
    """One contact of the last step (body i < body j).

    Attributes
    ----------
    body_i, body_j : int
    normal : ndarray, shape (2,)
        Unit normal n, from body i towards body j.
    point : ndarray, shape (2,)
        Point where the force acts (m).
    normal_force : float
        F_n (N) on body j along n (body i gets the opposite).
    tangential_force : float
        f_t (N) on body j along t = (-n_y, n_x).
    force_on_j : ndarray, shape (2,)
        F_n n + f_t t (N).
    overlap_area : float
        A (m²).
    overlap_volume : float
        V = t A (m³).
    overlap_centroid : ndarray, shape (2,)
        (m).
    chord_length : float
        |∂A/∂u| (m), the contact width of a convex pair.
    overlap_polygons : list of ndarray, each shape (m, 2)
        The overlap region as disjoint convex polygons (m).
    region_code : int
        Label of the overlap region within the pair (:mod:`pfdem.dem.regions`); 0 for a pair
        of convex bodies.
    """

    body_i: int
    body_j: int
    normal: FloatArray
    point: FloatArray
    normal_force: float
    tangential_force: float
    force_on_j: FloatArray
    overlap_area: float
    overlap_volume: float
    overlap_centroid: FloatArray
    chord_length: float
    overlap_polygons: list[FloatArray] = field(repr=False)
    region_code: int = 0


@dataclass(frozen=True)
class EnergyBudget:
    """Energies (J): kinetic, potential of the applied loads and gravity, and of the contacts.

    ``contact`` is the exact potential k_n t A²/(2ℓ) of the ``"potential"`` law and NaN for the
    ``"volumetric"`` law, which has no potential in general (docs/dem.md).
    """

    kinetic: float
    applied: float
    contact: float

    @property
    def total(self) -> float:
        """kinetic + applied + contact (J)."""
        return self.kinetic + self.applied + self.contact


def world_pieces(
    body: int,
    body_piece_start: IntArray,
    piece_start: IntArray,
    world_x: FloatArray,
    world_y: FloatArray,
) -> list[FloatArray]:
    """The convex pieces of ``body`` in the world frame, each an (m, 2) array of vertices (m).

    Parameters
    ----------
    body : index of the body
    body_piece_start : first piece of each body (and one past the last), shape (n + 1,)
    piece_start : first vertex of each piece (and one past the last), shape (p + 1,)
    world_x, world_y : world coordinates of every vertex (m), shape (v,)
    """
    out = []
    for p in range(body_piece_start[body], body_piece_start[body + 1]):
        s0, s1 = piece_start[p], piece_start[p + 1]
        out.append(np.column_stack([world_x[s0:s1], world_y[s0:s1]]))
    return out


def contact_records(
    ij: IntArray,
    keys: IntArray,
    data: FloatArray,
    stride: int,
    thickness: float,
    body_pieces: Callable[[int], list[FloatArray]] | None,
) -> list[Contact]:
    """One :class:`Contact` per row of the contact arrays of a step.

    Parameters
    ----------
    ij : bodies (i < j) of each row, shape (c, 2)
    keys : contact key of each row; its region code is ``key mod stride²``, shape (c,)
    data : the columns :data:`pfdem.dem.laws.CONTACT_COLUMNS` of
        :func:`pfdem.dem.laws.contact_forces`: area A (m²), centroid (m), normal n, force
        point (m), F_n, f_t (N), chord length (m), contact potential (J); shape (c, 11)
    stride : ``max_pieces_per_body`` of the packed bodies (the region-code stride)
    thickness : out-of-plane thickness t (m); V = t A
    body_pieces : body index -> its world pieces (:func:`world_pieces`), for the overlap
        polygons; None: records without polygons
    """
    out = []
    pair_polygons: dict[tuple[int, int], dict[int, list[FloatArray]]] = {}
    for c in range(data.shape[0]):
        i, j = int(ij[c, 0]), int(ij[c, 1])
        code = int(keys[c] % (stride * stride))
        d = data[c]
        n = d[3:5].copy()
        t = np.array([-n[1], n[0]])
        polys: list[FloatArray] = []
        if body_pieces is not None:
            if (i, j) not in pair_polygons:
                pair_polygons[(i, j)] = region_polygons(body_pieces(i), body_pieces(j), stride)
            polys = pair_polygons[(i, j)].get(code, [])
        out.append(
            Contact(
                body_i=i,
                body_j=j,
                normal=n,
                point=d[5:7].copy(),
                normal_force=float(d[7]),
                tangential_force=float(d[8]),
                force_on_j=d[7] * n + d[8] * t,
                overlap_area=float(d[0]),
                overlap_volume=float(d[0] * thickness),
                overlap_centroid=d[1:3].copy(),
                chord_length=float(d[9]),
                overlap_polygons=polys,
                region_code=code,
            )
        )
    return out


def energy_budget(
    arrays: BodyArrays,
    position: FloatArray,
    rotation: FloatArray,
    velocity: FloatArray,
    angular_velocity: FloatArray,
    applied: FloatArray,
    gravity: FloatArray,
    contact_potentials: FloatArray | None,
) -> EnergyBudget:
    """Energies of a state (J).

    ``kinetic = ½ Σ (m |v|² + I ω²)`` over the free degrees of freedom;
    ``applied = -Σ (F + m g) · Δu - Σ M θ``, the potential of the applied force F (N), torque
    M (N m) and gravity g (m/s²) for the displacement Δu (m) and rotation θ (rad) since the
    start; ``contact = Σ`` of the contact potentials, NaN when there is none (``None``: the
    ``"volumetric"`` law). Fixed bodies (infinite mass) count zero.

    Parameters
    ----------
    arrays : the packed bodies (mass, inertia, free dofs, initial position)
    position, rotation, velocity, angular_velocity : the state, shapes (n, 2), (n,), (n, 2),
        (n,)
    applied : applied force and torque of each body, shape (n, 3)
    gravity : g (m/s²), shape (2,)
    contact_potentials : potential of each contact (J), shape (c,); None where the law has
        none
    """
    free = arrays.free
    finite = np.isfinite(arrays.mass)
    m = np.where(finite, arrays.mass, 0.0)
    inertia = np.where(finite, arrays.inertia, 0.0)
    v2 = free[:, 0] * velocity[:, 0] ** 2 + free[:, 1] * velocity[:, 1] ** 2
    kinetic = 0.5 * float(np.sum(m * v2) + np.sum(inertia * free[:, 2] * angular_velocity**2))
    du = position - arrays.initial_position
    load = applied[:, :2] + m[:, None] * gravity[None, :]
    applied_energy = -float(np.sum(free[:, :2] * load * du))
    applied_energy -= float(np.sum(free[:, 2] * applied[:, 2] * rotation))
    contact = float(contact_potentials.sum()) if contact_potentials is not None else math.nan
    return EnergyBudget(kinetic=kinetic, applied=applied_energy, contact=contact)
