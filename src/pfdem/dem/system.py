"""The DEM pipeline: candidate_pairs → overlap_geometry → normal_law → integrate.

:class:`DEMSystem` owns the state of n rigid polygonal bodies and runs one explicit step as a
sequence of named, swappable stages (:class:`Stages`); :func:`~pfdem.dem.equilibrium.
relax_to_equilibrium` adds the stop criterion. Geometry and forces of the last step are kept for
reports (:meth:`DEMSystem.contacts`, :meth:`DEMSystem.energy`), built by
:mod:`pfdem.dem.measures`, which holds the record types (:class:`Contact`,
:class:`EnergyBudget`, :class:`RigidDisplacement`, re-exported here).

Examples
--------
A grain pressed on a fixed plate by a force F settles at V = F / k_n:

>>> from pfdem.dem import (Body, ContactLaw, DEMSystem, plate, regular_polygon,
...                        relax_to_equilibrium)
>>> grain = Body(regular_polygon(30, 1e-4, center=(0.0, 0.99e-4)), density=2650.0,
...              applied_force=(0.0, -1.0), blocked_dofs=("x", "rotation"))
>>> system = DEMSystem([plate(-2e-4, 2e-4, -1e-4, 0.0), grain],
...                    ContactLaw(k_n=1e12), thickness=1e-4, local_damping=0.5)
>>> result = relax_to_equilibrium(system, 1.0, monitor_body=1, max_iterations=20000,
...                               unbalanced_tolerance=1e-4)
>>> result.converged, round(system.contacts()[0].overlap_volume * 1e12, 3)
(True, 1.0)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pfdem.dem.bodies import Body, BodyArrays, pack_bodies, update_world_geometry
from pfdem.dem.broad_phase import candidate_pairs
from pfdem.dem.errors import DEMInputError, require_in_range, require_positive
from pfdem.dem.integrator import critical_time_step, kick, kick_drift
from pfdem.dem.laws import ContactLaw, contact_forces
from pfdem.dem.measures import (
    Contact,
    EnergyBudget,
    RigidDisplacement,
    contact_records,
    energy_budget,
    world_pieces,
)
from pfdem.dem.overlap_stage import pair_overlaps
from pfdem.dem.polygon import Polygon

__all__ = ["Contact", "DEMSystem", "EnergyBudget", "RigidDisplacement", "Stages"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Stages:
    """The swappable stages of a step; each default is a compiled kernel with that signature.

    Attributes
    ----------
    candidate_pairs : callable
        (box_min, box_max, skip_fixed) -> pairs (k, 2);
        :func:`pfdem.dem.broad_phase.candidate_pairs`.
    overlap_geometry : callable
        (pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
        body_piece_start, code_stride, position, capacity) -> (ij, keys, geometry), one row
        per overlap region; :func:`pfdem.dem.overlap_stage.pair_overlaps`.
    normal_law : callable
        (ij, keys, geometry, position, velocity, omega, inv_mass, friction, wall,
        previous_keys, previous_tangential, params, dt, body_force, body_torque) ->
        (keys, ij, data); :func:`pfdem.dem.laws.contact_forces`.
    integrate_drift, integrate_kick : callable
        :func:`pfdem.dem.integrator.kick_drift` and :func:`pfdem.dem.integrator.kick`.
    """

    candidate_pairs: Callable[..., Any] = candidate_pairs
    overlap_geometry: Callable[..., Any] = pair_overlaps
    normal_law: Callable[..., Any] = contact_forces
    integrate_drift: Callable[..., Any] = kick_drift
    integrate_kick: Callable[..., Any] = kick


class DEMSystem:
    """Rigid polygonal bodies in contact, advanced by explicit steps.

    Parameters
    ----------
    bodies : sequence of Body
        Grains, plates and walls (indices follow this order).
    law : ContactLaw
        Contact law parameters.
    thickness : float
        Out-of-plane thickness t (m): masses ρ t A, overlap volumes t A.
    gravity : (float, float)
        g (m/s²).
    local_damping : float
        λ in [0, 1) of the local non-viscous damping (0: none; reference 0.5).
    time_step : float, optional
        Δt (s); by default ``time_step_safety`` x :func:`~pfdem.dem.integrator.
        critical_time_step`.
    time_step_safety : float
        Safety factor in (0, 1] on the critical step.
    stages : Stages
        Stage functions (defaults: compiled kernels).
    """

    def __init__(
        self,
        bodies: Sequence[Body],
        law: ContactLaw,
        thickness: float,
        *,
        gravity: ArrayLike = (0.0, 0.0),
        local_damping: float = 0.0,
        time_step: float | None = None,
        time_step_safety: float = 0.2,
        stages: Stages | None = None,
    ) -> None:
        self.bodies: tuple[Body, ...] = tuple(bodies)
        for k, b in enumerate(self.bodies):
            if not isinstance(b, Body):
                raise DEMInputError(f"bodies[{k}] must be a Body, got {type(b).__name__}")
        self.law = law
        self.thickness = require_positive("thickness", thickness, "m")
        g = np.asarray(gravity, dtype=np.float64)
        if g.shape != (2,) or not np.all(np.isfinite(g)):
            raise DEMInputError(f"gravity must be 2 finite numbers (m/s^2), got {gravity!r}")
        self.gravity = g
        self.local_damping = require_in_range("local_damping", local_damping, 0.0, 0.999999)
        self.stages = stages or Stages()
        self.arrays: BodyArrays = pack_bodies(self.bodies, self.thickness, law.friction_coefficient)
        a = self.arrays
        n = len(self.bodies)
        self.n_bodies = n
        self.position = a.initial_position.copy()
        self.rotation = np.zeros(n)
        self.velocity = np.array([b.velocity for b in self.bodies], dtype=np.float64)
        self.angular_velocity = np.array([b.angular_velocity for b in self.bodies])
        self.acceleration = np.zeros((n, 3))
        self.contact_force = np.zeros((n, 2))
        self.contact_torque = np.zeros(n)
        self._applied = a.applied.copy()
        self._params = law.as_array(self.thickness)
        n_v = a.local_x.shape[0]
        n_p = a.piece_local_cx.shape[0]
        self._world_x = np.empty(n_v)
        self._world_y = np.empty(n_v)
        self._piece_cx = np.empty(n_p)
        self._piece_cy = np.empty(n_p)
        self._box_min = np.empty((n, 2))
        self._box_max = np.empty((n, 2))
        self._capacity = 4 * a.max_piece_vertices + 8
        self._keys = np.empty(0, dtype=np.int64)
        self._ij = np.empty((0, 2), dtype=np.int64)
        self._data = np.empty((0, 11))
        self._residual = (0.0, 0)
        if time_step is None:
            factor = 1.0
            if law.normal_model == "potential":
                assert law.reference_chord_length is not None
                factor = max(1.0, 2.0 * float(a.radius.max()) / law.reference_chord_length)
            safety = require_in_range("time_step_safety", time_step_safety, 1e-9, 1.0)
            dt_crit = critical_time_step(
                a.mass, a.inertia, a.radius, a.free, law.max_stiffness, self.thickness, factor
            )
            time_step = safety * dt_crit if math.isfinite(dt_crit) else 1.0
        self.time_step = require_positive("time_step", time_step, "s")
        self.time = 0.0
        self.iteration = 0
        self._compute_forces()
        self._residual = self.stages.integrate_kick(
            self.velocity, self.angular_velocity, self.acceleration, self.contact_force,
            self.contact_torque, self._applied, self.gravity[0], self.gravity[1], a.mass,
            a.inertia, a.free, self.local_damping, 0.0,
        )  # fmt: skip

    # --- the pipeline -------------------------------------------------------------------------
    def update_contacts(self) -> None:
        """Recompute contacts and contact forces for the current positions, without stepping.

        For queries after moving bodies by hand (``position``, ``rotation``); the tangential
        springs are not incremented.
        """
        self._compute_forces(0.0)

    def _compute_forces(self, friction_time_step: float | None = None) -> None:
        a = self.arrays
        st = self.stages
        update_world_geometry(
            a.local_x, a.local_y, a.piece_start, a.body_piece_start, a.piece_local_cx,
            a.piece_local_cy, self.position, self.rotation, self._world_x, self._world_y,
            self._piece_cx, self._piece_cy, self._box_min, self._box_max,
        )  # fmt: skip
        pairs = st.candidate_pairs(self._box_min, self._box_max, a.fixed)
        region_ij, region_keys, geometry = st.overlap_geometry(
            pairs, self._world_x, self._world_y, a.piece_start, self._piece_cx, self._piece_cy,
            a.piece_radius, a.edge_neighbor, a.body_piece_start, a.max_pieces_per_body,
            self.position, self._capacity,
        )  # fmt: skip
        keys, ij, data = st.normal_law(
            region_ij, region_keys, geometry, self.position, self.velocity,
            self.angular_velocity, a.inv_mass, a.friction, a.wall, self._keys,
            self._data[:, 8].copy(), self._params,
            self.time_step if friction_time_step is None else friction_time_step,
            self.contact_force, self.contact_torque,
        )  # fmt: skip
        self._keys, self._ij, self._data = keys, ij, data

    def step(self) -> None:
        """Advance one time step Δt (velocity Verlet, see :mod:`pfdem.dem.integrator`)."""
        a = self.arrays
        self.stages.integrate_drift(
            self.position, self.rotation, self.velocity, self.angular_velocity,
            self.acceleration, self.time_step,
        )  # fmt: skip
        self._compute_forces()
        self._residual = self.stages.integrate_kick(
            self.velocity, self.angular_velocity, self.acceleration, self.contact_force,
            self.contact_torque, self._applied, self.gravity[0], self.gravity[1], a.mass,
            a.inertia, a.free, self.local_damping, self.time_step,
        )  # fmt: skip
        self.iteration += 1
        self.time += self.time_step

    def run(self, n_steps: int) -> None:
        """Advance ``n_steps`` steps."""
        for _ in range(int(n_steps)):
            self.step()

    # --- checkpoint ----------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The dynamic state (arrays and scalars) from which :meth:`load_state_dict` resumes.

        Bodies, law and time step are configuration: a system rebuilt from the same inputs
        and given this state continues bit for bit.
        """
        return {
            "position": self.position.copy(),
            "rotation": self.rotation.copy(),
            "velocity": self.velocity.copy(),
            "angular_velocity": self.angular_velocity.copy(),
            "acceleration": self.acceleration.copy(),
            "contact_force": self.contact_force.copy(),
            "contact_torque": self.contact_torque.copy(),
            "applied": self._applied.copy(),
            "contact_keys": self._keys.copy(),
            "contact_ij": self._ij.copy(),
            "contact_data": self._data.copy(),
            "residual": np.array([self._residual[0], float(self._residual[1])]),
            "time": self.time,
            "iteration": self.iteration,
            "time_step": self.time_step,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict` taken from a system with the same bodies and law."""
        n = self.n_bodies
        position = np.array(state["position"], dtype=np.float64)
        if position.shape != (n, 2):
            raise DEMInputError(
                f"state position must have shape ({n}, 2) for this system, got {position.shape}"
            )
        self.position = position
        self.rotation = np.array(state["rotation"], dtype=np.float64)
        self.velocity = np.array(state["velocity"], dtype=np.float64)
        self.angular_velocity = np.array(state["angular_velocity"], dtype=np.float64)
        self.acceleration = np.array(state["acceleration"], dtype=np.float64)
        self.contact_force = np.array(state["contact_force"], dtype=np.float64)
        self.contact_torque = np.array(state["contact_torque"], dtype=np.float64)
        self._applied = np.array(state["applied"], dtype=np.float64)
        self._keys = np.array(state["contact_keys"], dtype=np.int64)
        self._ij = np.array(state["contact_ij"], dtype=np.int64).reshape(-1, 2)
        self._data = np.array(state["contact_data"], dtype=np.float64).reshape(-1, 11)
        residual = np.asarray(state["residual"], dtype=np.float64)
        self._residual = (float(residual[0]), int(residual[1]))
        self.time = float(state["time"])
        self.iteration = int(state["iteration"])
        self.time_step = float(state["time_step"])
        a = self.arrays
        update_world_geometry(
            a.local_x, a.local_y, a.piece_start, a.body_piece_start, a.piece_local_cx,
            a.piece_local_cy, self.position, self.rotation, self._world_x, self._world_y,
            self._piece_cx, self._piece_cy, self._box_min, self._box_max,
        )  # fmt: skip

    # --- loads ---------------------------------------------------------------------------------
    def set_applied_load(self, body: int, force: ArrayLike, torque: float = 0.0) -> None:
        """Replace the applied force (N) and torque (N m) of ``body``."""
        f = np.asarray(force, dtype=np.float64)
        if f.shape != (2,) or not np.all(np.isfinite(f)) or not math.isfinite(torque):
            raise DEMInputError(f"applied force must be 2 finite numbers (N), got {force!r}")
        self._applied[body, :2] = f
        self._applied[body, 2] = torque

    # --- measures ------------------------------------------------------------------------------
    def transmitted_force(self, body: int, direction: ArrayLike = (0.0, 1.0)) -> float:
        """Contact force on ``body`` projected on the unit ``direction`` (N)."""
        d = np.asarray(direction, dtype=np.float64)
        d = d / np.linalg.norm(d)
        return float(self.contact_force[body] @ d)

    def unbalanced_force_ratio(self) -> float:
        """Mean |resultant| on bodies that can translate / mean |contact force| (Yade's)."""
        residual, n_free = self._residual
        if n_free == 0:
            return 0.0
        if self._data.shape[0] == 0:
            return math.inf
        mean_contact = float(np.mean(np.hypot(self._data[:, 7], self._data[:, 8])))
        if mean_contact == 0.0:
            return math.inf
        return (residual / n_free) / mean_contact

    def is_finite(self) -> bool:
        """True when positions and velocities are finite."""
        return bool(
            np.all(np.isfinite(self.position))
            and np.all(np.isfinite(self.velocity))
            and np.all(np.isfinite(self.rotation))
            and np.all(np.isfinite(self.angular_velocity))
        )

    def displacement(self, body: int) -> RigidDisplacement:
        """Rigid displacement of ``body`` since the start (translation of the centroid)."""
        return RigidDisplacement(
            translation=self.position[body] - self.arrays.initial_position[body],
            rotation=float(self.rotation[body]),
        )

    def polygon(self, body: int) -> Polygon:
        """Current shape of ``body`` in the world frame."""
        d = self.displacement(body)
        return self.bodies[body].polygon.transformed(d.translation, d.rotation)

    def _world_pieces(self, body: int) -> list[FloatArray]:
        a = self.arrays
        return world_pieces(body, a.body_piece_start, a.piece_start, self._world_x, self._world_y)

    def contacts(self, with_polygons: bool = True) -> list[Contact]:
        """Contacts of the last step, one per overlap region (a pair may have several).

        With overlap polygons unless ``with_polygons`` is False (:func:`~pfdem.dem.measures.
        contact_records`).
        """
        return contact_records(
            self._ij,
            self._keys,
            self._data,
            self.arrays.max_pieces_per_body,
            self.thickness,
            self._world_pieces if with_polygons else None,
        )

    def energy(self) -> EnergyBudget:
        """Kinetic energy, potential of applied loads and gravity, contact potential (J).

        :func:`~pfdem.dem.measures.energy_budget`; the contact potential is NaN for the
        ``"volumetric"`` law.
        """
        potentials = self._data[:, 10] if self.law.normal_model == "potential" else None
        return energy_budget(
            self.arrays,
            self.position,
            self.rotation,
            self.velocity,
            self.angular_velocity,
            self._applied,
            self.gravity,
            potentials,
        )
