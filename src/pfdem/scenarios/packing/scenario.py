"""Packing (issue 9): PF-DEM coupling of many grains under a constant vertical stress.

Every ``coupling_interval_s`` (and at t = 0) the coupling loop generalises the grain on a
plate to a box of grains (docs/packing.md):

1. a polygon per grain from its own η_j (:func:`grain_polygon` on the grain's box);
2. DEM equilibrium of all grains, translation and rotation free, friction on, between fixed
   side walls and floor under a force-controlled piston (F = σ W t; volume law with
   k_n = 2σ/(f π R̄), walls ``wall_stiffness_ratio`` × k_n; the DEM walls reach out of the
   grid, and a grain whose overlap with a wall is deeper than the grid's walls hold stops the
   run, :mod:`.walls`);
3. each η_j moved by its grain's own rigid motion (:class:`GrainBoxes.move`);
4. per contact pair, the zone (grain–grain: both η ≥ η_criterion; grain–wall: η ≥ η_criterion
   inside the wall), its width S_c/t across the DEM normal, P = F_n/S_c, a_s = exp(P V_m/RT)
   in the zone, 1 elsewhere (:mod:`.contact_pass`);
5. κ_c map: :func:`~pfdem.coupling.diffusivity_map.connected_map` with the film value
   κ_c·w/film_width in the zones (their union), ``pore_diffusivity_factor`` × that in the pore
   and the walls as solids: every interface cell exchanges solute with the pore and the film.

The grains share ``order_parameters`` phase fields (:mod:`.phase_maps`); c is on the whole
domain, which is closed. The change of ∫Σ η made by the interpolation of step 3 is booked as a
source in the mass balance, and reported per coupling (``remap_drift_relative``). The axial
strain is the piston's travel over the sample height at the first equilibrium; the series'
``coupling_time_s`` is the time of the latest coupling, at which that strain was set (the
creep fits time each strain level by it, :mod:`.creep_fits`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.config import Config, ConfigError
from pfdem.coupling.diffusivity_map import connected_map
from pfdem.coupling.pf_to_dem import grain_polygon
from pfdem.dem import DEMFrame, Polygon
from pfdem.driver.simulation import SimulationDivergedError
from pfdem.grid import Grid
from pfdem.io.run_data import Snapshot
from pfdem.io.run_folder import FieldSpec
from pfdem.io.vtk_series import ExtraVtkWriter
from pfdem.phasefield.tilt import tilt_warning
from pfdem.scenarios.base import Scenario
from pfdem.scenarios.common import build_model, phase_field_parameters, scaling_for
from pfdem.scenarios.packing.box import (
    grain_pad,
    grid_shape,
    overlap_reserve_m,
    packing_grid_cells,
    tail_cells,
    wall_cells,
)
from pfdem.scenarios.packing.config import PackingSection
from pfdem.scenarios.packing.contact_pass import WALLS, contact_pass
from pfdem.scenarios.packing.contact_tilt import coupling_tilt
from pfdem.scenarios.packing.creep_fits import creep_fits
from pfdem.scenarios.packing.dem_series import movie_frame, write_dem_vtk_series
from pfdem.scenarios.packing.grains import contact_law, load_grains, mean_equivalent_radius_m
from pfdem.scenarios.packing.phase_maps import (
    GrainBoxes,
    colour_grains,
    polygon_box,
    raster_grain,
)
from pfdem.scenarios.packing.rearrangement import (
    contact_changes,
    pair_array,
    series_measures,
    strong_network,
)
from pfdem.scenarios.packing.walls import BoxWalls

BoolArray = NDArray[np.bool_]
#: gap (cells) kept between the boxes of two grains of one order parameter
COLOUR_GAP_CELLS = 2

log = logging.getLogger(__name__)


class PackingDEMError(SimulationDivergedError):
    """A coupling's DEM equilibrium did not converge; the run stops before it is used."""

    def __init__(self, status: str, message: str) -> None:
        super().__init__(message)
        self.status = status


class Packing(Scenario):
    name = "packing"
    section = PackingSection
    checkpoint_scalars = (
        "piston_y_m",
        "reference_height_m",
        "remap_mass",
        "last_remap_mass",
        "next_coupling",
        "couplings",
        "coupling_time_s",
        "recoloured",
    )

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        s: PackingSection = config.scenario  # type: ignore[assignment]
        self.s = s
        dx = s.cell_size_m
        self.scaling = scaling_for(config, dx)
        params = phase_field_parameters(config, dx)
        w = config.phase_field.interface_width_cells
        grains, width = load_grains(s)
        self.n_grains = len(grains)
        self.mean_radius_m = mean_equivalent_radius_m(grains)
        self.law = contact_law(s, self.mean_radius_m)
        self.overlap_reserve_m = overlap_reserve_m(s.dem_overlap_fraction, self.mean_radius_m)
        self.wall_cells = nw = wall_cells(w, dx, self.overlap_reserve_m)
        self.tail_cells = tail_cells(w)
        self.pad = grain_pad(w)
        self.inner_cells = math.ceil(width / dx - 1e-9)
        self.width_m = self.inner_cells * dx
        top = max(float(g.vertices[:, 1].max()) for g in grains)
        nx, ny = grid_shape(w, dx, width, top, self.overlap_reserve_m)
        self.grid = Grid((nx, ny), 1.0, "cartesian")
        self.offset_m = np.array([nw * dx, nw * dx])
        self.piston_y_m = nw * dx + top
        self.reference_height_m = 0.0
        cells = [Polygon((g.vertices + self.offset_m) / dx) for g in grains]
        self.walls = BoxWalls((nx, ny), nw, self.tail_cells, dx, self.mean_radius_m)
        hit = self.walls.first_penetration([g.vertices * dx for g in cells], self.piston_y_m)
        if hit is not None:
            raise ConfigError(
                f"packing: {hit.describe(nw, self.overlap_reserve_m)} before the first "
                f"coupling; lower packing.dem_overlap_fraction (now {s.dem_overlap_fraction:g})"
            )
        boxes, maps = [], []
        for g in cells:
            box, eta_j = raster_grain(g, self.grid.shape, self.pad, params.kappa,
                                      params.barrier_height)  # fmt: skip
            boxes.append(box)
            maps.append(eta_j)
        box_array = np.array(boxes, dtype=np.int64)
        try:
            colour = colour_grains(box_array, COLOUR_GAP_CELLS, s.order_parameters)
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        self.boxes = GrainBoxes(colour, box_array, COLOUR_GAP_CELLS)
        eta = np.zeros((s.order_parameters, nx, ny))
        for j, eta_j in enumerate(maps):
            i0, i1, j0, j1 = box_array[j]
            eta[colour[j], i0:i1, j0:j1] = eta_j
        self.masks = self.walls.masks(self.piston_y_m)
        c = np.full(self.grid.shape, config.chemistry.c_eq_mol_per_m3)
        self.film_diffusivity_m2_per_s = s.diffusivity_times_width_m3_per_s / s.film_width_m
        self.model = build_model(
            config, self.grid, self.scaling, eta, c, np.zeros(self.grid.shape),
            solid_activity=np.ones(self.grid.shape),
        )  # fmt: skip
        self.remap_mass = 0.0
        self.last_remap_mass = 0.0
        self.next_coupling = 0.0
        self.couplings = 0
        self.coupling_time_s = 0.0
        self.recoloured = 0
        self.contact: dict[str, float] = {}
        self.dem_status = ""
        self.tilt_warned = False
        self.dem_iterations = 0
        self.dem_frame: DEMFrame | None = None
        self.contact_pairs: NDArray[np.int64] | None = None

    @classmethod
    def grid_cells(cls, config: Config) -> int:
        """Cells of the grid, without packing or allocating (:func:`.packing_grid_cells`)."""
        s: PackingSection = config.scenario  # type: ignore[assignment]
        return packing_grid_cells(s, config.phase_field.interface_width_cells)

    # -- the coupling loop --------------------------------------------------------------------
    def grain_polygons_m(self) -> list[NDArray[np.float64]]:
        """Polygon (m, domain frame) of every grain from its η_j (step 1)."""
        dx = self.s.cell_size_m
        out = []
        for j in range(self.n_grains):
            v = grain_polygon(self.boxes.view(self.model.eta, j), self.s.n_vertices, spacing=dx)
            out.append(v + dx * self.boxes.box[j, [0, 2]])
        return out

    def dem_equilibrium(self, polygons: list[NDArray[np.float64]]) -> Any:
        """The DEM system of the grains and walls at equilibrium (step 2)."""
        from pfdem.dem import Body, DEMSystem, Polygon, relax_to_equilibrium

        s = self.s
        bodies = [Body(Polygon(v), density=s.grain_density_kg_per_m3, name=f"grain {k}")
                  for k, v in enumerate(polygons)]  # fmt: skip
        force = s.stress_pa * self.width_m * s.thickness_m
        bodies += self.walls.dem_bodies(self.piston_y_m, force, s.grain_density_kg_per_m3)
        system = DEMSystem(bodies, self.law, s.thickness_m, local_damping=0.7)
        result = relax_to_equilibrium(
            system, force, monitor_body=self.n_grains + 3,
            max_iterations=s.dem_max_iterations,
        )  # fmt: skip
        if not result.converged:
            raise PackingDEMError(
                result.status.name,
                f"DEM equilibrium {result.status.name} after {result.iterations} iterations at "
                f"t = {self.time_s:.6g} s (coupling {self.couplings}): {result.message}; the run "
                "stops and keeps its last good checkpoint (raise packing.dem_max_iterations "
                "and resume)",
            )
        self.dem_status = result.status.name
        self.dem_iterations = result.iterations
        return system

    def couple(self) -> None:
        """One pass of the coupling loop (module doc, steps 1-5)."""
        s, dx, model = self.s, self.s.cell_size_m, self.model
        system = self.dem_equilibrium(self.grain_polygons_m())
        piston_y = float(system.polygon(self.n_grains + 3).vertices[:, 1].min())
        polygons = [system.polygon(j).vertices for j in range(self.n_grains)]
        if (hit := self.walls.first_penetration(polygons, piston_y)) is not None:
            raise PackingDEMError(
                "WALL_PENETRATION",
                f"{hit.describe(self.wall_cells, self.overlap_reserve_m)} at the DEM equilibrium"
                f" of t = {self.time_s:.6g} s (coupling {self.couplings}); stiffer contacts hold"
                f" it: lower packing.dem_overlap_fraction (now {s.dem_overlap_fraction:g}) or "
                f"raise packing.wall_stiffness_ratio (now {s.wall_stiffness_ratio:g}); the run "
                "stops and keeps its last good checkpoint",
            )
        self.dem_frame = DEMFrame.from_system(system)
        before = float(model.eta.sum())
        boxes = np.array([polygon_box(system.polygon(j).vertices / dx, self.grid.shape, self.pad)
                          for j in range(self.n_grains)], dtype=np.int64)  # fmt: skip
        self.recoloured += self.boxes.prepare_moves(model.eta, boxes)
        for j in range(self.n_grains):
            move = system.displacement(j)
            centre = system.arrays.initial_position[j] / dx
            self.boxes.move(model.eta, j, move.translation / dx, move.rotation, centre, boxes[j])
        self.recoloured += self.boxes.separate(model.eta)
        change = model.params.beta * (before - float(model.eta.sum()))
        self.remap_mass += change
        self.last_remap_mass = change
        self.piston_y_m = float(system.polygon(self.n_grains + 3).vertices[:, 1].min())
        self.masks = self.walls.masks(self.piston_y_m)
        if self.couplings == 0:
            self.reference_height_m = self.piston_y_m - self.wall_cells * dx
        contacts = contact_pass(
            system.contacts(with_polygons=False), model.eta, self.boxes, self.masks,
            self.n_grains, criterion=s.contact_criterion, cell_size_m=dx,
            thickness_m=s.thickness_m, chemistry=self.config.chemistry,
        )  # fmt: skip
        a_s = contacts.activity
        model.set_solid_activity(a_s)
        walls = np.logical_or.reduce([self.masks[k] for k in WALLS])
        film = self.film_diffusivity_m2_per_s
        factor, crit = s.pore_diffusivity_factor, s.contact_criterion
        kappa = connected_map(model.eta, contacts.zones, film, factor * film, walls, crit)
        model.set_diffusivity(self.scaling.diffusivity_to_internal(kappa))
        made, lost = contact_changes(self.contact_pairs, contacts.pairs)
        self.contact_pairs = pair_array(contacts.pairs)
        strong_share, strong_force = strong_network(np.array(contacts.grain_forces_n))
        moves = [system.displacement(j) for j in range(self.n_grains)]
        self.contact = {
            **contacts.measures(self.n_grains),
            "largest_tilt_over_barrier": self._largest_tilt(a_s) / model.params.barrier_height,
            "dem_iterations": float(self.dem_iterations),
            "contacts_made": float(made),
            "contacts_lost": float(lost),
            "max_grain_move_m": max(float(np.hypot(*m.translation)) for m in moves),
            "max_grain_rotation_rad": max(abs(m.rotation) for m in moves),
            "strong_contact_fraction": strong_share,
            "strong_force_share": strong_force,
        }
        self.couplings += 1
        self.coupling_time_s = self.time_s

    def after_step(self) -> None:
        """Couple at the end of the step that reaches the next coupling time, so that the
        series row of that time holds the new equilibrium; the schedule is fixed (k × the
        interval), not restarted from the step's end."""
        if self.model.time >= self.next_coupling * (1 - 1e-12):
            self.couple()
            interval = self.scaling.time_to_internal(self.s.coupling_interval_s)
            while self.next_coupling <= self.model.time * (1 + 1e-12):
                self.next_coupling += interval

    def should_stop(self) -> str | None:
        strain = self.axial_strain()
        if self.s.stop_axial_strain > 0.0 and strain >= self.s.stop_axial_strain:
            return f"axial strain {strain:.4g} reached packing.stop_axial_strain"
        return None

    def mass_sources(self) -> float:
        return self.remap_mass

    # -- measures -----------------------------------------------------------------------------
    def axial_strain(self) -> float:
        """Piston travel since the first equilibrium / the sample height then (0 before)."""
        if self.reference_height_m <= 0.0:
            return 0.0
        return (self.reference_height_m - self.height_m()) / self.reference_height_m

    def height_m(self) -> float:
        """Sample height: piston face above the floor (m)."""
        return self.piston_y_m - self.wall_cells * self.s.cell_size_m

    def solid_area_m2(self) -> float:
        return float(self.model.eta.sum()) * self.s.cell_size_m**2

    def pore_supersaturation(self) -> float:
        walls = np.logical_or.reduce([self.masks[k] for k in WALLS])
        pore = (self.model.eta.sum(axis=0) < 0.5) & ~walls
        return float(np.mean(self.model.c[pore] - 1.0)) if pore.any() else float("nan")

    def measure(self) -> dict[str, float]:
        if not self.contact:
            self.couple()
            self.next_coupling = self.scaling.time_to_internal(self.s.coupling_interval_s)
        h = self.height_m()
        total = self.model.conserved_mass()
        return {
            "time_s": self.time_s,
            "axial_strain": self.axial_strain(),
            "couplings": float(self.couplings),
            "coupling_time_s": self.coupling_time_s,
            "porosity": 1.0 - self.solid_area_m2() / (self.width_m * h),
            "height_m": h,
            "solid_area_m2": self.solid_area_m2(),
            **self.contact,
            "pore_supersaturation": self.pore_supersaturation(),
            "remap_drift_relative": self.last_remap_mass / total if total else 0.0,
        }

    def _largest_tilt(self, a_s: NDArray[np.float64]) -> float:
        """:func:`coupling_tilt` of this coupling; its warning is logged once per run."""
        tilt, text = coupling_tilt(a_s, self.config, self.s)
        if text is not None and not self.tilt_warned:
            log.warning("coupling %d: %s", self.couplings, text)
            self.tilt_warned = True
        return tilt

    def summary(self, series: list[dict[str, float]]) -> dict[str, Any]:
        t = np.array([r["time_s"] for r in series])
        eps = np.array([r["axial_strain"] for r in series])
        out: dict[str, Any] = {
            "n_grains": self.n_grains,
            "order_parameters": int(self.model.eta.shape[0]),
            "grains_recoloured": self.recoloured,
            "phase_field_bytes": int(self.model.eta.nbytes),
            "final_axial_strain": float(eps[-1]),
            "initial_porosity": series[0]["porosity"],
            "final_porosity": series[-1]["porosity"],
            "final_coordination_number": series[-1]["coordination_number"],
            "final_mean_pressure_pa": series[-1]["mean_pressure_pa"],
            "final_pore_supersaturation": series[-1]["pore_supersaturation"],
            "max_remap_drift_relative": float(max(abs(r["remap_drift_relative"]) for r in series)),
            "couplings": self.couplings,
            "last_dem_status": self.dem_status,
            "k_n_n_per_m3": self.law.k_n,
        }
        tilts = [r["largest_tilt_over_barrier"] for r in series if "largest_tilt_over_barrier" in r]
        if tilts:
            h = self.model.params.barrier_height
            out["largest_tilt_over_barrier"] = float(max(tilts))
            text = tilt_warning(max(tilts) * h, "the largest over the couplings", h)
            if text is not None:
                out["tilt_warning"] = text
        if "contacts_made" in series[0]:
            out.update(series_measures({k: np.array([r[k] for r in series]) for k in series[0]}))
        # NaN for rows of a run resumed from a checkpoint written before the column
        level_times = np.array([r.get("coupling_time_s", np.nan) for r in series])
        out.update(creep_fits(t, eps, level_times))
        return out

    def snapshot(self) -> tuple[dict[str, NDArray[np.float64]], dict[str, FieldSpec]]:
        length = self.scaling.length_m
        coords = {"x_m": self.grid.centers(0) * length, "y_m": self.grid.centers(1) * length}
        dims = ("x_m", "y_m")
        walls = np.logical_or.reduce([self.masks[k] for k in WALLS])
        return coords, {
            **self.model_fields(dims, "grains (shared order parameters)"),
            "walls": FieldSpec(walls.astype(float), dims, "1", "walls, floor and piston"),
        }

    @staticmethod
    def figure_frame(snapshot: Snapshot) -> Snapshot | None:
        """Σ η, c and the DEM state of every snapshot, for the movie (:func:`movie_frame`)."""
        return movie_frame(snapshot)

    def extra_vtk_writer(self) -> ExtraVtkWriter | None:
        """The DEM bodies and contact network of the last coupling (:mod:`.dem_series`); each
        coupling makes a new frame, so the writer holds this one."""
        return None if self.dem_frame is None else partial(write_dem_vtk_series, self.dem_frame)

    def snapshot_attrs(self) -> Mapping[str, Any]:
        """The base attributes and the DEM state of the last coupling as ``dem_*`` arrays
        (:meth:`DEMFrame.to_arrays`; bodies are the grains, then floor, left, right, piston)."""
        attrs = dict(super().snapshot_attrs())
        if self.dem_frame is not None:
            attrs["dem_grains"] = self.n_grains
            for key, value in self.dem_frame.to_arrays().items():
                if value.size:  # netCDF takes no empty attribute
                    attrs[f"dem_{key}"] = value
        return attrs

    # -- checkpoints --------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["packing.box"] = self.boxes.box.copy()
        state["packing.colour"] = self.boxes.colour.copy()
        state["packing.contact"] = dict(self.contact)
        state["packing.dem_status"] = self.dem_status
        if self.dem_frame is not None:
            for key, value in self.dem_frame.to_arrays().items():
                state[f"packing.dem.{key}"] = value.copy()
        if self.contact_pairs is not None:
            state["packing.contact_pairs"] = self.contact_pairs.copy()
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        key = "packing.coupling_time_s"
        if key not in state:
            # a checkpoint written before coupling_time_s was kept: the latest coupling was
            # at the scheduled time next_coupling - coupling_interval_s (after_step's fixed
            # schedule), earlier than the step that made it by less than one step
            interval = self.scaling.time_to_internal(self.s.coupling_interval_s)
            last = max(float(state["packing.next_coupling"]) - interval, 0.0)
            state = {**state, key: self.scaling.time_to_si(last)}
        super().load_state_dict(state)
        self.boxes.box = np.array(state["packing.box"], dtype=np.int64)
        self.boxes.colour = np.array(state["packing.colour"], dtype=np.int64)
        self.contact = {k: float(v) for k, v in state["packing.contact"].items()}
        self.dem_status = str(state["packing.dem_status"])
        prefix = "packing.dem."
        frame = {k.removeprefix(prefix): v for k, v in state.items() if k.startswith(prefix)}
        self.dem_frame = DEMFrame.from_arrays(frame) if frame else None
        pairs = state.get("packing.contact_pairs")
        self.contact_pairs = None if pairs is None else np.asarray(pairs, np.int64).reshape(-1, 2)
        self.masks = self.walls.masks(self.piston_y_m)
