r"""Contact laws: pure functions of a contact's geometry, and their mapping over all contacts.

Normal law (volume based, after van der Haven et al. 2023, Feng 2023; Yade's volumetric law):

.. math::

    F_n = k_n V = k_n t A \qquad (\text{N};\ k_n\ \text{in N/m}^3,\ t\ \text{m},\ A\ \text{m}^2),

directed along :math:`\mathbf{n} = -\mathbf{S}/|\mathbf{S}|` (from body i to body j), with
:math:`\mathbf{S} = \partial A/\partial\mathbf{u}_j` the overlap-area gradient (perpendicular to
the chord of a convex pair, see :mod:`pfdem.dem.regions`), applied at the overlap centroid
:math:`\mathbf{x}_o`; each connected overlap region of a pair is its own contact with its own
A, n and x_o. :math:`k_n` is the grain–grain stiffness; a pair with a wall body uses
``k_n_wall`` when given. Against a flat face (plate, wall) it is the exact gradient of
:math:`U = k_n t \int_O d\, dA` (d: depth below the face), hence conservative there.

The alternative ``"potential"`` model derives the force from
:math:`U = k_n t A^2 / (2 \ell)` (``reference_chord_length`` :math:`\ell`), i.e.
:math:`F_n = k_n t A |\mathbf{S}| / \ell` on the line of action of :math:`\nabla A` (through the
chord midpoint; the reported point is the projection of :math:`\mathbf{x}_o` on that line), which
is exactly conservative for any motion and equals :math:`k_n V` when the chord length is
:math:`\ell`. See docs/dem.md for what is and is not conservative.

Tangential law: an incremental spring :math:`f_t \leftarrow f_t - k_t v_t \Delta t` capped by
Coulomb, :math:`|f_t| \le \mu F_n`. Optional normal viscous damping
:math:`f_d = -2\zeta\sqrt{m^* k^*}\, v_n` with :math:`k^* = \partial F_n/\partial\delta`, the
total normal force kept non-negative (no cohesion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numba as nb
import numpy as np
from numpy.typing import NDArray

from pfdem.dem.errors import DEMInputError, require_non_negative, require_positive

__all__ = [
    "CONTACT_COLUMNS",
    "ContactLaw",
    "contact_forces",
    "coulomb_friction",
    "normal_damping_force",
    "potential_normal_force",
    "volumetric_normal_force",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

NormalModel = Literal["volumetric", "potential"]
ContactPoint = Literal["line_of_action", "overlap_centroid"]

#: columns of the per-contact output array of :func:`contact_forces`
CONTACT_COLUMNS = (
    "area",
    "centroid_x",
    "centroid_y",
    "normal_x",
    "normal_y",
    "point_x",
    "point_y",
    "normal_force",
    "tangential_force",
    "chord_length",
    "potential_energy",
)


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of the contact law (μ may be lowered per body; k_n differs for walls).

    Parameters
    ----------
    k_n : float
        Volumetric normal stiffness (N/m³) of grain–grain contacts: F_n = k_n V.
    friction_coefficient : float
        Coulomb coefficient μ (-), >= 0. 0 disables friction.
    k_t : float
        Tangential spring stiffness (N/m), > 0 when μ > 0.
    normal_damping_ratio : float
        ζ (-) of the optional normal dashpot, >= 0.
    normal_model : {"volumetric", "potential"}
        ``"volumetric"``: F_n = k_n t A (the paper's law). ``"potential"``: F_n = k_n t A L/ℓ,
        the gradient of U = k_n t A²/(2ℓ) (exactly conservative).
    reference_chord_length : float, optional
        ℓ (m) of the ``"potential"`` model.
    contact_point : {"overlap_centroid", "line_of_action"}, optional
        Where the force acts: at the overlap centroid (as Yade does; the default of the
        ``"volumetric"`` model, exactly conservative against a flat face) or on the line of
        action of ∇A (the default of the ``"potential"`` model, which it makes exactly
        conservative). See docs/dem.md.
    k_n_wall : float, optional
        Volumetric normal stiffness (N/m³) of contacts with a wall body (``Body(wall=True)``,
        e.g. :func:`~pfdem.dem.bodies.plate`); ``None``: ``k_n``.
    """

    k_n: float
    friction_coefficient: float = 0.0
    k_t: float = 0.0
    normal_damping_ratio: float = 0.0
    normal_model: NormalModel = "volumetric"
    reference_chord_length: float | None = None
    contact_point: ContactPoint | None = None
    k_n_wall: float | None = None

    def __post_init__(self) -> None:
        if self.contact_point is None:
            default = "overlap_centroid" if self.normal_model == "volumetric" else "line_of_action"
            object.__setattr__(self, "contact_point", default)
        require_positive("stiffness k_n", self.k_n, "N/m^3")
        if self.k_n_wall is not None:
            require_positive("stiffness k_n_wall", self.k_n_wall, "N/m^3")
        mu = require_non_negative("friction_coefficient", self.friction_coefficient)
        require_non_negative("tangential stiffness k_t", self.k_t, "N/m")
        if mu > 0.0 and self.k_t <= 0.0:
            raise DEMInputError(
                f"tangential stiffness k_t must be > 0 N/m when friction_coefficient > 0, "
                f"got {self.k_t}"
            )
        require_non_negative("normal_damping_ratio", self.normal_damping_ratio)
        if self.normal_model not in ("volumetric", "potential"):
            raise DEMInputError(
                f"normal_model must be 'volumetric' or 'potential', got {self.normal_model!r}"
            )
        if self.normal_model == "potential":
            if self.reference_chord_length is None:
                raise DEMInputError(
                    "reference_chord_length must be > 0 m for normal_model 'potential', got None"
                )
            require_positive("reference_chord_length", self.reference_chord_length, "m")
        if self.contact_point not in ("line_of_action", "overlap_centroid"):
            raise DEMInputError(
                "contact_point must be 'line_of_action' or 'overlap_centroid', "
                f"got {self.contact_point!r}"
            )

    @property
    def max_stiffness(self) -> float:
        """The larger of k_n and k_n_wall (N/m³), for the stable time step."""
        return max(self.k_n, self.k_n_wall or self.k_n)

    def as_array(self, thickness: float) -> FloatArray:
        """Packed parameters for the kernels: [k_n, t, k_t, ζ, ℓ, model, point, k_n_wall]."""
        return np.array(
            [
                self.k_n,
                thickness,
                self.k_t,
                self.normal_damping_ratio,
                self.reference_chord_length or 1.0,
                0.0 if self.normal_model == "volumetric" else 1.0,
                0.0 if self.contact_point == "line_of_action" else 1.0,
                self.k_n if self.k_n_wall is None else self.k_n_wall,
            ]
        )


@nb.njit(cache=True)
def volumetric_normal_force(k_n: float, thickness: float, area: float) -> float:
    """F_n = k_n t A (N): linear in the overlap volume V = t A (m³); k_n in N/m³."""
    return k_n * thickness * area


@nb.njit(cache=True)
def potential_normal_force(
    k_n: float, thickness: float, area: float, chord_length: float, reference_chord: float
) -> float:
    """F_n = k_n t A L / ℓ (N) = |∇U| with U = k_n t A² / (2ℓ) (J); L = |∂A/∂u| (m)."""
    return k_n * thickness * area * chord_length / reference_chord


@nb.njit(cache=True)
def normal_damping_force(
    damping_ratio: float, effective_mass: float, effective_stiffness: float, normal_velocity: float
) -> float:
    """f_d = -2 ζ sqrt(m* k*) v_n (N); v_n > 0 when the bodies separate (m/s)."""
    return -2.0 * damping_ratio * math.sqrt(effective_mass * effective_stiffness) * normal_velocity


@nb.njit(cache=True)
def coulomb_friction(
    previous_force: float,
    tangential_velocity: float,
    time_step: float,
    k_t: float,
    friction_coefficient: float,
    normal_force: float,
) -> float:
    """Tangential force (N): f_t = clip(f_t⁰ - k_t v_t Δt, ±μ F_n); k_t in N/m, v_t in m/s."""
    f = previous_force - k_t * tangential_velocity * time_step
    cap = friction_coefficient * normal_force
    if f > cap:
        return cap
    if f < -cap:
        return -cap
    return f


@nb.njit(cache=True)
def contact_forces(
    pairs: IntArray,
    region_keys: IntArray,
    geometry: FloatArray,
    position: FloatArray,
    velocity: FloatArray,
    angular_velocity: FloatArray,
    inv_mass: FloatArray,
    body_friction: FloatArray,
    body_wall: NDArray[np.bool_],
    previous_keys: IntArray,
    previous_tangential: FloatArray,
    params: FloatArray,
    time_step: float,
    body_force: FloatArray,
    body_torque: FloatArray,
) -> tuple[IntArray, IntArray, FloatArray]:
    """Normal and tangential forces of all overlap regions (the law stage).

    Parameters
    ----------
    pairs : ndarray, shape (k, 2)
        Body pair (i, j), i < j, of each overlap region.
    region_keys : ndarray, shape (k,)
        Sorted contact keys of the regions (:func:`~pfdem.dem.overlap_stage.pair_overlaps`).
    geometry : ndarray, shape (k, 6)
        [A, ∫x dA, ∫y dA, S_x, S_y, M] per region (:func:`~pfdem.dem.regions.pair_regions`).
    position, velocity : ndarray, shape (n, 2)
        Body centroids (m) and velocities (m/s).
    angular_velocity, inv_mass, body_friction : ndarray, shape (n,)
        ω (rad/s), 1/m (1/kg, 0 for bodies whose translation is blocked), μ per body.
    body_wall : ndarray, shape (n,)
        True for wall bodies (their contacts use k_n_wall).
    previous_keys, previous_tangential : ndarray, shape (m_old,)
        Sorted keys of the last step's contacts and their f_t (N).
    params : ndarray, shape (8,)
        :meth:`ContactLaw.as_array`.
    time_step : float
        Δt (s).
    body_force : ndarray, shape (n, 2); body_torque : ndarray, shape (n,)
        Accumulators (N, N m), overwritten with the contact resultants.

    Returns
    -------
    keys : ndarray, shape (m,)
        Sorted contact keys of the regions with A > 0.
    ij : ndarray, shape (m, 2)
        Body pairs of the contacts.
    data : ndarray, shape (m, len(CONTACT_COLUMNS))
        Per-contact geometry and forces, columns :data:`CONTACT_COLUMNS`.
    """
    k_n_grain, k_n_wall = params[0], params[7]
    thick, k_t, zeta, ref_chord = params[1], params[2], params[3], params[4]
    potential_model = params[5] > 0.5
    at_centroid = params[6] > 0.5
    body_force[:] = 0.0
    body_torque[:] = 0.0
    m = 0
    for c in range(pairs.shape[0]):
        if geometry[c, 0] > 0.0:
            m += 1
    keys = np.empty(m, dtype=np.int64)
    ij = np.empty((m, 2), dtype=np.int64)
    data = np.zeros((m, 11))
    a = 0
    for c in range(pairs.shape[0]):
        area = geometry[c, 0]
        if not area > 0.0:
            continue
        i, j = pairs[c, 0], pairs[c, 1]
        k_n = k_n_wall if (body_wall[i] or body_wall[j]) else k_n_grain
        ocx = geometry[c, 1] / area
        ocy = geometry[c, 2] / area
        sx, sy, mom = geometry[c, 3], geometry[c, 4], geometry[c, 5]
        chord = math.sqrt(sx * sx + sy * sy)
        cjx, cjy = position[j, 0], position[j, 1]
        if chord > 1e-9 * math.sqrt(area):
            nx, ny = -sx / chord, -sy / chord
            # line of action: points p with (p - c_j) x S = M
            p0x = cjx + mom * sy / (chord * chord)
            p0y = cjy - mom * sx / (chord * chord)
            if at_centroid:
                px, py = ocx, ocy
            else:
                w = (ocx - p0x) * nx + (ocy - p0y) * ny
                px, py = p0x + w * nx, p0y + w * ny
        else:  # one body inside the other: no area gradient, push centroids apart
            dx = cjx - position[i, 0]
            dy = cjy - position[i, 1]
            d = math.sqrt(dx * dx + dy * dy)
            nx, ny = (dx / d, dy / d) if d > 0.0 else (0.0, 1.0)
            px, py = ocx, ocy
        if potential_model:
            f_el = potential_normal_force(k_n, thick, area, chord, ref_chord)
            k_eff = k_n * thick * chord * chord / ref_chord
            energy = 0.5 * k_n * thick * area * area / ref_chord
        else:
            f_el = volumetric_normal_force(k_n, thick, area)
            k_eff = k_n * thick * chord
            energy = 0.0
        rix, riy = px - position[i, 0], py - position[i, 1]
        rjx, rjy = px - cjx, py - cjy
        vrx = (
            velocity[j, 0] - angular_velocity[j] * rjy - velocity[i, 0] + angular_velocity[i] * riy
        )
        vry = (
            velocity[j, 1] + angular_velocity[j] * rjx - velocity[i, 1] - angular_velocity[i] * rix
        )
        f_n = f_el
        if zeta > 0.0:
            inv_m = inv_mass[i] + inv_mass[j]
            if inv_m > 0.0:
                f_n += normal_damping_force(zeta, 1.0 / inv_m, k_eff, vrx * nx + vry * ny)
            if f_n < 0.0:
                f_n = 0.0
        key = region_keys[c]
        f_t = 0.0
        mu = min(body_friction[i], body_friction[j])
        if mu > 0.0:
            f_old = 0.0
            s = np.searchsorted(previous_keys, key)
            if s < previous_keys.shape[0] and previous_keys[s] == key:
                f_old = previous_tangential[s]
            tx, ty = -ny, nx
            f_t = coulomb_friction(f_old, vrx * tx + vry * ty, time_step, k_t, mu, f_n)
        fx = f_n * nx - f_t * ny
        fy = f_n * ny + f_t * nx
        body_force[j, 0] += fx
        body_force[j, 1] += fy
        body_torque[j] += rjx * fy - rjy * fx
        body_force[i, 0] -= fx
        body_force[i, 1] -= fy
        body_torque[i] -= rix * fy - riy * fx
        keys[a] = key
        ij[a, 0] = i
        ij[a, 1] = j
        data[a, 0] = area
        data[a, 1] = ocx
        data[a, 2] = ocy
        data[a, 3] = nx
        data[a, 4] = ny
        data[a, 5] = px
        data[a, 6] = py
        data[a, 7] = f_n
        data[a, 8] = f_t
        data[a, 9] = chord
        data[a, 10] = energy
        a += 1
    return keys, ij, data
