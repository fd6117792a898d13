"""Checks before the first step: is the run possible on this machine and numerically sane?

:func:`check_config` runs before anything is allocated (memory estimate, a_s bound, coupling
interval, largest tilt against the travelling-wave range); :func:`check_steps` runs once the
scenario is built (it needs the stability limit of the step). A refusal is a
:class:`ConfigError` (CLI exit 2) stating the estimate and what to change; a doubtful but
possible run gets a warning, also returned so that meta.json can keep it.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np

from pfdem.config import Config, ConfigError
from pfdem.phasefield.tilt import tilt_warning
from pfdem.scenarios import scenario_class
from pfdem.scenarios.base import Scenario
from pfdem.scenarios.common import coupled_tilt_bound

log = logging.getLogger(__name__)

BYTES_PER_CELL = {"lu": 1000, "amg": 500}
"""Peak memory per grid cell for one phase field, by solute solver [bytes].

Measured (peak RSS above the interpreter's, build plus three steps) on the indentation
scenario at 1.8e5-7.3e5 cells: 1060-960 B/cell with ``lu`` (SuperLU fill-in dominates) and
450 B/cell with ``amg``; rounded up.
"""
BYTES_PER_EXTRA_PHASE = 100
"""Each further phase field: η, its rate and its snapshot copy [bytes per cell]."""

A_S_MAX = 1e3
"""Largest solid activity a_s = exp(P V_m / (R T)) accepted (P ≈ 1.6 GPa at 623 K with
V_m = 2.2e-5 m³/mol). Beyond it the loaded solubility c_eq a_s is far outside anything the
kinetics are calibrated for, and exp overflows (inf) for P V_m / (R T) > 709."""


def available_memory_bytes() -> int | None:
    """Memory the OS can give a new process now (``MemAvailable``), None if unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def memory_estimate_bytes(config: Config, cells: int, n_phases: int = 1) -> int:
    """Peak memory of a run on ``cells`` grid cells (see :data:`BYTES_PER_CELL`)."""
    per_cell = BYTES_PER_CELL[config.numerics.diffusion_solver]
    return cells * (per_cell + BYTES_PER_EXTRA_PHASE * max(n_phases - 1, 0))


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def check_memory(config: Config, available: int | None = None) -> None:
    """Refuse a grid whose estimated memory exceeds what the machine has available."""
    scenario = scenario_class(config.run.scenario)
    cells = scenario.grid_cells(config)
    if cells is None:
        return
    available = available_memory_bytes() if available is None else available
    estimate = memory_estimate_bytes(config, cells)
    if available is not None and estimate > available:
        name = config.scenario.section_name
        raise ConfigError(
            f"{name}: the grid has {cells:.4g} cells and would need about {_gib(estimate)} "
            f"(~{BYTES_PER_CELL[config.numerics.diffusion_solver]} B/cell with "
            f"numerics.diffusion_solver = {config.numerics.diffusion_solver!r}), more than the "
            f"{_gib(available)} available on this machine; coarsen {name}.cell_size_m, shrink "
            "the domain, or use numerics.diffusion_solver = 'amg'"
        )


def activity_exponent(config: Config, pressure_pa: float) -> float:
    """P V_m / (R T) of a_s = exp(P V_m / (R T))."""
    chem = config.chemistry
    return (
        pressure_pa
        * chem.molar_volume_m3_per_mol
        / (chem.gas_constant_j_per_mol_k * chem.temperature_k)
    )


A_S_MIN_EXCESS = 1e-6
"""Smallest a_s - 1 accepted under an applied pressure: the film saturation
(c - c_eq) / ((a_s - 1) c_eq) divides by it."""


def _chemistry_values(config: Config) -> str:
    chem = config.chemistry
    return (
        f"chemistry.molar_volume_m3_per_mol = {chem.molar_volume_m3_per_mol!r}, "
        f"temperature_k = {chem.temperature_k!r}, gas_constant_j_per_mol_k = "
        f"{chem.gas_constant_j_per_mol_k!r}"
    )


def check_activity(config: Config) -> None:
    """Refuse an applied pressure whose a_s overflows or exceeds :data:`A_S_MAX`, or is so
    close to 1 that the loaded solubility does not differ from c_eq."""
    pressure = getattr(config.scenario, "pressure_pa", None)
    if pressure is None:
        return
    exponent = activity_exponent(config, float(pressure))
    if exponent < A_S_MIN_EXCESS:
        key = f"{config.scenario.section_name}.pressure_pa"
        raise ConfigError(
            f"{key} = {pressure!r}: a_s - 1 = exp(P V_m/(R T)) - 1 = {math.expm1(exponent):.3g};"
            f" allowed >= {A_S_MIN_EXCESS:g} (the film saturation (c - c_eq)/((a_s - 1) c_eq) "
            f"divides by it), i.e. {key} >= "
            f"{A_S_MIN_EXCESS / activity_exponent(config, 1.0):.4g} Pa with "
            f"{_chemistry_values(config)}"
        )
    if exponent > math.log(A_S_MAX):
        shown = "overflows (inf)" if exponent > 709 else f"= {math.exp(exponent):.3g}"
        key = f"{config.scenario.section_name}.pressure_pa"
        limit = math.log(A_S_MAX) / activity_exponent(config, 1.0)
        raise ConfigError(
            f"{key} = {pressure!r}: the solid activity a_s = exp(P V_m/(R T)) = "
            f"exp({exponent:.4g}) {shown}; allowed a_s <= {A_S_MAX:g}, i.e. {key} <= "
            f"{limit:.4g} Pa with {_chemistry_values(config)} (is the pressure in Pa?)"
        )


def check_coupling_interval(config: Config) -> None:
    """Refuse a coupling interval longer than the run (the DEM would only act at t = 0)."""
    interval = getattr(config.scenario, "coupling_interval_s", None)
    if interval is not None and interval > config.run.end_time_s:
        key = f"{config.scenario.section_name}.coupling_interval_s"
        raise ConfigError(
            f"{key} = {interval!r} s is longer than the run (run.end_time_s = "
            f"{config.run.end_time_s!r} s): the phase field and the DEM would be coupled only "
            f"at t = 0; allowed {key} <= run.end_time_s"
        )


def tilt_estimate(config: Config) -> tuple[float, str] | None:
    """Largest |e_d| the run may apply and the keys and values that set it; None if unknown.

    planar_front: its prescribed tilt. Coupled scenarios:
    :func:`~pfdem.phasefield.tilt.largest_coupled_tilt` of the mesh-rescaled k_diss, k_prec
    and the scenario's :meth:`~pfdem.scenarios.base.Scenario.largest_solid_activity`.
    """
    tilt = getattr(config.scenario, "tilt", None)
    if tilt is not None:
        return abs(float(tilt)), f"{config.scenario.section_name}.tilt = {tilt!r}"
    activity = scenario_class(config.run.scenario).largest_solid_activity(config)
    if activity is None:
        return None
    a_s, load = activity
    return coupled_tilt_bound(config, getattr(config.scenario, "cell_size_m", None), a_s, load)


def tilt_warnings(config: Config) -> list[str]:
    """A tilt beyond the travelling-wave range, |e_d| > (2/3) h, gets a warning.

    Up to h/3 the double well keeps both minima; up to 2h/3 the front is still the interface's
    travelling wave (speed 3 L e √(2κ/h), tanh profile of the set width) although the phase
    ahead is unstable; beyond, the front is pulled by that instability and the model's front
    kinetics no longer hold (:data:`~pfdem.phasefield.tilt.TRAVELLING_WAVE_LIMIT`).
    """
    found = tilt_estimate(config)
    if found is None:
        return []
    text = tilt_warning(found[0], found[1], config.phase_field.barrier_height)
    return [] if text is None else [text]


def check_config(config: Config) -> list[str]:
    """Every check that needs no allocation; returns warnings (already logged)."""
    check_activity(config)
    check_coupling_interval(config)
    check_memory(config)
    warnings = tilt_warnings(config)
    for text in warnings:
        log.warning(text)
    return warnings


DIFFUSION_NUMBER_MAX = 1e12
"""Largest κ_c' dt (internal units, per cell²) accepted: beyond it the identity in the
implicit solute matrix I + θ dt K is lost in round-off and the matrix is singular."""


def check_diffusion_number(config: Config, scenario: Scenario) -> None:
    """Refuse diffusivities so large against L Δx² that the solute solve is singular."""
    model = scenario.model
    kappa = float(np.max(model.diffusivity)) if model.diffusivity.size else 0.0
    number = kappa * model.dt_ref
    if not number <= DIFFUSION_NUMBER_MAX:
        name = config.scenario.section_name
        raise ConfigError(
            f"{name}: the largest solute diffusivity is {number:.3g} cells² per step in "
            f"internal units (κ_c dt / Δx²); allowed <= {DIFFUSION_NUMBER_MAX:g}, beyond which "
            "the implicit solute matrix is singular; check phase_field.mobility_per_s = "
            f"{config.phase_field.mobility_per_s!r}, {name}.cell_size_m and the diffusivities"
        )


def check_steps(config: Config, scenario: Scenario, done_steps: int = 0) -> None:
    """Refuse a run that needs more than ``run.max_steps`` steps to reach its end time (and,
    first, a hopeless diffusion number: :func:`check_diffusion_number`).

    The step never exceeds ``model.largest_dt`` (the explicit stability limit, or for
    ``imex_rk2`` the reaction limit, times ``numerics.stability_safety``, capped by
    ``numerics.dt_max_s``), so (end - t)/largest_dt is a lower bound on the steps left.
    """
    check_diffusion_number(config, scenario)
    model = scenario.model
    largest = model.largest_dt
    remaining = scenario.scaling.time_to_internal(config.run.end_time_s) - model.time
    needed = math.ceil(max(remaining, 0.0) / largest) if largest > 0 else math.inf
    allowed = config.run.max_steps - done_steps
    if needed > allowed:
        dt_s = scenario.scaling.time_to_si(largest)
        cap = config.numerics.dt_max_s
        limit = (
            "the explicit stability limit"
            if config.numerics.allen_cahn_scheme != "imex_rk2"
            else "the reaction limit 2 s/(2h)"
        )
        cause = (
            f"numerics.dt_max_s = {cap!r} s"
            if cap is not None and cap <= dt_s * (1 + 1e-9)
            else limit
        )
        raise ConfigError(
            f"run.end_time_s = {config.run.end_time_s!r} s needs at least {needed:.4g} steps "
            f"of at most {dt_s:.4g} s ({cause}), more than run.max_steps = "
            f"{config.run.max_steps} allows ({allowed} left); raise run.max_steps, shorten "
            "run.end_time_s, or coarsen the grid"
        )
