"""Config section ``[grain_on_plate]`` (paper §3, Table 4; REFERENCE §3).

One grain of radius R pressed by a constant force on a plate that does not dissolve, in a
closed domain (no evacuation). ``geometry = "plane"``: a cylinder in plane 2D with an
out-of-plane thickness; ``"axisymmetric"``: a sphere in (r, z) about the axis through its
centre. Δx = R/40 by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfdem.config import Config, Section, param, require
from pfdem.phasefield.free_energy import explicit_step_limit, gradient_coefficient

LAPLACIAN_BOUND_2D = 8.0
"""Gershgorin bound of the 5-point Laplacian (unit spacing) that sets the largest model step."""


def largest_step_s(config: Config) -> float:
    """The model's step without tilt, 2 s / (ρ κ + 2h) / L, capped by ``dt_max_s`` [s].

    No step of a run is longer (:class:`pfdem.phasefield.model.PhaseFieldModel`).
    """
    pf, num = config.phase_field, config.numerics
    kappa = gradient_coefficient(pf.barrier_height, pf.interface_width_cells)
    step = (
        explicit_step_limit(LAPLACIAN_BOUND_2D, kappa, pf.barrier_height, num.stability_safety)
        / pf.mobility_per_s
    )
    return step if num.dt_max_s is None else min(step, num.dt_max_s)


@dataclass(frozen=True)
class GrainOnPlateSection(Section):
    """Geometry, load, transport and coupling of the grain-on-plate test."""

    section_name: ClassVar[str] = "grain_on_plate"
    geometry: str = param(
        "plane",
        doc="'plane' (a cylinder of thickness thickness_m, 2D DEM) or 'axisymmetric' (a "
        "sphere of radius R in (r, z), axial force balance on the overlap volume of "
        "revolution; thickness_m, n_vertices, grain_density_kg_per_m3 and "
        "dem_max_iterations do not apply)",
        choices=("plane", "axisymmetric"),
    )
    grain_radius_m: float = param(100e-6, doc="initial grain radius R [m]", gt=0.0)
    cell_size_m: float = param(2.5e-6, doc="cell size dx [m] (paper: R/40)", gt=0.0)
    thickness_m: float = param(100e-6, doc="out-of-plane thickness of the simulation [m]", gt=0.0)
    initial_overlap_fraction: float = param(
        0.016,
        doc="initial overlap volume / grain volume (paper: 1.6 %; sphere: of (4/3)πR³)",
        gt=0.0,
        lt=0.5,
    )
    force_n: float = param(
        1.0, doc="constant force pressing the grain on the plate [N] (reference code: 1 N)", gt=0.0
    )
    plate_thickness_m: float = param(50e-6, doc="thickness of the plate [m]", gt=0.0)
    margin_m: float = param(
        50e-6, doc="pore space between the grain and the domain's sides and top [m]", gt=0.0
    )
    diffusivity_times_width_m3_per_s: float = param(
        4e-18,
        doc="contact-film transport κ_c·w in true SI [m³/s] (see docs/indentation.md)",
        gt=0.0,
    )
    film_width_m: float = param(
        12.5e-6, doc="numerical width of the contact film; κ_c = κ_c·w / film_width_m [m]", gt=0.0
    )
    pore_diffusivity_factor: float = param(100.0, doc="κ_c in the pore / κ_c in the film", gt=0.0)
    contact_criterion: float = param(
        0.1, doc="η_criterion: the contact is where η >= it inside the plate", gt=0.0, lt=1.0
    )
    diffusivity_map: str = param(
        "connected",
        doc="κ_c map: 'connected' (every interface cell diffusive), 'legacy' (pore η < ½, "
        "film, 0 elsewhere), 'authors' (reference code, with push-out); see "
        "pfdem.coupling.diffusivity_map",
        choices=("connected", "legacy", "authors"),
    )
    face_mean: str = param(
        "harmonic",
        doc="face average of κ_c in the solute matrix: 'harmonic' (no flux into a cell of "
        "κ_c = 0) or 'arithmetic' (finite-element-like coupling of neighbours)",
        choices=("harmonic", "arithmetic"),
    )
    n_vertices: int = param(30, doc="vertices of the grain polygon given to the DEM", ge=8)
    coupling_interval_s: float = param(
        8640.0, doc="phase-field time between two DEM equilibria [s]", gt=0.0
    )
    stop_strain: float = param(
        0.2, doc="the run stops when the strain ε = Δy/2R reaches this value", gt=0.0, lt=1.0
    )
    grain_density_kg_per_m3: float = param(
        2650.0, doc="grain density (DEM inertia) [kg/m³]", gt=0.0
    )
    dem_max_iterations: int = param(20000, doc="iteration cap of each DEM equilibrium", ge=100)

    def validate_with(self, config: Config) -> None:
        w = config.phase_field.interface_width_cells
        radius_cells = self.grain_radius_m / self.cell_size_m
        require(
            radius_cells >= 4 * w,
            f"grain_on_plate: the grain radius spans {radius_cells:.3g} cells; at least 4 "
            f"interface widths ({4 * w:g} cells) are needed; refine cell_size_m",
        )
        require(
            self.margin_m / self.cell_size_m >= 2 * w,
            f"grain_on_plate.margin_m = {self.margin_m:g} m must hold 2 interface widths "
            f"({2 * w * self.cell_size_m:g} m)",
        )
        # a coupling interval longer than the run is refused by pfdem.driver.preflight (for
        # every coupled scenario); the lower bound depends on this scenario's step
        end = config.run.end_time_s
        step = largest_step_s(config)
        require(
            self.coupling_interval_s >= step,
            f"grain_on_plate.coupling_interval_s = {self.coupling_interval_s:g} s is shorter "
            f"than one model step ({step:.4g} s): allowed {step:.4g} s to {end:g} s",
        )
        require(
            self.plate_thickness_m >= 0.25 * self.grain_radius_m,
            f"grain_on_plate.plate_thickness_m = {self.plate_thickness_m:g} m must be >= R/4 "
            f"({0.25 * self.grain_radius_m:g} m) to hold the indentation",
        )
        if self.geometry == "axisymmetric":
            from pfdem.scenarios.grain_on_plate.geometry import (
                cap_depth_for_fraction,
                cap_radius,
            )

            depth = cap_depth_for_fraction(self.grain_radius_m, self.initial_overlap_fraction)
            contact_cells = cap_radius(self.grain_radius_m, depth) / self.cell_size_m
            require(
                contact_cells >= w,
                f"grain_on_plate.initial_overlap_fraction = {self.initial_overlap_fraction:g} "
                f"gives a sphere an initial contact radius of {contact_cells:.3g} cells; "
                f"geometry 'axisymmetric' needs at least one interface width ({w:g} cells) "
                f"to resolve the contact: raise it or refine cell_size_m",
            )
            require(
                self.plate_thickness_m >= depth + w * self.cell_size_m,
                f"grain_on_plate.plate_thickness_m = {self.plate_thickness_m:g} m must hold "
                f"the initial cap depth {depth:g} m plus one interface width in geometry "
                f"'axisymmetric'",
            )
