"""Analysis of run and campaign results: least-squares fits, Spiers law, simulated vs theory.

The fits (:mod:`pfdem.analysis.fits`) are imported when first asked for: a run needs only
:mod:`~pfdem.analysis.regime` and :mod:`~pfdem.analysis.steady`, and importing this package
for them no longer imports the fits' modules (Spiers law, theory, regression)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what type checkers see; at run time, __getattr__ below
    from pfdem.analysis.fits import (
        FIT_MODELS,
        Fit,
        SimVsTheory,
        SpiersFit,
        fit_linear,
        fit_model,
        fit_power,
        fit_proportional,
        fit_spiers,
        sim_vs_theory,
        theory_shape,
    )

__all__ = [
    "FIT_MODELS",
    "Fit",
    "SimVsTheory",
    "SpiersFit",
    "fit_linear",
    "fit_model",
    "fit_power",
    "fit_proportional",
    "fit_spiers",
    "sim_vs_theory",
    "theory_shape",
]


def __getattr__(name: str) -> object:  # PEP 562: ``from pfdem.analysis import fit_spiers``
    if name in __all__:
        from pfdem.analysis import fits

        return getattr(fits, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
