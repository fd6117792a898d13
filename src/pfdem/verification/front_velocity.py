"""Case ``front_velocity``: a flat front under a constant tilt against its exact speed.

Equation (prescribed uniform tilt e, internal units L = h = 1):

    ∂η/∂t = κ ∂²η/∂x² - 2h η(1-η)(1-2η) - 6e η(1-η).

For |e| < h/3 this is Nagumo's equation ``η_t = κ η_xx + 4h η(1-η)(η - a)``,
``a = (1 + 3e/h)/2``, whose exact travelling wave is the equilibrium profile itself,

    η(x, t) = ½[1 - tanh((x - x₀ + v t)/δ)],   v = 3 L e √(2κ/h) = 3 L e δ,

(:func:`pfdem.phasefield.free_energy.front_speed`; e > 0 dissolves the solid, which lies at
low x, so the front recedes). The speed is measured from the solid content
``X(t) = ∫ η dx`` (per unit cross-section), ``v_h = -(X(t₂) - X(t₁))/(t₂ - t₁)``, after a
lead-in of one thickness, which is free of the lattice interpolation of a level crossing.
The case runs w = 6, 12, 24 cells (full mode adds 48) at fixed δ: Δx/δ and the explicit step
(Δt ∝ Δx²) both fall, so the error is O(Δx²).

Schemes: the case runs every Allen-Cahn scheme that treats a prescribed tilt differently,
"explicit" (forward Euler at its stability step; "semi_implicit" is the same step here) and
"imex_rk2" (second order, Laplacian implicit; :mod:`pfdem.phasefield.implicit_allen_cahn`)
with its step from the accuracy target ``max_eta_change`` = 0.05 × 6/w: the largest |Δη| per
step falls like 1/w, i.e. the front advances a fixed number of cells per step
(2 Δη δ ≈ 0.27), so Δt ∝ Δx and the O(Δt²) time error falls like the O(Δx²) space error.

Thresholds (issue 2): ``|v_h/v - 1| < 2 %`` at w = 6 and an observed order ≥ 1.8, for
every scheme.
"""

from __future__ import annotations

import numpy as np

from pfdem.phasefield.free_energy import equilibrium_profile, front_speed
from pfdem.verification.convergence import ORDER_THRESHOLD, CaseResult, convergence_record
from pfdem.verification.flat_interface import BARRIER_HEIGHT, make_model, make_strip

RELATIVE_ERROR_THRESHOLD = 0.02
"""|v_h / v - 1| allowed at a 6-cell interface (issue 2: "< 2 %")."""

TILT = 0.1
"""e in units of h (well inside the metastable range |e| < h/3)."""

MARGIN_THICKNESSES = 8.0
LEAD_THICKNESSES = 1.0

SCHEMES = ("explicit", "imex_rk2")
"""Schemes the case runs (with a prescribed tilt "semi_implicit" is the explicit step)."""

IMEX_ETA_CHANGE_AT_W6 = 0.05
"""Accuracy target max |Δη| per step of "imex_rk2" at w = 6 (scaled by 6/w)."""


def eta_change_target(interface_width_cells: float) -> float:
    """max |Δη| per step of the "imex_rk2" runs: 0.05 × 6/w (front advance fixed in cells)."""
    return IMEX_ETA_CHANGE_AT_W6 * 6.0 / interface_width_cells


def measured_speed(
    interface_width_cells: float,
    travel_thicknesses: float,
    tilt: float = TILT,
    scheme: str = "explicit",
) -> tuple[float, float]:
    """Measured and exact front speed [cells per unit time] for width ``w``.

    The front starts ``margin + travel`` thicknesses from the solid-side wall (on a face)
    and recedes ``travel`` thicknesses at a fixed step (the model's suggested first step).
    """
    strip = make_strip(interface_width_cells, 2.0 * MARGIN_THICKNESSES + travel_thicknesses)
    grid = strip.grid
    delta = strip.thickness
    start = float(round((MARGIN_THICKNESSES + travel_thicknesses) * delta))
    eta = equilibrium_profile(strip.x - start, strip.kappa, BARRIER_HEIGHT)
    model = make_model(
        strip,
        eta,
        prescribed_tilt=tilt,
        allen_cahn_scheme=scheme,
        max_eta_change=eta_change_target(interface_width_cells),
    )
    exact = front_speed(tilt, 1.0, strip.kappa, BARRIER_HEIGHT)
    dt = model.suggest_dt()
    lead_steps = int(np.ceil(LEAD_THICKNESSES * delta / abs(exact) / dt))
    total_steps = int(np.ceil(travel_thicknesses * delta / abs(exact) / dt))
    for _ in range(lead_steps):
        model.step(dt)
    t1, x1 = model.time, grid.integrate(model.eta[0])
    for _ in range(total_steps - lead_steps):
        model.step(dt)
    t2, x2 = model.time, grid.integrate(model.eta[0])
    return -(x2 - x1) / (t2 - t1), exact


def _scheme_record(widths: list[float], travel: float, scheme: str) -> CaseResult:
    measured: list[float] = []
    expected: list[float] = []
    for width in widths:
        v_h, v = measured_speed(width, travel, scheme=scheme)
        measured.append(v_h)
        expected.append(v)
    relative = [v_h / v - 1.0 for v_h, v in zip(measured, expected, strict=True)]
    record = convergence_record(widths, [abs(r) for r in relative], "interface_width_cells")
    error = abs(relative[0])
    return {
        "error": error,
        "passed": bool(error < RELATIVE_ERROR_THRESHOLD and record["order"] >= ORDER_THRESHOLD),
        **record,
        "relative_errors": relative,
        "speeds_measured": measured,
        "speeds_exact": expected,
    }


def case_front_velocity(quick: bool) -> CaseResult:
    """Front speed under constant tilt vs 3 L e √(2κ/h); |error| < 2 % at w = 6, order ≥ 1.8.

    Parameters
    ----------
    quick : widths (6, 12, 24) over 4 thicknesses of travel if True; (6, 12, 24, 48) over 8

    Returns
    -------
    record : the explicit scheme's ``error`` (|v_h/v - 1| at w = 6), ``order``, signed
        relative errors and speeds per width at the top level; ``schemes`` holds the same
        record for every scheme of :data:`SCHEMES`; ``passed`` only if every scheme passed
    """
    widths = [6.0, 12.0, 24.0] if quick else [6.0, 12.0, 24.0, 48.0]
    travel = 4.0 if quick else 8.0
    schemes = {scheme: _scheme_record(widths, travel, scheme) for scheme in SCHEMES}
    return {
        **schemes["explicit"],
        "threshold": RELATIVE_ERROR_THRESHOLD,
        "passed": all(record["passed"] for record in schemes.values()),
        "metric": "|v_h / (3 L e sqrt(2 kappa / h)) - 1| at a 6-cell interface",
        "tilt": TILT,
        "schemes": schemes,
    }
