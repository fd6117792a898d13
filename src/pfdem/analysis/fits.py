"""The fitting interface of pfdem (one import for campaigns, calibration and scenarios).

The fits live in modules of one subject each:

- :mod:`pfdem.analysis.regression`: proportional, linear and power least squares
  (:class:`Fit`);
- :mod:`pfdem.analysis.spiers_law`: the Spiers creep law and its finite-initial-contact form
  fitted to a set of points;
- :mod:`pfdem.analysis.spiers`: those fits applied to a run: strain levels, windows, local
  exponents and the summary keys;
- :mod:`pfdem.analysis.theory`: simulated against theory (paper §2.3).
"""

from __future__ import annotations

from pfdem.analysis.regression import (
    FIT_MODELS,
    Fit,
    FitModel,
    fit_linear,
    fit_model,
    fit_power,
    fit_proportional,
)
from pfdem.analysis.spiers import (
    SPIERS_WINDOWS,
    SpiersFit,
    SpiersOffsetFit,
    fit_spiers,
    fit_spiers_offset,
    fit_spiers_windows,
    late_local_exponent,
    local_exponents,
    spiers_summary,
    strain_levels,
)
from pfdem.analysis.theory import SimVsTheory, sim_vs_theory, theory_shape

__all__ = [
    "FIT_MODELS",
    "SPIERS_WINDOWS",
    "Fit",
    "FitModel",
    "SimVsTheory",
    "SpiersFit",
    "SpiersOffsetFit",
    "fit_linear",
    "fit_model",
    "fit_power",
    "fit_proportional",
    "fit_spiers",
    "fit_spiers_offset",
    "fit_spiers_windows",
    "late_local_exponent",
    "local_exponents",
    "sim_vs_theory",
    "spiers_summary",
    "strain_levels",
    "theory_shape",
]
