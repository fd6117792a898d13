"""Discrete elements: rigid polygonal grains with a volume-based contact law (docs/dem.md).

Pipeline of a step: :func:`candidate_pairs` → :func:`pair_overlaps` (overlap regions) →
:func:`contact_forces` (normal and tangential laws) → :func:`kick_drift` / :func:`kick`
(integration); :func:`relax_to_equilibrium` adds the stop criteria.
"""

from __future__ import annotations

from pfdem.dem.bodies import DOF_NAMES, Body, plate
from pfdem.dem.broad_phase import candidate_pairs
from pfdem.dem.equilibrium import (
    EquilibriumError,
    EquilibriumResult,
    EquilibriumStatus,
    force_window_satisfied,
    relax_to_equilibrium,
)
from pfdem.dem.errors import DEMInputError
from pfdem.dem.fabric import PackingFabric, packing_fabric
from pfdem.dem.generator import GeneratedPacking, PackingSpec, generate_packing
from pfdem.dem.integrator import critical_time_step, kick, kick_drift
from pfdem.dem.laws import (
    ContactLaw,
    contact_forces,
    coulomb_friction,
    normal_damping_force,
    potential_normal_force,
    volumetric_normal_force,
)
from pfdem.dem.overlap_stage import pair_overlaps
from pfdem.dem.pair_geometry import (
    OverlapGeometry,
    overlap_geometry,
    overlap_polygons,
    overlap_regions,
    region_polygons,
)
from pfdem.dem.polygon import MassProperties, Polygon, convex_decomposition, regular_polygon
from pfdem.dem.system import Contact, DEMSystem, EnergyBudget, RigidDisplacement, Stages
from pfdem.dem.vtk_output import DEMFrame, write_dem_frame_vtk, write_dem_vtk, write_pvd

__all__ = [
    "DOF_NAMES",
    "Body",
    "Contact",
    "ContactLaw",
    "DEMFrame",
    "DEMInputError",
    "DEMSystem",
    "EnergyBudget",
    "EquilibriumError",
    "EquilibriumResult",
    "EquilibriumStatus",
    "GeneratedPacking",
    "MassProperties",
    "OverlapGeometry",
    "PackingFabric",
    "PackingSpec",
    "Polygon",
    "RigidDisplacement",
    "Stages",
    "candidate_pairs",
    "contact_forces",
    "convex_decomposition",
    "coulomb_friction",
    "critical_time_step",
    "force_window_satisfied",
    "generate_packing",
    "kick",
    "kick_drift",
    "normal_damping_force",
    "overlap_geometry",
    "overlap_polygons",
    "overlap_regions",
    "packing_fabric",
    "pair_overlaps",
    "plate",
    "potential_normal_force",
    "region_polygons",
    "regular_polygon",
    "relax_to_equilibrium",
    "volumetric_normal_force",
    "write_dem_frame_vtk",
    "write_dem_vtk",
    "write_pvd",
]
