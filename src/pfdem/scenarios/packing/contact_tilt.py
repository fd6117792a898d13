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
from pfdem.phasefield.tilt import tilt_warning
from pfdem.scenarios.common import coupled_tilt_bound
from pfdem.scenarios.packing.config import PackingSection


def coupling_tilt(
    solid_activity: NDArray[np.float64], config: Config, section: PackingSection
) -> tuple[float, str | None]:
    """The bound of |e_d| under ``solid_activity`` (dimensionless, as h) and the warning when
    it is beyond the travelling-wave range (None inside)."""
    source = f"the most loaded contact (packing.stress_pa = {section.stress_pa!r})"
    largest = float(solid_activity.max())
    tilt, keys = coupled_tilt_bound(config, section.cell_size_m, largest, source)
    return tilt, tilt_warning(tilt, keys, config.phase_field.barrier_height)
