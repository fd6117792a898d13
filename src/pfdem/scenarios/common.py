"""Pieces every phase-field scenario shares: SI config → internal parameters and solver."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pfdem.config import Config
from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.phasefield.free_energy import gradient_coefficient
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters
from pfdem.phasefield.tilt import largest_coupled_tilt
from pfdem.units import Scaling


def scaling_for(config: Config, cell_size_m: float) -> Scaling:
    """Internal units of a run: length dx, time 1/L, concentration c_eq (pfdem.units)."""
    return Scaling.from_physics(
        cell_size_m, config.phase_field.mobility_per_s, config.chemistry.c_eq_mol_per_m3
    )


def kinetic_factor(config: Config, cell_size_m: float) -> float:
    """Mesh rescaling m^ref/m of the tilt (paper appendix); 1 when no reference is set."""
    reference = config.chemistry.kinetics_reference_cell_m
    return 1.0 if reference is None else reference / cell_size_m


def coupled_tilt_bound(
    config: Config, cell_size_m: float | None, solid_activity_max: float, source: str
) -> tuple[float, str]:
    """Bound of |e_d| under a_s <= ``solid_activity_max`` with the k the model uses (mesh-
    rescaled, :func:`kinetic_factor`; none without a cell size), and the keys and values
    that set it, ``source`` naming where a_s,max comes from
    (:func:`~pfdem.phasefield.tilt.largest_coupled_tilt`)."""
    chem = config.chemistry
    factor = 1.0 if cell_size_m is None else kinetic_factor(config, float(cell_size_m))
    estimate = largest_coupled_tilt(chem.k_diss * factor, chem.k_prec * factor, solid_activity_max)
    rescale = (
        ""
        if factor == 1.0
        else f" (both used x chemistry.kinetics_reference_cell_m / "
        f"{config.scenario.section_name}.cell_size_m = {factor:.4g})"
    )
    keys = (
        f"max(k_diss a_s,max, k_prec (a_s,max - 1)) with chemistry.k_diss = {chem.k_diss!r}, "
        f"k_prec = {chem.k_prec!r}{rescale}, a_s,max = {solid_activity_max:.4g} from {source}"
    )
    return estimate, keys


def phase_field_parameters(config: Config, cell_size_m: float) -> PhaseFieldParameters:
    """Internal constants: κ = h w² / 9.86 (w in cells), β = 1/(V_m c_eq), k rescaled."""
    pf, chem = config.phase_field, config.chemistry
    factor = kinetic_factor(config, cell_size_m)
    return PhaseFieldParameters(
        barrier_height=pf.barrier_height,
        kappa=gradient_coefficient(pf.barrier_height, pf.interface_width_cells),
        k_diss=chem.k_diss * factor,
        k_prec=chem.k_prec * factor,
        beta=1.0 / (chem.molar_volume_m3_per_mol * chem.c_eq_mol_per_m3),
    )


def build_model(
    config: Config,
    grid: Grid,
    scaling: Scaling,
    eta: NDArray[np.float64],
    c_mol_per_m3: NDArray[np.float64],
    diffusivity_m2_per_s: NDArray[np.float64],
    solid_activity: NDArray[np.float64] | None = None,
    prescribed_tilt: NDArray[np.float64] | None = None,
    face_mean: str = "harmonic",
) -> PhaseFieldModel:
    """A :class:`PhaseFieldModel` from SI fields and the config's numerics.

    ``face_mean`` is the face-averaging rule of the solute matrix (``"harmonic"`` or
    ``"arithmetic"``, :func:`pfdem.operators.diffusion_matrix`).
    """
    num = config.numerics
    solver = make_diffusion_solver(
        num.diffusion_solver, grid, num.diffusion_theta, num.amg_tolerance, face_mean
    )
    dt_max = None if num.dt_max_s is None else scaling.time_to_internal(num.dt_max_s)
    return PhaseFieldModel(
        grid,
        phase_field_parameters(config, scaling.length_m),
        eta,
        scaling.concentration_to_internal(c_mol_per_m3),
        solver,
        scaling.diffusivity_to_internal(diffusivity_m2_per_s),
        solid_activity=solid_activity,
        prescribed_tilt=prescribed_tilt,
        stability_safety=num.stability_safety,
        max_eta_change=num.max_eta_change,
        dt_max=dt_max,
        allen_cahn_scheme=num.allen_cahn_scheme,
    )
