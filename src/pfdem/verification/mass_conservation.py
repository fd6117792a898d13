"""Case ``mass_conservation``: ∫(c + β Σ η) in a closed box with dissolution and precipitation.

Equations (internal units, L = h = 1, zero flux on every wall):

    ∂η/∂t = κ∇²η - 2h η(1-η)(1-2η) - e_d 6η(1-η),   e_d = k (a_s - c),
    ∂c/∂t = -β ∂η/∂t + ∇·(κ_c ∇c),

k = k_diss where c < a_s, else k_prec. Exact invariant: ``M = ∫(c + β η) dV`` is constant.
:class:`~pfdem.phasefield.model.PhaseFieldModel` steps η explicitly and c implicitly with the
η increment as source, so M is conserved to the linear solver's round-off whatever the step.

Set-up (n × n cells, spacing 1): a solid slab η = 1 below y = 0.4 n (a relaxed 6-cell
interface; flat, so that no curvature flow competes with the tilt) under a pore. The left half
of the surface (x < n/2; in the axisymmetric grid the disc r < n/2 under an indenter) is a
contact film, a band of ±6 cells about the surface with a_s = 2 and c = 1 (dissolution,
e_d = k_diss > 0); the pore above has a_s = 1 and c = 1.5 (supersaturated, so the free right
half of the surface precipitates, e_d = -k_prec/2 < 0). κ_c = 0 in the solid, 0.5 in the film
and 50 in the pore (100 × contrast); k_diss = 0.1, k_prec = 0.05, β = 2 (the invariant holds
for any β; with the physical 62.27 a supersaturation of 0.5 precipitates only 0.5/62 ≈ 0.008
cell per cell of pore height, too little to exercise the precipitation branch).
1000 steps of the model's own (suggested) step. Quick mode: 32² Cartesian cells, both
solvers, every Allen-Cahn scheme (explicit, semi-implicit, imex_rk2); full mode: 64² cells,
Cartesian and axisymmetric, both solvers, every scheme.

Thresholds (issue 2): relative drift ``max_t |M(t) - M(0)| / |M(0)| < 1e-10`` for every
solver ("lu", "amg"), scheme and geometry; and both processes happened: the dissolved and
precipitated solid ``∫ max(∓Δη, 0) dV`` each exceed 1e-3 of the initial solid ``∫ η dV``.
"""

from __future__ import annotations

import numpy as np

from pfdem.diffusion import DiffusionSolver, make_diffusion_solver
from pfdem.grid import Geometry, Grid
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient
from pfdem.phasefield.model import ALLEN_CAHN_SCHEMES, PhaseFieldModel, PhaseFieldParameters
from pfdem.verification.convergence import CaseResult

DRIFT_THRESHOLD = 1e-10
"""Relative drift of ∫(c + β Σ η) allowed over the run (issue 2)."""

ACTIVITY_THRESHOLD = 1e-3
"""Dissolved and precipitated solid, each as a fraction of the initial solid, must exceed this."""

STEPS = 1000
INTERFACE_CELLS = 6.0
FILM_DIFFUSIVITY = 0.5
PORE_TO_FILM = 100.0
K_DISS, K_PREC = 0.1, 0.05
BETA = 2.0
CONTACT_ACTIVITY = 2.0
PORE_CONCENTRATION = 1.5


def build_model(
    geometry: Geometry, cells: int, solver_name: str, scheme: str = "explicit"
) -> PhaseFieldModel:
    """The slab / film / pore set-up of the module docstring on a ``cells²`` grid."""
    grid = Grid((cells, cells), geometry=geometry)
    kappa = gradient_coefficient(1.0, INTERFACE_CELLS)
    x = grid.centers(0)[:, None]
    y = grid.centers(1)[None, :]
    surface = float(round(0.4 * cells))
    eta = np.broadcast_to(equilibrium_profile(y - surface, kappa, 1.0), grid.shape).copy()
    film = (np.abs(y - surface) < INTERFACE_CELLS) & (x < 0.5 * cells)
    solid_activity = np.where(film, CONTACT_ACTIVITY, 1.0)
    solid = (eta > 0.5) & ~film
    c = np.where(film | solid, 1.0, PORE_CONCENTRATION)
    diffusivity = np.where(
        film, FILM_DIFFUSIVITY, np.where(solid, 0.0, PORE_TO_FILM * FILM_DIFFUSIVITY)
    )
    params = PhaseFieldParameters(
        barrier_height=1.0, kappa=kappa, k_diss=K_DISS, k_prec=K_PREC, beta=BETA
    )
    return PhaseFieldModel(
        grid,
        params,
        eta[None],
        c,
        make_diffusion_solver(solver_name, grid),
        diffusivity,
        solid_activity=solid_activity,
        allen_cahn_scheme=scheme,
    )


def mass_drift(
    geometry: Geometry, cells: int, solver_name: str, scheme: str = "explicit"
) -> dict[str, float]:
    """Run :data:`STEPS` steps; relative drift and the dissolved / precipitated fractions."""
    model = build_model(geometry, cells, solver_name, scheme)
    grid = model.grid
    initial_mass = model.conserved_mass()
    initial_eta = model.eta[0].copy()
    initial_tilt = model.tilt()
    drift = 0.0
    for _ in range(STEPS):
        model.step(model.suggest_dt())
        drift = max(drift, abs(model.conserved_mass() - initial_mass) / abs(initial_mass))
    change = model.eta[0] - initial_eta
    solid = grid.integrate(initial_eta)
    return {
        "relative_drift": drift,
        "dissolved_fraction": grid.integrate(np.maximum(-change, 0.0)) / solid,
        "precipitated_fraction": grid.integrate(np.maximum(change, 0.0)) / solid,
        "tilt_min": float(np.min(initial_tilt)),
        "tilt_max": float(np.max(initial_tilt)),
        "time": model.time,
    }


def case_mass_conservation(quick: bool) -> CaseResult:
    """Closed box, dissolution + precipitation: relative drift of ∫(c + βη) < 1e-10 in 1000 steps.

    Parameters
    ----------
    quick : 32² Cartesian cells if True, else 64² Cartesian and axisymmetric; 1000 steps

    Returns
    -------
    record : ``error`` (worst relative drift), ``threshold`` 1e-10, ``runs`` keyed
        ``"geometry/solver/scheme"`` with the drift and the dissolved / precipitated fractions
    """
    cells = 32 if quick else 64
    geometries: tuple[Geometry, ...] = ("cartesian",) if quick else ("cartesian", "axisymmetric")
    runs: dict[str, dict[str, float]] = {}
    for geometry in geometries:
        for solver_name in DiffusionSolver.registry:
            for scheme in ALLEN_CAHN_SCHEMES:
                runs[f"{geometry}/{solver_name}/{scheme}"] = mass_drift(
                    geometry, cells, solver_name, scheme
                )
    error = max(run["relative_drift"] for run in runs.values())
    dissolution = all(run["dissolved_fraction"] > ACTIVITY_THRESHOLD for run in runs.values())
    precipitation = all(run["precipitated_fraction"] > ACTIVITY_THRESHOLD for run in runs.values())
    return {
        "error": error,
        "threshold": DRIFT_THRESHOLD,
        "passed": bool(error < DRIFT_THRESHOLD and dissolution and precipitation),
        "metric": "max relative drift of int(c + beta eta) over 1000 steps (worst run)",
        "dissolution": bool(dissolution),
        "precipitation": bool(precipitation),
        "activity_threshold": ACTIVITY_THRESHOLD,
        "steps": STEPS,
        "cells": cells,
        "runs": runs,
    }
