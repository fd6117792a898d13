r"""Creep-law fits of a packing's axial strain, each strain level at its coupling's time.

The axial strain ε is the piston's position at the last DEM equilibrium, so the series
repeats it between two couplings (a staircase). The fits are the grain on a plate's
(:func:`pfdem.analysis.spiers.spiers_summary`): one point per strain level, timed by the
series' ``coupling_time_s`` (the time of the coupling that set it; for folders written before
that column, the level's first row, which lags the coupling by up to one row interval:
``level_times`` says which). Summary keys:

* ``spiers_n``, ``spiers_k_per_s``, ``spiers_r``, ``spiers_r2`` (= r²), ``spiers_n_ci95``,
  ``spiers_points`` (the levels fitted): the Spiers law ε = ((n + 1) k t)^{1/(n+1)}, i.e.
  ε̇ = k ε^{-n}, over the whole run (n = 0: a constant strain rate, ε ∝ t; n > 0: the rate
  falls as the strain grows);
* ``spiers_n_<window>``, ``spiers_r_<window>``, ``spiers_n_ci95_<window>`` for the windows
  of :func:`~pfdem.analysis.spiers.fit_spiers_windows` (``spiers_n_late``: the last third of
  the run);
* ``spiers_offset_free_n``, ``spiers_offset_free_eps0`` (and ``_r``, ``_n_ci95``):
  ε̇ = k (ε + ε₀)^{-n} with ε₀ fitted (an early strain not of the creep law; a packing has no
  initial contact size to fix it by);
* ``local_n_late``: the median local exponent of the last third; ``strain_levels``;
  ``level_times`` (``"coupling"``, ``"first_row"`` or ``"mixed"``);
* ``spiers_n_every_row``: the whole-run law fitted on every row (the staircase), for
  comparison with fits made that way;
* ``spiers_error``: why the whole-run law could not be fitted (a strain that does not grow as
  a power of time).

Run on run folders: ``python -m pfdem.scenarios.packing RUN_DIR ...`` (one JSON line per
folder, from its series.csv; :func:`main`).
"""

from __future__ import annotations

import contextlib
import json
import logging
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["creep_fits"]

log = logging.getLogger(__name__)


def creep_fits(
    t: NDArray[np.float64], eps: NDArray[np.float64], level_times: NDArray[np.float64] | None
) -> dict[str, Any]:
    """The fits of the module doc from the series columns ``time_s`` (s), ``axial_strain``
    (-) and ``coupling_time_s`` (s; None for series without it, NaN for rows without it: each
    level then keeps the time of its first row)."""
    from pfdem.analysis.spiers import MIN_POINTS, fit_spiers, spiers_summary

    out: dict[str, Any] = {}
    every = (t > 0) & (eps > 0)
    if every.sum() >= MIN_POINTS:
        with contextlib.suppress(ValueError):  # reported by spiers_error below
            out["spiers_n_every_row"] = fit_spiers(t[every], eps[every]).n
    try:
        fits = spiers_summary(t, eps, initial_strain=None, level_times=level_times)
    except ValueError as exc:  # a series that is not a strain history (non-finite, ...)
        return {**out, "spiers_error": str(exc)}
    if "spiers_offset_free_error" in fits:  # no convergence of the 3-parameter fit
        log.warning("offset Spiers fit failed: %s", fits["spiers_offset_free_error"])
    out.update(fits)
    if "spiers_r" in fits:
        out["spiers_r2"] = fits["spiers_r"] ** 2
        out["spiers_points"] = fits["strain_levels"]
    return out


def main(argv: list[str]) -> int:
    """Print the fits of each run folder in ``argv`` as one JSON line."""
    from pfdem.io.run_folder import RunFolder

    for folder in argv:
        s = RunFolder(Path(folder)).read_series()
        level_times = s.get("coupling_time_s")
        fits = creep_fits(np.asarray(s["time_s"]), np.asarray(s["axial_strain"]), level_times)
        print(json.dumps({"run": folder, **fits}))
    return 0
