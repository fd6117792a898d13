r"""Creep-law fits of a packing's axial strain, on the rows where it was reached.

The axial strain ε is the piston's position at the last DEM equilibrium, so the series
repeats it between two couplings (a staircase); the fits use the first row of every coupling
(:func:`~pfdem.scenarios.packing.rearrangement.coupling_rows`), where the strain is the one of
that time. Fitted (:mod:`pfdem.analysis.spiers`, as the grain on a plate):

* ``spiers_n``, ``spiers_k_per_s``, ``spiers_r``, ``spiers_r2``, ``spiers_n_ci95``: the Spiers
  law ε = ((n + 1) k t)^{1/(n+1)}, i.e. ε̇ = k ε^{-n}, over the whole run (n = 0: a constant
  strain rate, ε ∝ t; n > 0: the rate falls as the strain grows);
* ``spiers_n_late``: the same over the last third of the run;
* ``spiers_offset_free_n``, ``spiers_offset_free_eps0``: ε̇ = k (ε + ε₀)^{-n} with ε₀ fitted
  (an early strain not of the creep law);
* ``spiers_n_every_row``: the whole-run law fitted on every row (the staircase), for
  comparison with fits made that way.

Run on run folders: ``python -m pfdem.scenarios.packing RUN_DIR ...`` (one JSON line per
folder, from its series.csv; :func:`main`).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.scenarios.packing.rearrangement import coupling_rows

__all__ = ["creep_fits"]

log = logging.getLogger(__name__)
MIN_POINTS = 4


def creep_fits(
    t: NDArray[np.float64], eps: NDArray[np.float64], couplings: NDArray[np.float64] | None
) -> dict[str, Any]:
    """The fits of the module doc from the series columns ``time_s`` (s), ``axial_strain``
    (-) and ``couplings`` (None for series without it: every row is used)."""
    from pfdem.analysis.spiers import fit_spiers, fit_spiers_offset, fit_spiers_windows

    every = (t > 0) & (eps > 0)
    keep = every & (coupling_rows(couplings) if couplings is not None else True)
    out: dict[str, Any] = {}
    try:
        if every.sum() >= MIN_POINTS:
            out["spiers_n_every_row"] = fit_spiers(t[every], eps[every]).n
        if keep.sum() < MIN_POINTS:
            return out
        tk, ek = t[keep], eps[keep]
        fit = fit_spiers(tk, ek)
    except ValueError as exc:  # a strain that does not grow as a power of time
        out["spiers_error"] = str(exc)
        return out
    out.update({"spiers_n": fit.n, "spiers_k_per_s": fit.k, "spiers_r": fit.r,
                "spiers_r2": fit.r**2, "spiers_n_ci95": list(fit.ci95["n"]),
                "spiers_points": int(keep.sum())})  # fmt: skip
    late = fit_spiers_windows(tk, ek, late_fraction=1.0 / 3.0)["late"]
    if late is not None:
        out["spiers_n_late"] = late.n
    try:
        offset = fit_spiers_offset(tk, ek)
    except (RuntimeError, ValueError) as exc:  # no convergence of the 3-parameter fit
        log.warning("offset Spiers fit failed: %s", exc)
    else:
        out["spiers_offset_free_n"] = offset.n
        out["spiers_offset_free_eps0"] = offset.eps0
    return out


def main(argv: list[str]) -> int:
    """Print the fits of each run folder in ``argv`` as one JSON line."""
    from pfdem.io.run_folder import RunFolder

    for folder in argv:
        s = RunFolder(Path(folder)).read_series()
        couplings = s.get("couplings")
        fits = creep_fits(np.asarray(s["time_s"]), np.asarray(s["axial_strain"]), couplings)
        print(json.dumps({"run": folder, **fits}))
    return 0
