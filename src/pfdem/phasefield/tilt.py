"""Coupled dissolution/precipitation tilt (paper eq. 3, with E_d = e_d Σ g(η_j)).

g(η) = 3η² - 2η³, g'(η) = 6η(1-η);
e_d = k a_s (1 - c/(c_eq a_s)) = k (a_s - c/c_eq),
k = k_diss where c < c_eq a_s (dissolution), k_prec otherwise (precipitation).

Here ``c`` is given in units of c_eq (internal scaling), so e_d = k (a_s - c). A positive
e_d tilts the double well towards η = 0 (dissolution), a negative one towards η = 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def interpolation(eta: NDArray[np.float64]) -> NDArray[np.float64]:
    """g(η) = 3η² - 2η³."""
    return eta * eta * (3.0 - 2.0 * eta)


def interpolation_derivative(eta: NDArray[np.float64]) -> NDArray[np.float64]:
    """g'(η) = 6η(1-η)."""
    return 6.0 * eta * (1.0 - eta)


def coupled_tilt(
    c_over_ceq: NDArray[np.float64],
    solid_activity: NDArray[np.float64] | float,
    k_diss: float,
    k_prec: float,
) -> NDArray[np.float64]:
    """e_d = k (a_s - c/c_eq), with k = k_diss where c < c_eq a_s, else k_prec.

    Parameters
    ----------
    c_over_ceq : solute concentration in units of c_eq, any shape
    solid_activity : a_s (map of the same shape or scalar), dimensionless, >= 1 under load
    k_diss, k_prec : kinetic coefficients (dimensionless tilt amplitudes)
    """
    drive = solid_activity - c_over_ceq
    return np.where(drive > 0.0, k_diss, k_prec) * drive


METASTABILITY_LIMIT = 1.0 / 3.0
"""|e_d| / h at which the metastable well disappears: ∂f/∂η = η(1-η)[2h(1-2η) + 6e] has its
interior zero η* = 1/2 + 3e/(2h) in (0, 1) only for |e| < h/3."""

TRAVELLING_WAVE_LIMIT = 2.0 / 3.0
"""|e_d| / h up to which the front is the interface's own travelling wave (docs/verification.md,
"Tilt range"); the run preflight warns beyond it.

Writing the Allen-Cahn equation as Nagumo's ``η_t = κ η_xx + 4h η(1-η)(η - a)``,
``a = 1/2 + 3e/(2h)``: for h/3 < |e| the phase ahead of the front is unstable (growth rate
L(6|e| - 2h)) but the front stays "pushed" (the tanh profile at v = 3 L e √(2κ/h)) up to
|e| = 2h/3 (a = 3/2 or -1/2). Beyond, it is "pulled": its speed is set by the growth of the
unstable phase ahead, 2 L √(κ(6|e| - 2h)), below 3 L e √(2κ/h) and no longer a property of
the interface. Measured (``python -m pfdem.verification.tilt_range``, w = 12): a steep-edged
front stays within 1 % of 3 L e √(2κ/h) up to 2h/3 and is 3.1 % slower at 0.8 h, 7.4 % at h,
44 % at 4 h.
"""


def largest_coupled_tilt(k_diss: float, k_prec: float, solid_activity_max: float) -> float:
    """Bound of |e_d| = |k (a_s - c/c_eq)| over a run whose a_s stays <= a_s,max.

    Dissolution side (c < c_eq a_s): e_d <= k_diss a_s,max, reached as c → 0 (c >= 0 is the
    only bound the model keeps: growing η consumes β Δη of solute and can take c below c_eq).
    Precipitation side (c > c_eq a_s, a_s >= 1): |e_d| <= k_prec (a_s,max - 1), with c at most
    the loaded solubility c_eq a_s,max (the largest concentration any scenario starts with).

    Parameters
    ----------
    k_diss, k_prec : kinetic coefficients as the model uses them (after any mesh rescaling)
    solid_activity_max : largest a_s of the run (dimensionless, >= 1)
    """
    return max(k_diss * solid_activity_max, k_prec * max(solid_activity_max - 1.0, 0.0))


TILT_EVIDENCE = (
    "a flat front with a steep leading edge then departs from the travelling wave: measured "
    "speed -3 % at 0.8 h, -7 % at h, -44 % at 4 h against 3 L e sqrt(2 kappa/h) "
    "(docs/verification.md, 'Tilt range')"
)
"""The measured departure quoted in the tilt warning (``python -m pfdem.verification.tilt_range``,
w = 12, steps of 0.1 x the stability step, 24 thicknesses of travel)."""


def tilt_warning(estimate: float, keys: str, barrier_height: float) -> str | None:
    """The warning for a tilt |e_d| = ``estimate`` beyond :data:`TRAVELLING_WAVE_LIMIT` · h,
    naming what sets it (``keys``); None inside the range.

    Parameters
    ----------
    estimate : largest |e_d| of the run (dimensionless, as h)
    keys : the config keys and values (or measured quantities) that set the estimate
    barrier_height : h of the double well (``phase_field.barrier_height``)
    """
    bound = TRAVELLING_WAVE_LIMIT * barrier_height
    if estimate <= bound:
        return None
    return (
        f"the tilt may reach |e_d| = {estimate:.4g} ({keys}), beyond the travelling-wave "
        f"range |e_d| <= 2h/3 = {bound:.4g} (phase_field.barrier_height = {barrier_height!r}; "
        f"the metastable well already disappears at h/3 = "
        f"{METASTABILITY_LIMIT * barrier_height:.4g}): {TILT_EVIDENCE}; to stay inside, lower "
        "the keys above or raise phase_field.barrier_height"
    )
