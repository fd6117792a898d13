"""Rigid polygonal bodies: grains, plates and walls, and their packed array form.

Every body is a :class:`Body`: a polygon, a density and a kinematic control. Blocked degrees of
freedom (``"x"``, ``"y"``, ``"rotation"``) keep their prescribed velocity (Yade's
``blockedDOFs``): a fixed plate blocks all three with zero velocity, a moving plate blocks all
three with a non-zero velocity, a force-controlled piston blocks ``x`` and ``rotation`` and
carries an applied force on its free ``y``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pfdem.dem.errors import DEMInputError, require_non_negative, require_positive
from pfdem.dem.pieces import pack_pieces, piece_edge_neighbors
from pfdem.dem.polygon import Polygon

__all__ = ["DOF_NAMES", "Body", "BodyArrays", "pack_bodies", "plate", "update_world_geometry"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: names of the three degrees of freedom of a 2D rigid body, in array order
DOF_NAMES = ("x", "y", "rotation")


def _vector2(name: str, value: ArrayLike) -> tuple[float, float]:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (2,) or not np.all(np.isfinite(v)):
        raise DEMInputError(f"{name} must be 2 finite numbers, got {value!r}")
    return (float(v[0]), float(v[1]))


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not np.isfinite(v):
        raise DEMInputError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid polygonal body.

    Parameters
    ----------
    polygon : Polygon or array_like, shape (n, 2)
        Shape in the world frame at the start (m); its centroid is the body's reference point.
    density : float, optional
        ρ (kg/m³), > 0. Required unless all dofs are blocked (then the body has infinite mass).
    blocked_dofs : sequence of {"x", "y", "rotation"}
        Degrees of freedom held at their prescribed velocity.
    velocity : (float, float)
        Initial (free dofs) or prescribed (blocked dofs) velocity (m/s).
    angular_velocity : float
        Initial or prescribed angular velocity (rad/s).
    applied_force : (float, float)
        Constant external force at the centroid (N).
    applied_torque : float
        Constant external torque (N m).
    friction_coefficient : float, optional
        μ of this body; a contact uses the smaller of the two bodies' μ. ``None``: the law's μ.
    name : str
        Label used in reports.
    wall : bool
        True for walls, plates and pistons: their contacts use the law's ``k_n_wall`` and they
        are left out of the grain statistics (coordination, fabric).
    """

    polygon: Polygon
    density: float | None = None
    blocked_dofs: tuple[str, ...] = ()
    velocity: tuple[float, float] = (0.0, 0.0)
    angular_velocity: float = 0.0
    applied_force: tuple[float, float] = (0.0, 0.0)
    applied_torque: float = 0.0
    friction_coefficient: float | None = None
    name: str = ""
    wall: bool = False

    def __post_init__(self) -> None:
        poly = self.polygon if isinstance(self.polygon, Polygon) else Polygon(self.polygon)
        object.__setattr__(self, "polygon", poly)
        blocked = tuple(self.blocked_dofs)
        for d in blocked:
            if d not in DOF_NAMES:
                raise DEMInputError(f"blocked_dofs entries must be in {DOF_NAMES}, got {d!r}")
        object.__setattr__(self, "blocked_dofs", blocked)
        if self.density is None:
            if len(set(blocked)) < 3:
                raise DEMInputError(
                    f"density must be > 0 kg/m^3 for body {self.name!r} with free dofs, got None"
                )
        else:
            object.__setattr__(self, "density", require_positive("density", self.density, "kg/m^3"))
        object.__setattr__(self, "velocity", _vector2("velocity", self.velocity))
        object.__setattr__(self, "applied_force", _vector2("applied_force", self.applied_force))
        object.__setattr__(
            self, "angular_velocity", _finite("angular_velocity", self.angular_velocity)
        )
        object.__setattr__(self, "applied_torque", _finite("applied_torque", self.applied_torque))
        if self.friction_coefficient is not None:
            require_non_negative("friction_coefficient", self.friction_coefficient)

    @property
    def is_fixed(self) -> bool:
        """True when all dofs are blocked at zero velocity (the body never moves)."""
        return (
            len(set(self.blocked_dofs)) == 3
            and self.velocity == (0.0, 0.0)
            and self.angular_velocity == 0.0
        )


def plate(
    x_min: float,
    x_max: float,
    y_min: float,
    y_max: float,
    *,
    density: float | None = None,
    blocked_dofs: Sequence[str] = DOF_NAMES,
    velocity: tuple[float, float] = (0.0, 0.0),
    applied_force: tuple[float, float] = (0.0, 0.0),
    friction_coefficient: float | None = None,
    name: str = "plate",
) -> Body:
    """A rectangular plate or wall [x_min, x_max] x [y_min, y_max] (m), a wall body.

    Fixed by default; give ``velocity`` for a moving plate, or unblock a dof (e.g.
    ``blocked_dofs=("x", "rotation")``), give ``density`` and ``applied_force`` for a
    force-controlled piston.
    """
    if not (x_max > x_min and y_max > y_min):
        raise DEMInputError(
            f"plate extent must satisfy x_min < x_max and y_min < y_max, got "
            f"x [{x_min}, {x_max}], y [{y_min}, {y_max}]"
        )
    rect = Polygon([[x_min, y_min], [x_max, y_min], [x_max, y_max], [x_min, y_max]])
    return Body(
        rect,
        density=density,
        blocked_dofs=tuple(blocked_dofs),
        velocity=velocity,
        applied_force=applied_force,
        friction_coefficient=friction_coefficient,
        name=name,
        wall=True,
    )


@dataclass(frozen=True)
class BodyArrays:
    """Packed, read-only description of n bodies (shapes in brackets; SI units).

    Attributes
    ----------
    local_x, local_y : [n_vertices_total]
        Piece vertices relative to the body centroid at zero rotation (m).
    piece_start : [n_pieces + 1]; piece_body : [n_pieces]; body_piece_start : [n + 1]
        Index ranges of pieces and vertices.
    piece_local_cx, piece_local_cy, piece_radius : [n_pieces]
        Piece bounding circles in the body frame (m).
    initial_position : [n, 2]
        Centroids at the start (m).
    mass, inertia : [n]
        kg, kg m² (inf for bodies without density).
    inv_mass : [n]
        1/m, 0 when the body has infinite mass or both translations are blocked (1/kg).
    free : [n, 3]
        1.0 on free dofs, 0.0 on blocked ones.
    applied : [n, 3]
        Applied (F_x, F_y, τ) (N, N, N m).
    radius : [n]
        Largest vertex distance from the centroid (m).
    friction : [n]
        μ per body.
    fixed : [n]
        True for bodies that never move.
    wall : [n]
        True for wall bodies.
    edge_neighbor : [n_vertices_total]
        Piece across each piece edge (-1 on a body boundary), :func:`piece_edge_neighbors`.
    max_piece_vertices : int
        Largest piece vertex count.
    max_pieces_per_body : int
        Largest piece count of a body (the region-code stride).
    """

    local_x: FloatArray
    local_y: FloatArray
    piece_start: IntArray
    piece_body: IntArray
    body_piece_start: IntArray
    piece_local_cx: FloatArray
    piece_local_cy: FloatArray
    piece_radius: FloatArray
    initial_position: FloatArray
    mass: FloatArray
    inertia: FloatArray
    inv_mass: FloatArray
    free: FloatArray
    applied: FloatArray
    radius: FloatArray
    friction: FloatArray
    fixed: NDArray[np.bool_]
    wall: NDArray[np.bool_]
    edge_neighbor: IntArray
    max_piece_vertices: int
    max_pieces_per_body: int


def pack_bodies(bodies: Sequence[Body], thickness: float, default_friction: float) -> BodyArrays:
    """Pack bodies into flat arrays (convex pieces in each body's centroid frame)."""
    if len(bodies) == 0:
        raise DEMInputError("bodies must hold at least 1 body, got 0")
    t = require_positive("thickness", thickness, "m")
    pieces: list[FloatArray] = []
    piece_body: list[int] = []
    body_piece_start = [0]
    n = len(bodies)
    centroid = np.empty((n, 2))
    mass = np.empty(n)
    inertia = np.empty(n)
    radius = np.empty(n)
    for b, body in enumerate(bodies):
        poly = body.polygon
        c = poly.centroid
        centroid[b] = c
        if body.density is None:
            mass[b] = np.inf
            inertia[b] = np.inf
        else:
            props = poly.mass_properties(body.density, t)
            mass[b], inertia[b] = props.mass, props.inertia
        radius[b] = float(np.sqrt(((poly.vertices - c) ** 2).sum(axis=1)).max())
        for piece in poly.convex_pieces:
            pieces.append(piece - c)
            piece_body.append(b)
        body_piece_start.append(len(pieces))
    lx, ly, start, pcx, pcy, pr = pack_pieces(pieces)
    piece_body_arr = np.asarray(piece_body, dtype=np.int64)
    free = np.ones((n, 3))
    for b, body in enumerate(bodies):
        for d in body.blocked_dofs:
            free[b, DOF_NAMES.index(d)] = 0.0
    translation_free = (free[:, 0] + free[:, 1]) > 0.0
    inv_mass = np.where(translation_free & np.isfinite(mass), 1.0 / mass, 0.0)
    applied = np.array([[*b.applied_force, b.applied_torque] for b in bodies], dtype=np.float64)
    friction = np.array(
        [default_friction if b.friction_coefficient is None else b.friction_coefficient
         for b in bodies],
        dtype=np.float64,
    )  # fmt: skip
    return BodyArrays(
        local_x=lx,
        local_y=ly,
        piece_start=start,
        piece_body=piece_body_arr,
        body_piece_start=np.asarray(body_piece_start, dtype=np.int64),
        piece_local_cx=pcx,
        piece_local_cy=pcy,
        piece_radius=pr,
        initial_position=centroid,
        mass=mass,
        inertia=inertia,
        inv_mass=inv_mass,
        free=free,
        applied=applied,
        radius=radius,
        friction=friction,
        fixed=np.array([b.is_fixed for b in bodies], dtype=np.bool_),
        wall=np.array([b.wall for b in bodies], dtype=np.bool_),
        edge_neighbor=piece_edge_neighbors(pieces, piece_body_arr),
        max_piece_vertices=int(np.diff(start).max()),
        max_pieces_per_body=int(np.diff(np.asarray(body_piece_start)).max()),
    )


@nb.njit(cache=True)
def update_world_geometry(
    local_x: FloatArray,
    local_y: FloatArray,
    piece_start: IntArray,
    body_piece_start: IntArray,
    piece_local_cx: FloatArray,
    piece_local_cy: FloatArray,
    position: FloatArray,
    rotation: FloatArray,
    world_x: FloatArray,
    world_y: FloatArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    box_min: FloatArray,
    box_max: FloatArray,
) -> None:
    """World vertices x = R(θ) x_local + x_c of every piece, piece circles and body boxes (m)."""
    n = position.shape[0]
    for b in range(n):
        c = np.cos(rotation[b])
        s = np.sin(rotation[b])
        px, py = position[b, 0], position[b, 1]
        xmin = np.inf
        ymin = np.inf
        xmax = -np.inf
        ymax = -np.inf
        for p in range(body_piece_start[b], body_piece_start[b + 1]):
            piece_cx[p] = px + c * piece_local_cx[p] - s * piece_local_cy[p]
            piece_cy[p] = py + s * piece_local_cx[p] + c * piece_local_cy[p]
            for k in range(piece_start[p], piece_start[p + 1]):
                x = px + c * local_x[k] - s * local_y[k]
                y = py + s * local_x[k] + c * local_y[k]
                world_x[k] = x
                world_y[k] = y
                xmin = min(xmin, x)
                xmax = max(xmax, x)
                ymin = min(ymin, y)
                ymax = max(ymax, y)
        box_min[b, 0] = xmin
        box_min[b, 1] = ymin
        box_max[b, 0] = xmax
        box_max[b, 1] = ymax
