"""The indenter test (paper §2): a loaded indenter dissolves the material under it.

Each step: the film band follows the front (κ_c is refactorised only when a column's band
moves by a cell), the solid activity is corrected per column to keep the front flat (front
control), and the well is reset to c_eq at the evacuation times. In ``target_saturation``
mode the evacuation period is steered after every reset so that the mean well saturation
over a period approaches the target: ``period ← period · clip(target / sat, 1/2, 2)``.

Measures (SI): the mean front height under the indenter from the solid volume,
``H = ∫_{r<d/2} η dV / A`` (smooth, unlike per-column crossings), the displacement
``H(0) - H(t)``, the film and well saturations ``sat = (c - c_eq)/((a_s - 1) c_eq)`` (film: the
fluid side, η < 1/2, of the band; well: volume mean, against the applied a_s) and their time
integrals, from which the steady-part means are exact.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.analysis.regime import regime
from pfdem.analysis.steady import steady_rate
from pfdem.config import Config
from pfdem.grid import Grid
from pfdem.io.run_folder import FieldSpec
from pfdem.phasefield.activity import solid_activity
from pfdem.phasefield.free_energy import equilibrium_profile
from pfdem.phasefield.front import front_positions
from pfdem.scenarios.base import Scenario
from pfdem.scenarios.common import build_model, phase_field_parameters, scaling_for
from pfdem.scenarios.indentation.config import IndentationSection
from pfdem.scenarios.indentation.kernels import (
    bands_and_activity,
    front_measures,
    lowest_front,
    reset_well,
    saturations,
)
from pfdem.scenarios.indentation.zones import (
    IndentationCells,
    activity_map,
    build_zones,
    diffusivity_map,
    film_start_rows,
)

log = logging.getLogger(__name__)

FILM_HYSTERESIS_CELLS = 1.0
"""Front offset from its band's centre [cells] past which the film bands are re-centred."""

STEPS_PER_EVACUATION = 1.0
"""Steps per evacuation period at least, for the schemes whose step is chosen for accuracy
(:meth:`Indentation.step_bound`)."""


class Indentation(Scenario):
    name = "indentation"
    section = IndentationSection

    @staticmethod
    def cells_of(s: IndentationSection) -> IndentationCells:
        """The zone sizes in whole cells."""
        return IndentationCells(
            radius=s.cells(s.indenter_diameter_m / 2),
            tube=s.cells(s.tube_width_m),
            film=s.cells(s.film_width_m),
            well=s.cells(s.well_depth_m),
            material=s.cells(s.material_thickness_m),
            indenter_height=s.cells(s.indenter_height_m),
        )

    @classmethod
    def grid_cells(cls, config: Config) -> int:
        shape = cls.cells_of(config.scenario).shape  # type: ignore[arg-type]
        return shape[0] * shape[1]

    @classmethod
    def largest_solid_activity(cls, config: Config) -> tuple[float, str]:
        s: IndentationSection = config.scenario  # type: ignore[assignment]
        chem = config.chemistry
        a_s = float(
            solid_activity(
                s.pressure_pa,
                chem.molar_volume_m3_per_mol,
                chem.temperature_k,
                chem.gas_constant_j_per_mol_k,
            )
        )
        return a_s, (
            f"indentation.pressure_pa = {s.pressure_pa!r} (in the film; the front control "
            "raises it locally where the front lags)"
        )

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        s: IndentationSection = config.scenario  # type: ignore[assignment]
        self.s = s
        dx = s.cell_size_m
        self.cells = self.cells_of(s)
        geometry = "axisymmetric" if s.geometry == "axisymmetric" else "cartesian"
        self.grid = Grid(self.cells.shape, 1.0, geometry)  # type: ignore[arg-type]
        self.scaling = scaling_for(config, dx)
        chem = config.chemistry
        self.applied_activity = float(
            solid_activity(
                s.pressure_pa,
                chem.molar_volume_m3_per_mol,
                chem.temperature_k,
                chem.gas_constant_j_per_mol_k,
            )
        )
        self.film_diffusivity_m2_per_s = s.diffusivity_times_width_m3_per_s / s.film_width_m
        self.control_per_cell = s.front_control_per_m * dx
        params = phase_field_parameters(config, dx)
        z = self.grid.centers(1) - self.cells.material
        profile = equilibrium_profile(z, params.kappa, params.barrier_height)
        eta = np.broadcast_to(profile[None, None, :], (1, *self.grid.shape)).copy()
        front = front_positions(eta[0], axis=1)
        zones = build_zones(self.cells, film_start_rows(self.cells, front))
        a_s = activity_map(self.cells, zones, self.applied_activity, front, self.control_per_cell)
        c_eq = chem.c_eq_mol_per_m3
        c = np.where(zones.film, c_eq * a_s, c_eq)
        self.model = build_model(
            config,
            self.grid,
            self.scaling,
            eta,
            c,
            diffusivity_map(zones, self.film_diffusivity_m2_per_s, s.pore_diffusivity_factor),
            solid_activity=a_s,
        )
        self.zones = zones
        self.front = front
        self._area_under = float(self.grid.cell_volumes[: self.cells.radius, 0].sum())
        self.initial_height = self.front_height()
        # evacuation and saturation bookkeeping (internal time, SI integrals)
        self.evacuation_period = self.scaling.time_to_internal(s.evacuation_period_s)
        self.next_evacuation = self.evacuation_period
        self.last_evacuation = 0.0
        self.removed = 0.0
        self.evacuations = 0
        self.sat_well_integral = 0.0
        self.sat_film_integral = 0.0
        self.sat_well_at_last_evacuation = 0.0
        self.sat_well_now = self.well_saturation()
        self.sat_film_now = self.film_saturation()
        self.period_at_floor = False
        self._step_s = 0.0  # length of the step in progress [s], set by before_step

    # -- geometry updates -------------------------------------------------------------------
    def _update_maps(self) -> None:
        self.front = front_positions(self.model.eta[0], axis=1)
        start, changed, activity = bands_and_activity(
            self.front,
            self.zones.film_start,
            self.grid.shape,
            self.cells.film,
            self.cells.well_start,
            FILM_HYSTERESIS_CELLS,
            self.applied_activity,
            self.control_per_cell,
        )
        if changed:
            self.zones = build_zones(self.cells, start)
            self.model.set_diffusivity(
                self.scaling.diffusivity_to_internal(
                    diffusivity_map(
                        self.zones, self.film_diffusivity_m2_per_s, self.s.pore_diffusivity_factor
                    )
                )
            )
        self.model.set_solid_activity(activity)

    def _evacuate(self) -> None:
        model = self.model
        # the well is the top rows (zones.well), reset in place, its cells in the mask's order
        if not (model.c.flags.c_contiguous and model.c.dtype == np.float64):
            model.c = np.array(model.c, dtype=float, order="C")
        self.removed += float(reset_well(model.c, self.grid.cell_volumes, self.cells.well_start))
        elapsed = model.time - self.last_evacuation
        if self.s.evacuation_mode == "target_saturation" and elapsed > 0:
            mean_sat = (self.sat_well_integral - self.sat_well_at_last_evacuation) / (
                self.scaling.time_to_si(elapsed)
            )
            if mean_sat > 0:  # the period scaled by the ratio, clipped to [1/2, 2]
                factor = min(max(self.s.target_well_saturation / mean_sat, 0.5), 2.0)
                self.evacuation_period *= factor
        self.sat_well_at_last_evacuation = self.sat_well_integral
        self.last_evacuation = model.time
        self.evacuations += 1

    def before_step(self, dt: float) -> None:
        self._step_s = self.scaling.time_to_si(dt)
        self._update_maps()
        if self.model.time >= self.next_evacuation * (1 - 1e-12):
            self._evacuate()
            self.period_at_floor = self.evacuation_period <= dt
            self.next_evacuation = self.model.time + max(self.evacuation_period, dt)

    def after_step(self) -> None:
        self.sat_well_now, self.sat_film_now = saturations(
            self.model.c,
            self.model.eta[0],
            self.model.solid_activity,
            self.grid.cell_volumes,
            self.cells.radius,
            self.cells.film,
            self.cells.well_start,
            self.zones.film_start,
            self.applied_activity,
        )
        self.sat_well_integral += self.sat_well_now * self._step_s
        self.sat_film_integral += self.sat_film_now * self._step_s

    def step_bound(self) -> float:
        """The evacuation period, divided by :data:`STEPS_PER_EVACUATION`.

        The well is reset at most once per step and, in ``target_saturation`` mode, the period
        is steered at each reset from the mean well saturation since the last one: a step
        longer than the period skips resets and the steering loses the target (the rate of
        the main job with ``semi_implicit`` and no bound, one step ≈ 3 periods: −37 %). The
        phase field's own accuracy is ``numerics.max_eta_change`` (front advance per step).
        """
        return self.evacuation_period / STEPS_PER_EVACUATION

    def should_stop(self) -> str | None:
        lowest = lowest_front(self.front, self.cells.radius)
        if lowest < self.cells.film / 2 + self.config.phase_field.interface_width_cells:
            return "the front reached the bottom of the material"
        return None

    # -- measures ---------------------------------------------------------------------------
    def front_height(self) -> float:
        """Mean solid height under the indenter, ∫_{r<d/2} η dV / A (internal length)."""
        return self._front_measures()[0]

    def _front_measures(self) -> tuple[float, float, float]:
        """(front height, mean and spread of the crossings under the indenter), internal
        length; one compiled call (:func:`~pfdem.scenarios.indentation.kernels.
        front_measures`: the first ``radius`` rows of the arrays are the columns under the
        indenter, the entries a boolean mask would select, in the same order)."""
        radius = self.cells.radius
        solid, mean, spread = front_measures(
            self.model.eta[0], self.grid.cell_volumes, self.front, radius
        )
        return solid / self._area_under, mean, spread

    def well_saturation(self) -> float:
        c = self.model.c[self.zones.well]
        v = self.grid.cell_volumes[self.zones.well]
        return float(np.sum((c - 1.0) * v) / np.sum(v)) / (self.applied_activity - 1.0)

    def film_saturation(self) -> float:
        # cells where front control floored a_s at 1 carry no drive: sat is undefined there
        fluid = self.zones.film & (self.model.eta[0] < 0.5) & (self.model.solid_activity > 1.0)
        if not fluid.any():
            return float("nan")
        a_s = self.model.solid_activity[fluid]
        sat = (self.model.c[fluid] - 1.0) / (a_s - 1.0)
        v = self.grid.cell_volumes[fluid]
        return float(np.sum(sat * v) / np.sum(v))

    def mass_sources(self) -> float:
        return self.removed

    def measure(self) -> dict[str, float]:
        length = self.scaling.length_m
        height, crossing_mean, roughness = self._front_measures()
        return {
            "time_s": self.time_s,
            "displacement_m": (self.initial_height - height) * length,
            "front_height_m": height * length,
            "front_crossing_mean_m": crossing_mean * length,
            "front_roughness_m": roughness * length,
            "sat_film": self.sat_film_now,
            "sat_well": self.sat_well_now,
            "sat_film_integral_s": self.sat_film_integral,
            "sat_well_integral_s": self.sat_well_integral,
            "evacuation_period_s": self.scaling.time_to_si(self.evacuation_period),
            "evacuations": float(self.evacuations),
        }

    def summary(self, series: list[dict[str, float]]) -> dict[str, Any]:
        t = np.array([r["time_s"] for r in series])
        y = np.array([r["displacement_m"] for r in series])
        needed = 2 * self.s.rate_windows + 2
        if t.size < needed:
            raise ValueError(
                f"indentation: only {t.size} series rows (the run stopped at t = {t[-1]:.4g} s: "
                f"{self.should_stop() or 'end time'}); the steady-rate detection needs "
                f">= {needed}: lower output.series_interval_s or thicken the material"
            )
        fit = steady_rate(t, y, n_windows=self.s.rate_windows, tolerance=self.s.rate_tolerance)
        k0 = int(np.searchsorted(t, fit.steady_from))
        span = t[-1] - t[k0]
        sat_film = (series[-1]["sat_film_integral_s"] - series[k0]["sat_film_integral_s"]) / span
        sat_well = (series[-1]["sat_well_integral_s"] - series[k0]["sat_well_integral_s"]) / span
        s = self.s
        return {
            "rate_m_per_s": fit.rate,
            "rate_uncertainty_m_per_s": fit.uncertainty,
            "rate_steady_detected": fit.detected,
            "rate_steady_from_s": fit.steady_from,
            "rate_window_rates_m_per_s": list(fit.window_rates),
            "rate_method": fit.method,
            "sat_film_mean": sat_film,
            "sat_well_mean": sat_well,
            "regime": regime(sat_film),
            "well_saturation_target": (
                s.target_well_saturation if s.evacuation_mode == "target_saturation" else None
            ),
            "well_saturation_target_unreachable": self.period_at_floor
            and sat_well > s.target_well_saturation * 1.1,
            "final_evacuation_period_s": self.scaling.time_to_si(self.evacuation_period),
            "solid_activity": self.applied_activity,
            "film_diffusivity_m2_per_s": self.film_diffusivity_m2_per_s,
            "pressure_pa": s.pressure_pa,
            "indenter_diameter_m": s.indenter_diameter_m,
            "grid_cells": list(self.grid.shape),
            "final_front_roughness_m": series[-1]["front_roughness_m"],
            "total_displacement_m": float(y[-1]),
        }

    def snapshot(self) -> tuple[dict[str, NDArray[np.float64]], dict[str, FieldSpec]]:
        length = self.scaling.length_m
        horizontal = "r_m" if self.grid.geometry == "axisymmetric" else "x_m"
        coords = {horizontal: self.grid.centers(0) * length, "z_m": self.grid.centers(1) * length}
        dims = (horizontal, "z_m")
        zone_code = np.zeros(self.grid.shape)
        for code, mask in enumerate(
            (
                self.zones.material,
                self.zones.film,
                self.zones.indenter,
                self.zones.tube,
                self.zones.well,
            )
        ):
            zone_code[mask] = code
        fields = {
            **self.model_fields(dims, "material"),
            "zone": FieldSpec(
                zone_code, dims, "1", "0 material, 1 film, 2 indenter, 3 tube, 4 well"
            ),
        }
        return coords, fields

    def snapshot_attrs(self) -> dict[str, Any]:
        return {
            **super().snapshot_attrs(),
            "c_eq_mol_per_m3": self.config.chemistry.c_eq_mol_per_m3,
            "solid_activity_applied": self.applied_activity,
        }

    # -- checkpoints ------------------------------------------------------------------------
    checkpoint_scalars = (
        "evacuation_period",
        "next_evacuation",
        "last_evacuation",
        "removed",
        "evacuations",
        "sat_well_integral",
        "sat_film_integral",
        "sat_well_at_last_evacuation",
        "sat_well_now",
        "sat_film_now",
        "period_at_floor",
        "initial_height",
    )

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["indentation.film_start"] = self.zones.film_start
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        super().load_state_dict(state)
        self.zones = build_zones(self.cells, np.asarray(state["indentation.film_start"]))
        self.front = front_positions(self.model.eta[0], axis=1)
