"""The tilt bound of a packing's coupling: its contact pressures exist only after a DEM
equilibrium, so the run preflight (:func:`pfdem.driver.preflight.tilt_warnings`) cannot
estimate it; each coupling does, from the a_s map it has just set.

|e_d| ≤ max(k_diss a_s,max, k_prec (a_s,max − 1)) (:func:`largest_coupled_tilt`), with the
mesh-rescaled k of the model; beyond 2h/3 the front kinetics no longer hold
(:data:`~pfdem.phasefield.tilt.TRAVELLING_WAVE_LIMIT`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pfdem.config import Config
from pfdem.phasefield.model import PhaseFieldParameters
from pfdem.phasefield.tilt import largest_coupled_tilt, tilt_warning


def coupling_tilt(
    params: PhaseFieldParameters, solid_activity: NDArray[np.float64], config: Config
) -> tuple[float, str | None]:
    """The bound of |e_d| under ``solid_activity`` (dimensionless, as h) and the warning when
    it is beyond the travelling-wave range (None inside)."""
    largest = float(solid_activity.max())
    tilt = largest_coupled_tilt(params.k_diss, params.k_prec, largest)
    chem = config.chemistry
    keys = (
        f"max(k_diss a_s,max, k_prec (a_s,max - 1)) with chemistry.k_diss = {chem.k_diss!r}, "
        f"k_prec = {chem.k_prec!r} (mesh-rescaled as the model uses them), a_s,max = "
        f"{largest:.4g} of the most loaded contact (packing.stress_pa = "
        f"{config.scenario.stress_pa!r})"  # type: ignore[attr-defined]
    )
    return tilt, tilt_warning(tilt, keys, params.barrier_height)
