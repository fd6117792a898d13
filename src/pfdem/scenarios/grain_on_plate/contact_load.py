"""The grain-on-plate contact pressure before the run: the force over the initial contact.

Under a constant force F the contact only grows as the grain dissolves, so the initial contact
carries the largest pressure P = F / S_c and the largest solid activity a_s = exp(P V_m/(R T))
of the run. S_c is the scenario's own contact surface (width × thickness in plane, π a² for
the sphere) of the geometric initial overlap: the disc segment or spherical cap of depth d₀
holding ``initial_overlap_fraction`` of the grain, of width 2√(2 R d₀ - d₀²).
"""

from __future__ import annotations

import math

from pfdem.config import Config
from pfdem.phasefield.activity import solid_activity
from pfdem.scenarios.grain_on_plate.config import GrainOnPlateSection
from pfdem.scenarios.grain_on_plate.geometry import (
    cap_depth_for_fraction,
    cap_radius,
    penetration_for_overlap,
)


def initial_contact_pressure_pa(s: GrainOnPlateSection) -> tuple[float, float]:
    """Pressure F / S_c on the initial geometric contact [Pa] and the contact width [m]."""
    radius = s.grain_radius_m
    if s.geometry == "axisymmetric":
        half = cap_radius(radius, cap_depth_for_fraction(radius, s.initial_overlap_fraction))
        return s.force_n / (math.pi * half**2), 2.0 * half
    half = cap_radius(radius, penetration_for_overlap(radius, s.initial_overlap_fraction))
    return s.force_n / (2.0 * half * s.thickness_m), 2.0 * half


def initial_contact_activity(config: Config) -> tuple[float, str]:
    """a_s of the initial contact, and the keys and values that set it."""
    s: GrainOnPlateSection = config.scenario  # type: ignore[assignment]
    chem = config.chemistry
    pressure, width = initial_contact_pressure_pa(s)
    a_s = float(
        solid_activity(
            pressure,
            chem.molar_volume_m3_per_mol,
            chem.temperature_k,
            chem.gas_constant_j_per_mol_k,
        )
    )
    surface = "" if s.geometry == "axisymmetric" else f" x thickness_m = {s.thickness_m!r} m"
    return a_s, (
        f"grain_on_plate.force_n = {s.force_n!r} N over the initial contact "
        f"({width:.3g} m wide{surface}, from grain_radius_m = {s.grain_radius_m!r} and "
        f"initial_overlap_fraction = {s.initial_overlap_fraction!r}): P = {pressure:.3g} Pa"
    )
