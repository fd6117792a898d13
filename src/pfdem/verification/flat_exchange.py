"""Cases ``flat_precipitation`` and ``flat_dissolution``: a flat grain surface in a closed box
of super- or undersaturated fluid gives its excess (deficit) up at the analytic rate, with no
solute stranded in cells that cannot diffuse (issue 8).

Set-up (internal units: cell 1, L = h = 1, c in c_eq; the grain-on-plate defaults): a strip of
``GRAIN_CELLS + FLUID_CELLS`` cells, the relaxed 6-cell interface at ``GRAIN_CELLS``, the grain
(η = 1) at low x; c = 1 + s (1 - η) with s = +0.3 (precipitation) or -0.3 (dissolution);
β = 1/(V_m c_eq) = 62.27; k_prec = k_diss = 0.2 (0.005/Δx at Δx = R/40); κ_c from the κ_c map
under test with the film value D_f = 1474.6 (3.2e-13 m²/s at Δx = 2.5 µm, L = 3/day) and the
pore 100 × D_f. The map is rebuilt (and stranded solute pushed out where the map does so) every
τ/10, as the coupling loop does; for the connected map "stranded" includes the cells of
κ_c < Δx²/(τ/10), as there (:func:`pfdem.coupling.diffusivity_map.exchange_floor`), and
those cells exchange through their nearest diffusive cell between remaps, as there
(:func:`pfdem.coupling.diffusivity_map.exchange_redirect`).

Exact rate (sharp interface, small excess so the fluid column H = N - ∫η stays put): the front
moves at v = 3 L δ k (c_i - 1) (:mod:`pfdem.verification.front_velocity`) and takes up β v of
solute per unit area, a Robin condition ``-D_p ∂c/∂x = k_s (c - 1)`` with k_s = 3 β δ k at the
front and no flux at the far wall. The excess decays with the slowest mode's rate λ = D_p μ²,
μ H tan(μ H) = k_s H / D_p; the analytic time is τ = 1/λ (≈ H/k_s + H²/(3 D_p)).

Thresholds (issue 8): at t = 5τ at most 1 % of the initial excess ∫(c - 1) remains, and at most
1 % of it sits in non-diffusive cells. The record also gives the fitted decay time and the same
numbers for the other maps (the legacy map fails: it is the defect these cases guard against).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from pfdem.coupling.diffusivity_map import (
    DIFFUSIVITY_MAPS,
    build_diffusivity_map,
    exchange_floor,
    install_map,
    stranded_excess,
)
from pfdem.grid import Grid
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient
from pfdem.phasefield.model import PhaseFieldModel
from pfdem.verification.convergence import CaseResult
from pfdem.verification.flat_interface import BARRIER_HEIGHT, Strip, advance, make_model

REMAINING_THRESHOLD = 0.01
"""Fraction of the initial excess left at 5 τ (issue 8: "removes ≥ 99 %")."""
STRANDED_THRESHOLD = 0.01
"""Fraction of the initial excess in non-diffusive cells (issue 8: "≤ 1 % stranded")."""
TIMES_TAU = 5.0

INTERFACE_CELLS = 6.0
GRAIN_CELLS = 30
FLUID_CELLS = 100
BETA = 1.0 / (2.2e-5 * 730.0)
K_RATE = 0.2
FILM_DIFFUSIVITY = 3.2e-13 / (2.5e-6) ** 2 / (3.0 / 86400.0)
PORE_FACTOR = 100.0
SATURATION_OFFSET = {"precipitation": 0.3, "dissolution": -0.3}
REMAPS_PER_TAU = 10


def analytic_time(
    fluid_cells: float, beta: float, thickness: float, k: float, pore: float
) -> float:
    """τ = 1/λ of the slowest mode: μ H tan(μ H) = k_s H / D_p, λ = D_p μ², k_s = 3 β δ k."""
    biot = 3.0 * beta * thickness * k * fluid_cells / pore
    root = brentq(lambda m: m * math.tan(m) - biot, 1e-12, 0.5 * math.pi - 1e-12)
    return fluid_cells**2 / (pore * root**2)


def nondiffusive_floor(name: str, interval: float) -> float:
    """κ_c under which a cell counts as non-diffusive for map ``name`` with remaps every
    ``interval``: Δx²/interval for maps with an effective floor (as the coupling loop), else 0."""
    if not DIFFUSIVITY_MAPS[name].effective_floor:
        return 0.0
    return min(exchange_floor(interval), FILM_DIFFUSIVITY)


def _remap(model: PhaseFieldModel, name: str, floor: float) -> NDArray[np.float64]:
    film = np.zeros(model.grid.shape, dtype=bool)
    kappa = build_diffusivity_map(
        name, model.eta, film, FILM_DIFFUSIVITY, PORE_FACTOR * FILM_DIFFUSIVITY
    )
    install_map(model, name, kappa, floor)
    return kappa


def exchange_run(regime: str, map_name: str) -> dict[str, Any]:
    """Run one regime with one map to 5 τ; remaining and stranded fractions, decay time."""
    grid = Grid((GRAIN_CELLS + FLUID_CELLS, 1))
    kappa_eta = gradient_coefficient(BARRIER_HEIGHT, INTERFACE_CELLS)
    thickness = math.sqrt(2.0 * kappa_eta / BARRIER_HEIGHT)
    strip = Strip(grid, kappa_eta, thickness)
    eta = equilibrium_profile(strip.x - GRAIN_CELLS, kappa_eta, BARRIER_HEIGHT)
    offset = SATURATION_OFFSET[regime]
    model = make_model(strip, eta, k_diss=K_RATE, k_prec=K_RATE, beta=BETA)
    model.c = 1.0 + offset * (1.0 - model.eta[0])
    volumes = grid.cell_volumes
    excess0 = float(np.sum((model.c - 1.0) * volumes))
    fluid = grid.shape[0] - float(grid.integrate(model.eta[0]))
    tau = analytic_time(fluid, BETA, thickness, K_RATE, PORE_FACTOR * FILM_DIFFUSIVITY)
    times, remaining = [0.0], [1.0]
    floor = nondiffusive_floor(map_name, tau / REMAPS_PER_TAU)
    kappa = _remap(model, map_name, floor)
    for _ in range(int(TIMES_TAU * REMAPS_PER_TAU)):
        advance(model, tau / REMAPS_PER_TAU)
        times.append(model.time)
        remaining.append(float(np.sum((model.c - 1.0) * volumes)) / excess0)
        stranded = stranded_excess(model.c, kappa, volumes, floor=floor) / abs(excess0)
        kappa = _remap(model, map_name, floor)
    t, r = np.array(times), np.array(remaining)
    window = (t >= tau) & (t <= 4 * tau) & (r > 0)
    fitted = -1.0 / np.polyfit(t[window], np.log(r[window]), 1)[0] if window.sum() > 2 else math.nan
    return {
        "remaining_fraction": abs(remaining[-1]),
        "stranded_fraction": stranded,
        "analytic_time": tau,
        "fitted_decay_time": float(fitted),
        "fitted_over_analytic": float(fitted / tau),
    }


def exchange_case(regime: str) -> CaseResult:
    """The record of one regime: the default (connected) map judged, the others reported."""
    runs = {name: exchange_run(regime, name) for name in DIFFUSIVITY_MAPS}
    judged = runs["connected"]
    passed = (
        judged["remaining_fraction"] <= REMAINING_THRESHOLD
        and judged["stranded_fraction"] <= STRANDED_THRESHOLD
    )
    return {
        "error": judged["remaining_fraction"],
        "threshold": REMAINING_THRESHOLD,
        "stranded_fraction": judged["stranded_fraction"],
        "stranded_threshold": STRANDED_THRESHOLD,
        "passed": bool(passed),
        "metric": f"fraction of the initial excess left at {TIMES_TAU:g} tau (connected map)",
        "maps": runs,
    }


def case_flat_precipitation(quick: bool) -> CaseResult:
    """Supersaturated fluid (c = 1.3 c_eq) over a flat grain surface; ``quick`` unused."""
    return exchange_case("precipitation")


def case_flat_dissolution(quick: bool) -> CaseResult:
    """Undersaturated fluid (c = 0.7 c_eq) over a flat grain surface; ``quick`` unused."""
    return exchange_case("dissolution")
