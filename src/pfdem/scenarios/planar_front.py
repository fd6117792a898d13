"""Planar front: a flat interface moving under a constant tilt (the cheapest scenario).

A strip of ``length_cells × width_cells`` cells, solid (η = 1) for x below the front, which
starts at ``initial_front_fraction`` of the length with the relaxed tanh profile. The tilt
e_d is prescribed (not coupled to the solute); its sharp-interface speed is
v = 3 L e √(2κ/h) (REFERENCE §4), which the run's measured speed is compared with.
Speeds are reported as the rate of solid loss: positive when the front retreats (e > 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from pfdem.config import Config, Section, param, require
from pfdem.grid import Grid
from pfdem.io.run_folder import FieldSpec
from pfdem.phasefield.free_energy import equilibrium_profile, front_speed
from pfdem.phasefield.front import front_positions
from pfdem.scenarios.base import Scenario
from pfdem.scenarios.common import build_model, phase_field_parameters, scaling_for


@dataclass(frozen=True)
class PlanarFrontSection(Section):
    """Geometry and drive of the planar-front scenario."""

    section_name: ClassVar[str] = "planar_front"
    cell_size_m: float = param(1e-6, doc="cell size dx [m]", gt=0.0)
    length_cells: int = param(96, doc="cells along the front's motion", ge=8)
    width_cells: int = param(2, doc="cells across (the front is flat)", ge=1)
    tilt: float = param(
        0.1,
        doc="prescribed tilt e_d (>0 dissolves); beyond |e| = 2h/3 the run warns (pulled front)",
        gt=-10.0,
        lt=10.0,
    )
    initial_front_fraction: float = param(
        0.75, doc="initial front position as a fraction of the length", gt=0.0, lt=1.0
    )
    solute_diffusivity_m2_per_s: float = param(
        0.0, doc="uniform solute diffusivity [m^2/s] (the solute does not act back here)", ge=0.0
    )
    measure_after_fraction: float = param(
        0.3,
        doc="fraction of the run discarded as transient before fitting the speed",
        ge=0.0,
        lt=0.9,
    )

    def validate_with(self, config: Config) -> None:
        w = config.phase_field.interface_width_cells
        margin = min(self.initial_front_fraction, 1 - self.initial_front_fraction)
        require(
            margin * self.length_cells >= 2 * w,
            f"planar_front: the front must start at least 2 interface widths ({2 * w:g} cells) "
            f"from the ends; got {margin * self.length_cells:g} cells "
            "(raise length_cells or move initial_front_fraction)",
        )


class PlanarFront(Scenario):
    name = "planar_front"
    section = PlanarFrontSection

    @classmethod
    def grid_cells(cls, config: Config) -> int:
        s: PlanarFrontSection = config.scenario  # type: ignore[assignment]
        return s.length_cells * s.width_cells

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        s: PlanarFrontSection = config.scenario  # type: ignore[assignment]
        self.scaling = scaling_for(config, s.cell_size_m)
        self.grid = Grid((s.length_cells, s.width_cells), 1.0, "cartesian")
        params = phase_field_parameters(config, s.cell_size_m)
        x = self.grid.centers(0) - s.initial_front_fraction * s.length_cells
        profile = equilibrium_profile(x, params.kappa, params.barrier_height)
        eta = np.broadcast_to(profile[None, :, None], (1, *self.grid.shape)).copy()
        c = np.full(self.grid.shape, config.chemistry.c_eq_mol_per_m3)
        self.model = build_model(
            config,
            self.grid,
            self.scaling,
            eta,
            c,
            np.full(self.grid.shape, s.solute_diffusivity_m2_per_s),
            prescribed_tilt=np.full(self.grid.shape, s.tilt),
        )
        self.theory_internal = front_speed(s.tilt, 1.0, params.kappa, params.barrier_height)

    def front_position_m(self) -> float:
        positions = front_positions(self.model.eta[0], axis=0)
        return self.scaling.length_to_si(float(np.nanmean(positions)))

    def should_stop(self) -> str | None:
        position = self.front_position_m() / self.scaling.length_m
        w = self.config.phase_field.interface_width_cells
        if not w <= position <= self.grid.shape[0] - w:
            return "front reached the end of the strip"
        return None

    def measure(self) -> dict[str, float]:
        return {
            "time_s": self.time_s,
            "front_position_m": self.front_position_m(),
            "solid_fraction": float(self.model.eta[0].mean()),
        }

    def summary(self, series: list[dict[str, float]]) -> dict[str, Any]:
        s: PlanarFrontSection = self.config.scenario  # type: ignore[assignment]
        t = np.array([row["time_s"] for row in series])
        x = np.array([row["front_position_m"] for row in series])
        keep = t >= s.measure_after_fraction * t[-1]
        if keep.sum() < 3:
            raise RuntimeError("planar_front: fewer than 3 series rows to fit the front speed")
        slope, _ = np.polyfit(t[keep], x[keep], 1)
        speed = -float(slope)
        theory = self.scaling.velocity_to_si(self.theory_internal)
        return {
            "front_speed_m_per_s": speed,
            "front_speed_theory_m_per_s": theory,
            "front_speed_relative_error": (speed - theory) / theory if theory else float("nan"),
            "final_front_position_m": float(x[-1]),
        }

    def snapshot(self) -> tuple[dict[str, NDArray[np.float64]], dict[str, FieldSpec]]:
        h = self.scaling.length_m
        coords = {"x_m": self.grid.centers(0) * h, "y_m": self.grid.centers(1) * h}
        fields = {
            "eta": FieldSpec(self.model.eta, ("phase", "x_m", "y_m"), "1", "phase field"),
            "c": FieldSpec(
                self.scaling.concentration_to_si(self.model.c),
                ("x_m", "y_m"),
                "mol/m^3",
                "solute concentration",
            ),
        }
        return coords, fields


SCENARIO = PlanarFront
