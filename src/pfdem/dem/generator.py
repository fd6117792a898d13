r"""Reproducible packings: irregular grains placed from a seed and packed by the DEM in a box.

Grain k (k = 0 … n - 1) is a star polygon of ``n_vertices`` vertices about its centre,

.. math::

    r_m = R_k \bigl(1 + \epsilon\, u_m\bigr),\quad u_m \sim U(-\tfrac12, \tfrac12),\qquad
    \ln R_k \sim \mathcal N\bigl(\ln \bar R - \tfrac12 s^2,\ s^2\bigr),\quad
    s^2 = \ln(1 + c_v^2),

(mean radius :math:`\bar R` in m, coefficient of variation :math:`c_v` of the log-normal size
distribution, shape irregularity ε in [0, 1)), at equally spaced angles jittered by up to half a
sector, turned by a random angle. The grains start on a square grid of spacing
:math:`2 R_{max}(1 + \epsilon/2)` (no initial overlap) inside a box of fixed floor and side
walls, and are packed by the DEM, with friction, by a force-controlled piston applying the
vertical stress σ (F = σ W t on a box of width W) and/or by gravity, until Yade's unbalanced
force ratio is below the tolerance and (with a piston) the paper's force window holds on the
piston (its contact force within ±2 % of F over 100 iterations). Everything follows from ``seed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pfdem.dem.bodies import Body, plate
from pfdem.dem.equilibrium import EquilibriumResult, relax_to_equilibrium
from pfdem.dem.errors import DEMInputError, require_in_range, require_non_negative, require_positive
from pfdem.dem.laws import ContactLaw
from pfdem.dem.polygon import Polygon
from pfdem.dem.system import DEMSystem

__all__ = ["GeneratedPacking", "PackingSpec", "generate_packing", "irregular_grains"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PackingSpec:
    """What to generate (SI units; see the module doc for the symbols).

    Parameters
    ----------
    n_grains : int
        n, in [1, 1000].
    mean_radius_m : float
        R̄ (m).
    radius_cv : float
        c_v of the log-normal radius distribution (-), in [0, 1].
    irregularity : float
        ε (-), in [0, 0.9].
    n_vertices : int
        Vertices per grain, in [3, 200].
    columns : int, optional
        Grains per row of the initial grid; about sqrt(n) by default.
    seed : int
        Seed of ``numpy.random.default_rng``.
    """

    n_grains: int
    mean_radius_m: float
    radius_cv: float = 0.2
    irregularity: float = 0.2
    n_vertices: int = 24
    columns: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.n_grains, int) and 1 <= self.n_grains <= 1000):
            raise DEMInputError(f"n_grains must be an integer in [1, 1000], got {self.n_grains!r}")
        require_positive("mean_radius_m", self.mean_radius_m, "m")
        require_in_range("radius_cv", self.radius_cv, 0.0, 1.0)
        require_in_range("irregularity", self.irregularity, 0.0, 0.9)
        if not (isinstance(self.n_vertices, int) and 3 <= self.n_vertices <= 200):
            raise DEMInputError(
                f"n_vertices must be an integer in [3, 200], got {self.n_vertices!r}"
            )
        if self.columns is not None and not (isinstance(self.columns, int) and self.columns >= 1):
            raise DEMInputError(f"columns must be an integer >= 1, got {self.columns!r}")


def irregular_grains(spec: PackingSpec) -> tuple[list[Polygon], float, float]:
    """The grains on their initial grid, the box width W and the grid top (m)."""
    rng = np.random.default_rng(spec.seed)
    s2 = math.log(1.0 + spec.radius_cv**2)
    log_mean = math.log(spec.mean_radius_m) - 0.5 * s2
    radii = np.exp(rng.normal(log_mean, math.sqrt(s2), spec.n_grains))
    eps, m = spec.irregularity, spec.n_vertices
    outer = float(radii.max()) * (1.0 + 0.5 * eps)
    spacing = 2.0 * outer * 1.02
    cols = spec.columns or max(1, round(math.sqrt(spec.n_grains)))
    rows = math.ceil(spec.n_grains / cols)
    grains = []
    for k in range(spec.n_grains):
        ang = 2.0 * math.pi * (np.arange(m) + rng.uniform(-0.5, 0.5, m) * (eps > 0)) / m
        r = radii[k] * (1.0 + eps * rng.uniform(-0.5, 0.5, m))
        turn = rng.uniform(0.0, 2.0 * math.pi)
        centre = ((k % cols + 0.5) * spacing, (k // cols + 0.5) * spacing)
        grains.append(Polygon(np.column_stack([
            centre[0] + r * np.cos(ang + turn), centre[1] + r * np.sin(ang + turn)
        ])))  # fmt: skip
    return grains, cols * spacing, rows * spacing


@dataclass(frozen=True)
class GeneratedPacking:
    """A packed box: the DEM system and where its parts are.

    Attributes
    ----------
    system : DEMSystem
        Grains 0 … n - 1, then floor, left wall, right wall and (with a stress) the piston.
    n_grains : int
    floor, left, right : int
        Body indices of the walls.
    piston : int or None
        Body index of the piston (None without a stress).
    width_m : float
        Inner box width W (m).
    result : EquilibriumResult
        The packing relaxation.
    """

    system: DEMSystem
    n_grains: int
    floor: int
    left: int
    right: int
    piston: int | None
    width_m: float
    result: EquilibriumResult

    def grain_polygons(self) -> list[Polygon]:
        """The packed grains in the world frame."""
        return [self.system.polygon(k) for k in range(self.n_grains)]

    def piston_height_m(self) -> float:
        """y of the piston's lower face (m); the top of the highest grain without a piston."""
        if self.piston is None:
            return max(float(p.vertices[:, 1].max()) for p in self.grain_polygons())
        return float(self.system.polygon(self.piston).vertices[:, 1].min())


def generate_packing(
    spec: PackingSpec,
    law: ContactLaw,
    *,
    thickness_m: float,
    density_kg_per_m3: float = 2650.0,
    stress_pa: float | None = None,
    gravity_m_per_s2: float = 0.0,
    local_damping: float = 0.7,
    unbalanced_tolerance: float = 1e-2,
    max_iterations: int = 200_000,
) -> GeneratedPacking:
    """Generate and pack the grains of ``spec`` (module doc).

    Parameters
    ----------
    spec : PackingSpec
    law : ContactLaw
        Contact law (use friction; walls get ``k_n_wall``).
    thickness_m, density_kg_per_m3 : float
        t (m) and ρ (kg/m³).
    stress_pa : float, optional
        σ (Pa) of the piston; None: no piston (then give gravity).
    gravity_m_per_s2 : float
        |g| (m/s²) pulling the grains down, >= 0.
    local_damping, unbalanced_tolerance, max_iterations
        Relaxation settings (:func:`~pfdem.dem.equilibrium.relax_to_equilibrium`).

    Returns
    -------
    GeneratedPacking
        Its ``result`` says whether the packing converged (never silent).
    """
    t = require_positive("thickness_m", thickness_m, "m")
    g = require_non_negative("gravity_m_per_s2", gravity_m_per_s2, "m/s^2")
    if stress_pa is None and g == 0.0:
        raise DEMInputError("give stress_pa > 0 Pa or gravity_m_per_s2 > 0 to pack the grains")
    if stress_pa is not None:
        require_positive("stress_pa", stress_pa, "Pa")
    grains, width, top = irregular_grains(spec)
    wall = 2.0 * spec.mean_radius_m
    height = top + 2.0 * wall
    bodies = [Body(p, density=density_kg_per_m3, name=f"grain {k}") for k, p in enumerate(grains)]
    n = len(bodies)
    bodies += [
        plate(-wall, width + wall, -wall, 0.0, name="floor"),
        plate(-wall, 0.0, 0.0, height, name="left"),
        plate(width, width + wall, 0.0, height, name="right"),
    ]
    piston = None
    if stress_pa is not None:
        piston = len(bodies)
        piston_force = (0.0, -stress_pa * width * t)
        bodies.append(
            plate(0.0, width, top, top + wall, density=density_kg_per_m3,
                  blocked_dofs=("x", "rotation"), applied_force=piston_force, name="piston")
        )  # fmt: skip
    system = DEMSystem(bodies, law, t, gravity=(0.0, -g), local_damping=local_damping)
    result = relax_to_equilibrium(
        system,
        None if stress_pa is None else stress_pa * width * t,
        monitor_body=piston,
        unbalanced_tolerance=unbalanced_tolerance,
        max_iterations=max_iterations,
    )
    return GeneratedPacking(system, n, n, n + 1, n + 2, piston, width, result)
