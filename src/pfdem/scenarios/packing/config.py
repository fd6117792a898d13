"""Config section ``[packing]``: a box of grains under a constant vertical stress (issue 9).

Grains are generated from a seed (``source = "generate"``) or read from a file of polygons
(``source = "file"``, docs/packing.md), each becoming its own phase field; fixed side walls and
floor and a force-controlled piston apply the oedometric stress ``stress_pa``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfdem.config import Config, Section, param, require


@dataclass(frozen=True)
class PackingSection(Section):
    """Grains, box, load, transport and coupling of the packing scenario."""

    section_name: ClassVar[str] = "packing"
    source: str = param("generate", doc="where the grains come from", choices=("generate", "file"))
    grains_file: str = param(
        "", doc="CSV (grain,x_m,y_m) or GeoJSON file of grain polygons (source = file)"
    )
    box_width_m: float = param(
        0.0, doc="inner box width for source = file [m] (generated boxes size themselves)", ge=0.0
    )
    n_grains: int = param(12, doc="number of generated grains", ge=1, le=200)
    mean_radius_m: float = param(
        50e-6, doc="mean equivalent radius of generated grains [m]", gt=0.0
    )
    radius_cv: float = param(
        0.15, doc="coefficient of variation of the log-normal grain radius", ge=0.0, le=1.0
    )
    irregularity: float = param(
        0.15, doc="radial noise of the generated grain outlines (0: regular)", ge=0.0, le=0.9
    )
    seed: int = param(0, doc="seed of the grain generator", ge=0)
    cell_size_m: float = param(3.125e-6, doc="cell size dx [m]", gt=0.0)
    thickness_m: float = param(100e-6, doc="out-of-plane thickness [m]", gt=0.0)
    stress_pa: float = param(1e6, doc="vertical stress applied by the piston [Pa]", gt=0.0)
    dem_overlap_fraction: float = param(
        0.01,
        doc="sets k_n = 2 σ / (f π R̄): a contact carrying σ·2R̄·t overlaps f of a grain [-]",
        gt=0.0,
        lt=0.2,
    )
    wall_stiffness_ratio: float = param(1.0, doc="k_n of grain–wall / grain–grain", gt=0.0)
    friction_coefficient: float = param(0.3, doc="Coulomb μ of all contacts", ge=0.0)
    max_initial_overlap_fraction: float = param(
        0.02, doc="largest overlap of two input grains / the smaller grain's area", ge=0.0, lt=1.0
    )
    grain_density_kg_per_m3: float = param(2650.0, doc="grain density [kg/m³]", gt=0.0)
    diffusivity_times_width_m3_per_s: float = param(
        4e-18, doc="contact-film transport κ_c·w [m³/s]", gt=0.0
    )
    film_width_m: float = param(12.5e-6, doc="numerical film width; κ_c = κ_c·w / it [m]", gt=0.0)
    pore_diffusivity_factor: float = param(100.0, doc="κ_c in the pore / κ_c in the film", gt=0.0)
    contact_criterion: float = param(
        0.1, doc="η_criterion: contact where both η ≥ it (or η ≥ it inside a wall)", gt=0.0, lt=1.0
    )
    n_vertices: int = param(24, doc="vertices of each grain polygon given to the DEM", ge=8)
    order_parameters: int = param(
        8, doc="phase fields shared by grains that never touch (graph colouring)", ge=1, le=64
    )
    coupling_interval_s: float = param(
        8640.0, doc="phase-field time between two DEM equilibria [s]", gt=0.0
    )
    stop_axial_strain: float = param(
        0.0, doc="stop the run once the axial strain reaches it (0: run to end_time) [-]",
        ge=0.0, lt=1.0,
    )  # fmt: skip
    dem_max_iterations: int = param(50000, doc="iteration cap of each DEM equilibrium", ge=100)

    def validate_with(self, config: Config) -> None:
        w = config.phase_field.interface_width_cells
        if self.source == "generate":
            radius_cells = self.mean_radius_m * (1 - self.radius_cv) / self.cell_size_m
            require(
                radius_cells >= 3 * w,
                f"packing: the smaller grains span {radius_cells:.3g} cells in radius; at least "
                f"3 interface widths ({3 * w:g} cells) are needed; refine cell_size_m",
            )
        else:
            require(bool(self.grains_file), "packing.grains_file must be given for source = file")
            require(
                self.box_width_m > 0.0,
                f"packing.box_width_m must be > 0 m for source = file, got {self.box_width_m}",
            )
