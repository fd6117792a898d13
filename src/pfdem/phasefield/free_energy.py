"""Double-well free energy and gradient coefficient (paper eqs. 1-2, 6).

f_loc = h Σ_j η_j² (1 - η_j)²,   ∂f_loc/∂η_j = 2 h η_j (1 - η_j)(1 - 2 η_j).

Interface convention: the user gives the interface width ``w`` (in cells) and
``κ = h (w Δx)² / 9.86`` (the reference implementation's rule, REFERENCE §1). The relaxed
profile is ``η = ½[1 - tanh(x/δ)]`` with ``δ = √(2κ/h) = w Δx / 2.22``, whose 10-90 % width
``2.197 δ ≈ 0.99 w Δx`` is the given width. The paper's ``κ = 144 h Δx²/b²`` (b = 2.2) gives
a 10-90 % width of about 17 Δx under the ``½κ|∇η|²`` gradient energy used here; it is not used.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from pfdem.phasefield.tilt import TRAVELLING_WAVE_LIMIT

KAPPA_WIDTH_DIVISOR = 9.86
"""κ = h w² / 9.86 (w the interface width); 9.86 ≈ π² as in the reference implementation."""


def double_well(eta: NDArray[np.float64], barrier_height: float) -> NDArray[np.float64]:
    """f_loc(η) = h η² (1-η)² per phase [energy density]."""
    return barrier_height * eta**2 * (1.0 - eta) ** 2


def double_well_derivative(eta: NDArray[np.float64], barrier_height: float) -> NDArray[np.float64]:
    """∂f_loc/∂η = 2 h η (1-η)(1-2η)."""
    return 2.0 * barrier_height * eta * (1.0 - eta) * (1.0 - 2.0 * eta)


def gradient_coefficient(barrier_height: float, interface_width: float) -> float:
    """κ = h w² / 9.86 [energy density × length²], ``interface_width`` in the length unit."""
    return barrier_height * interface_width**2 / KAPPA_WIDTH_DIVISOR


def profile_thickness(kappa: float, barrier_height: float) -> float:
    """δ = √(2κ/h), the length scale of the tanh profile."""
    return math.sqrt(2.0 * kappa / barrier_height)


def equilibrium_profile(
    x: NDArray[np.float64], kappa: float, barrier_height: float
) -> NDArray[np.float64]:
    """Flat relaxed interface η(x) = ½[1 - tanh(x/√(2κ/h))] (η = 1 for x < 0)."""
    return 0.5 * (1.0 - np.tanh(x / profile_thickness(kappa, barrier_height)))


def front_speed(tilt: float, mobility: float, kappa: float, barrier_height: float) -> float:
    """Sharp-interface speed 3 L e √(2κ/h) of a flat front under a constant tilt e.

    Positive ``tilt`` dissolves the solid (η → 0), so the front recedes into it.
    """
    return 3.0 * mobility * tilt * profile_thickness(kappa, barrier_height)


def selected_front_speed(
    tilt: float, mobility: float, kappa: float, barrier_height: float
) -> float:
    """Speed of a flat front with a steep leading edge under a constant tilt e.

    Up to |e| = 2h/3 the travelling wave :func:`front_speed` (pushed front); beyond, the
    pulled front ``sign(e) 2 L √(κ(6|e| - 2h))`` set by the growth rate L(6|e| - 2h) of the
    unstable phase ahead (see :data:`pfdem.phasefield.tilt.TRAVELLING_WAVE_LIMIT`). Both
    agree at |e| = 2h/3.
    """
    if abs(tilt) <= TRAVELLING_WAVE_LIMIT * barrier_height:
        return front_speed(tilt, mobility, kappa, barrier_height)
    growth = 6.0 * abs(tilt) - 2.0 * barrier_height
    return math.copysign(2.0 * mobility * math.sqrt(kappa * growth), tilt)


def explicit_step_limit(
    laplacian_bound: float, kappa: float, barrier_height: float, stability_safety: float
) -> float:
    """Largest stable forward-Euler Allen-Cahn step without tilt [1/L]:
    ``s · 2 / (ρ κ + 2h)``, ρ the spectral-radius bound of the discrete Laplacian (unit cell
    spacing), s the safety factor; divide by the mobility L for seconds.
    """
    return stability_safety * 2.0 / (laplacian_bound * kappa + 2.0 * barrier_height)
