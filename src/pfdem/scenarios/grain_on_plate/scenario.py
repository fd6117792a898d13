"""Grain on plate (paper §3): PF-DEM coupling of one dissolving grain under a constant force.

Every ``coupling_interval_s`` (and at t = 0) the coupling loop of REFERENCE §3 runs, each
exchange a named function of :mod:`pfdem.coupling`:

1. grain polygon from η (:func:`grain_polygon`, ``n_vertices`` angular sectors);
2. DEM equilibrium of the polygon pressed by F on the fixed plate (:mod:`pfdem.dem`, volume
   law F_n = k_n V with k_n = F / V₀ so the initial overlap is ``initial_overlap_fraction``);
3. η moved by the DEM displacement (:func:`move_phase_map`, bilinear);
4. contact zone (η ≥ η_criterion inside the plate), its width along the plate (sub-cell ends),
   P = F_n / S_c, a_s = exp(P V_m/RT) in the contact, 1 elsewhere; the width of the DEM overlap
   polygon and F_n over it are reported beside them (``overlap_width_m``,
   ``overlap_pressure_pa``) but do not drive a_s: a_s acts on the zone's cells, so P is the
   force over the zone's surface (docs/grain_on_plate.md);
5. κ_c map of ``diffusivity_map``, the push-out of the solute its non-diffusive cells hold,
   (connected map) their exchange targets until the next coupling, and the stranded / trapped /
   displaced fractions: :mod:`.solute_map` (its doc has the maps and the fractions). With
   "connected" step 3 continues η across the domain walls (a grain phase grown through the
   plate is not erased by a move away from its bottom).

``geometry = "axisymmetric"``: a sphere in (r, z) about its axis (:mod:`.geometry`): step 2
is the axial balance F = k_n V on the overlap volume of revolution of the lower η = ½ surface
(k_n = F / V₀, V₀ of (4/3)πR³), step 3 an axial shift, step 4 S_c = π a² (zone radius a).

Between couplings the phase field runs with these maps. A DEM equilibrium that does not
converge stops the run (:class:`DEMEquilibriumError`) before anything of it is used. The
domain is closed; the change of ∫η made by the interpolation of step 3 is booked as a source
in the mass balance. The vertical strain is ε = Δy / 2R from the first equilibrium (which only
seats the polygon), not Δy / 4R as the reference computed it. Time is the elapsed simulated
time (the reference summed step sizes, 200 × too small).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.config import Config
from pfdem.coupling.dem_to_pf import (
    contact_pressure,
    contact_width_interpolated,
    contact_zone,
    move_phase_map,
)
from pfdem.coupling.pf_to_dem import grain_polygon
from pfdem.driver.simulation import SimulationDivergedError
from pfdem.grid import Grid
from pfdem.io.run_folder import FieldSpec
from pfdem.phasefield.activity import solid_activity
from pfdem.phasefield.free_energy import equilibrium_profile
from pfdem.scenarios.base import Scenario
from pfdem.scenarios.common import build_model, phase_field_parameters, scaling_for
from pfdem.scenarios.grain_on_plate.config import GrainOnPlateSection
from pfdem.scenarios.grain_on_plate.contact_load import initial_contact_activity
from pfdem.scenarios.grain_on_plate.geometry import (
    axial_equilibrium,
    cap_depth_for_fraction,
    initial_contact_strain,
    lower_surface_heights,
    mirrored,
    overlap_radius,
    overlap_width,
    penetration_for_overlap,
)
from pfdem.scenarios.grain_on_plate.solute_map import SoluteMap

log = logging.getLogger(__name__)


class DEMEquilibriumError(SimulationDivergedError):
    """The DEM equilibrium of a coupling did not converge; the run stops before it is used."""

    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status


class GrainOnPlate(SoluteMap, Scenario):
    name = "grain_on_plate"
    section = GrainOnPlateSection

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        s: GrainOnPlateSection = config.scenario  # type: ignore[assignment]
        self.s = s
        dx = s.cell_size_m
        self.scaling = scaling_for(config, dx)
        self.axisymmetric = s.geometry == "axisymmetric"
        shape, self.plate_top, centre = self.domain_cells(s)
        self.radius_cells = s.grain_radius_m / dx
        self.grid = Grid(shape, 1.0, "axisymmetric" if self.axisymmetric else "cartesian")
        self.centre0 = np.array(centre)
        radius = self.radius_cells
        params = phase_field_parameters(config, dx)
        i, j = np.indices(self.grid.shape, dtype=float) + 0.5
        r = np.hypot(i - self.centre0[0], j - self.centre0[1])
        eta = equilibrium_profile(r - radius, params.kappa, params.barrier_height)[None]
        self.plate_mask = np.zeros(self.grid.shape, dtype=bool)
        self.plate_mask[:, : self.plate_top] = True
        c = np.full(self.grid.shape, config.chemistry.c_eq_mol_per_m3)
        grain_volume = (
            4.0 / 3.0 * math.pi * s.grain_radius_m**3
            if self.axisymmetric
            else math.pi * s.grain_radius_m**2 * s.thickness_m
        )
        self.k_n = s.force_n / (s.initial_overlap_fraction * grain_volume)
        self.model = build_model(
            config,
            self.grid,
            self.scaling,
            eta,
            c,
            np.zeros(self.grid.shape),
            solid_activity=np.ones(self.grid.shape),
            face_mean=s.face_mean,
        )
        self.displacement_m = 0.0
        self.initial_settlement_m = 0.0
        self.remap_mass = 0.0
        self.next_coupling = 0.0
        self.couplings = 0
        self.coupling_time_s = 0.0
        self.contact: dict[str, float] = {}
        self.dem_status = ""
        self.init_solute_map()

    @classmethod
    def largest_solid_activity(cls, config: Config) -> tuple[float, str]:
        return initial_contact_activity(config)

    @staticmethod
    def initial_depth_m(s: GrainOnPlateSection) -> float:
        """Initial indentation d₀ [m]: the disc segment or spherical cap of the overlap."""
        if s.geometry == "axisymmetric":
            return cap_depth_for_fraction(s.grain_radius_m, s.initial_overlap_fraction)
        return penetration_for_overlap(s.grain_radius_m, s.initial_overlap_fraction)

    @classmethod
    def domain_cells(
        cls, s: GrainOnPlateSection
    ) -> tuple[tuple[int, int], int, tuple[float, float]]:
        """Grid shape, plate top (cells) and initial grain centre (cells) of the section.

        Plane: x spans the grain and a margin on both sides; axisymmetric: r from the axis
        through the grain centre to R + margin.
        """
        dx = s.cell_size_m
        radius, margin = s.grain_radius_m / dx, s.margin_m / dx
        plate_top = round(s.plate_thickness_m / dx)
        if s.geometry == "axisymmetric":
            depth = cap_depth_for_fraction(radius, s.initial_overlap_fraction)
        else:
            depth = penetration_for_overlap(radius, s.initial_overlap_fraction)
        ny = round(plate_top + 2 * radius - depth + margin)
        if s.geometry == "axisymmetric":
            return (round(radius + margin), ny), plate_top, (0.0, plate_top + radius - depth)
        nx = round(2 * (radius + margin))
        return (nx, ny), plate_top, (nx / 2.0, plate_top + radius - depth)

    @classmethod
    def grid_cells(cls, config: Config) -> int:
        shape, _, _ = cls.domain_cells(config.scenario)  # type: ignore[arg-type]
        return shape[0] * shape[1]

    # -- the coupling loop --------------------------------------------------------------------
    def dem_equilibrium(self, vertices_m: NDArray[np.float64]) -> tuple[float, float, str, float]:
        """Vertical displacement [m], normal force [N], status and overlap width [m] at
        equilibrium.

        Raises
        ------
        DEMEquilibriumError
            when the equilibrium did not converge (nothing of the state has changed yet, so
            the last checkpoint stays a good one).
        """
        from pfdem.dem import Body, ContactLaw, DEMSystem, Polygon, plate, relax_to_equilibrium

        s, dx = self.s, self.s.cell_size_m
        if self.axisymmetric:
            return self.axial_dem_equilibrium()
        width = self.grid.shape[0] * dx
        grain = Body(
            Polygon(vertices_m),
            density=s.grain_density_kg_per_m3,
            applied_force=(0.0, -s.force_n),
            blocked_dofs=("x", "rotation"),
        )
        bodies = [plate(-width, 2 * width, -width, self.plate_top * dx), grain]
        system = DEMSystem(
            bodies, ContactLaw(k_n=self.k_n), thickness=s.thickness_m, local_damping=0.5
        )
        result = relax_to_equilibrium(
            system, s.force_n, monitor_body=1, max_iterations=s.dem_max_iterations
        )
        if result.status.name != "CONVERGED":
            raise DEMEquilibriumError(
                result.status.name,
                f"DEM equilibrium {result.status.name} after {result.iterations} iterations at "
                f"t = {self.time_s:.6g} s (coupling {self.couplings}): {result.message}; the "
                f"run stops and keeps its last good checkpoint (raise "
                f"grain_on_plate.dem_max_iterations and resume)",
            )
        move = system.displacement(1)
        contacts = system.contacts(with_polygons=True)
        force = float(sum(c.normal_force for c in contacts))
        width = overlap_width([p for c in contacts for p in c.overlap_polygons])
        return float(move.translation[1]), force, result.status.name, width

    def axial_dem_equilibrium(self) -> tuple[float, float, str, float]:
        """The sphere's DEM: F = k_n V(u) on the overlap volume of revolution
        (:func:`axial_equilibrium`); returns u [m], F [N], status and the overlap's
        diameter 2 a_V [m] (a_V: radius where the η = ½ profile meets the plate)."""
        dx = self.s.cell_size_m
        heights = lower_surface_heights(self.model.eta[0], dx)
        plane = self.plate_top * dx
        u, volume = axial_equilibrium(heights, plane, dx, self.k_n, self.s.force_n)
        return u, self.k_n * volume, "CONVERGED", 2.0 * overlap_radius(heights + u, plane, dx)

    def contact_surface_m2(self, width_m: float) -> float:
        """S_c [m²]: width × thickness (plane) or π a² with a = width / 2 (sphere)."""
        if self.axisymmetric:
            return math.pi * (0.5 * width_m) ** 2
        return width_m * self.s.thickness_m

    def couple(self) -> None:
        """One pass of the coupling loop (module doc, steps 1-5)."""
        s, dx, model = self.s, self.s.cell_size_m, self.model
        vertices = (
            np.zeros((0, 2)) if self.axisymmetric else grain_polygon(model.eta[0], s.n_vertices, dx)
        )
        dy, force, self.dem_status, dem_width_m = self.dem_equilibrium(vertices)
        before = float(self.grid.integrate(model.eta[0]))
        outside = self.phase_outside()
        model.eta[0] = move_phase_map(model.eta[0], (0.0, dy), spacing=dx, outside=outside)
        self.remap_mass += model.params.beta * (before - float(self.grid.integrate(model.eta[0])))
        if self.couplings == 0:
            # the first equilibrium only seats the polygon (its area is not exactly the disc's)
            self.initial_settlement_m = -dy
        else:
            self.displacement_m -= dy
        self.coupling_time_s = self.time_s
        zone = contact_zone(model.eta[0], self.plate_mask, s.contact_criterion)
        if self.axisymmetric:  # the diameter 2a of the zone mirrored about the axis
            width_m = contact_width_interpolated(
                mirrored(model.eta[0]), mirrored(zone), s.contact_criterion, dx
            )
        else:
            width_m = contact_width_interpolated(model.eta[0], zone, s.contact_criterion, dx)
        chem = self.config.chemistry
        surface = self.contact_surface_m2(width_m)
        pressure = contact_pressure(force, surface, 1.0) if width_m > 0 else 0.0
        dem_pressure = (
            contact_pressure(force, self.contact_surface_m2(dem_width_m), 1.0)
            if dem_width_m > 0
            else 0.0
        )
        a_s = float(
            solid_activity(
                pressure,
                chem.molar_volume_m3_per_mol,
                chem.temperature_k,
                chem.gas_constant_j_per_mol_k,
            )
        )
        model.set_solid_activity(np.where(zone, a_s, 1.0))
        self.update_diffusivity(zone)
        self.contact = {
            "pressure_pa": pressure,
            "solid_activity": a_s,
            "contact_width_m": width_m,
            "normal_force_n": force,
            "overlap_width_m": dem_width_m,
            "overlap_pressure_pa": dem_pressure,
        }
        self.couplings += 1

    def before_step(self, dt: float) -> None:
        if self.model.time >= self.next_coupling * (1 - 1e-12):
            self.couple()
            self.next_coupling = self.model.time + self.scaling.time_to_internal(
                self.s.coupling_interval_s
            )

    def should_stop(self) -> str | None:
        strain = self.displacement_m / (2 * self.s.grain_radius_m)
        if strain >= self.s.stop_strain:
            return f"strain {strain:.4g} reached grain_on_plate.stop_strain"
        return None

    def mass_sources(self) -> float:
        return self.remap_mass

    # -- measures ---------------------------------------------------------------------------
    def pore_supersaturation(self) -> float:
        pore = (self.model.eta[0] < 0.5) & ~self.plate_mask
        return float(np.mean(self.model.c[pore] - 1.0)) if pore.any() else float("nan")

    def measure(self) -> dict[str, float]:
        if not self.contact:
            self.couple()
            self.next_coupling = self.scaling.time_to_internal(self.s.coupling_interval_s)
        # plane: the grain's cross-section; sphere: its meridian section (both halves)
        area = float(self.model.eta[0].sum()) * self.s.cell_size_m**2
        if self.axisymmetric:
            area *= 2.0
        return {
            "time_s": self.time_s,
            "coupling_time_s": self.coupling_time_s,
            "displacement_m": self.displacement_m,
            "strain": self.displacement_m / (2 * self.s.grain_radius_m),
            "pressure_pa": self.contact["pressure_pa"],
            "solid_activity": self.contact["solid_activity"],
            "contact_width_m": self.contact["contact_width_m"],
            "normal_force_n": self.contact["normal_force_n"],
            "overlap_width_m": self.contact["overlap_width_m"],
            "overlap_pressure_pa": self.contact["overlap_pressure_pa"],
            "pore_supersaturation": self.pore_supersaturation(),
            "grain_area_m2": area,
            "stranded_fraction": self.stranded_fraction,
            "trapped_fraction": self.trapped_fraction,
            "displaced_fraction": self.displaced_fraction,
            "coupling_mass_error": self.coupling_mass_error,
        }

    def summary(self, series: list[dict[str, float]]) -> dict[str, Any]:
        """Final state and the Spiers fits (pfdem.analysis.spiers).

        ``spiers_n`` is the whole-run fit (the paper's); ``spiers_n_<window>`` the fits over
        ε ≤ 0.05, ε ≤ 0.1 and the last third of the run, each with r and its 95 % interval;
        ``spiers_offset_n`` the finite-initial-contact law with ε₀ fixed by the run's own
        initial contact (:func:`initial_contact_strain`), ``spiers_offset_nominal_n`` with the
        ideal disc's ε₀ = d₀/2R, ``spiers_offset_free_n`` with ε₀ fitted; ``local_n_late`` the
        median of the local exponent 1/(d ln ε/d ln t) - 1 over the last third (NaN, with
        ``local_n_late_reason``, when it holds too few couplings). All on the strain levels,
        one per coupling, each at its coupling's time (the series' ``coupling_time_s``;
        :func:`pfdem.analysis.spiers.spiers_summary`).
        """
        from pfdem.analysis.spiers import spiers_summary

        t = np.array([r["time_s"] for r in series])
        eps = np.array([r["strain"] for r in series])
        # NaN for rows of a run resumed from a checkpoint written before the column
        level_times = np.array([r.get("coupling_time_s", np.nan) for r in series])
        out: dict[str, Any] = {
            "final_strain": float(eps[-1]),
            "final_solid_activity": series[-1]["solid_activity"],
            "final_contact_width_m": series[-1]["contact_width_m"],
            "final_overlap_width_m": series[-1]["overlap_width_m"],
            "final_pore_supersaturation": series[-1]["pore_supersaturation"],
            "initial_pressure_pa": series[0]["pressure_pa"],
            "initial_overlap_pressure_pa": series[0]["overlap_pressure_pa"],
            "couplings": self.couplings,
            "initial_settlement_m": self.initial_settlement_m,
            "last_dem_status": self.dem_status,
            "k_n_n_per_m3": self.k_n,
            "max_coupling_mass_error": max(r["coupling_mass_error"] for r in series),
            "max_stranded_fraction": max(r["stranded_fraction"] for r in series),
            "max_trapped_fraction": max(r.get("trapped_fraction", 0.0) for r in series),
            "max_displaced_fraction": max(r.get("displaced_fraction", 0.0) for r in series),
        }
        radius = self.s.grain_radius_m  # ε₀: the run's initial contact, and the ideal disc's
        fits = spiers_summary(
            t,
            eps,
            initial_strain=initial_contact_strain(radius, series[0]["overlap_width_m"]),
            level_times=level_times,
            nominal_strain=self.initial_depth_m(self.s) / (2 * radius),
        )
        for key in [k for k in fits if k.startswith("spiers_offset") and k.endswith("_error")]:
            log.warning("%s fit failed: %s", key.removesuffix("_error"), fits[key])
        out.update(fits)
        return out

    def snapshot(self) -> tuple[dict[str, NDArray[np.float64]], dict[str, FieldSpec]]:
        length = self.scaling.length_m
        names = ("r_m", "z_m") if self.axisymmetric else ("x_m", "y_m")
        coords = {names[a]: self.grid.centers(a) * length for a in range(2)}
        dims = names
        return coords, {
            **self.model_fields(dims, "grain"),
            "plate": FieldSpec(self.plate_mask.astype(float), dims, "1", "plate mask"),
        }

    # -- checkpoints ------------------------------------------------------------------------
    checkpoint_scalars = (
        "displacement_m",
        "initial_settlement_m",
        "remap_mass",
        "next_coupling",
        "couplings",
        "coupling_time_s",
        "stranded_fraction",
        "coupling_mass_error",
    )

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["grain_on_plate.contact"] = dict(self.contact)
        state.update(self.solute_state())
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        key = f"{self.name}.coupling_time_s"
        if key not in state:
            # a checkpoint written before coupling_time_s was kept: the latest coupling was
            # at next_coupling - coupling_interval_s (before_step schedules it so)
            interval = self.scaling.time_to_internal(self.s.coupling_interval_s)
            last = self.scaling.time_to_si(
                max(float(state[f"{self.name}.next_coupling"]) - interval, 0.0)
            )
            state = {**state, key: last}
        super().load_state_dict(state)
        self.contact = {k: float(v) for k, v in state["grain_on_plate.contact"].items()}
        self.load_solute_state(state, coupled=bool(self.contact))
