"""The Spiers creep law applied to a run: strain levels, windows, local exponents, summary.

The fitting primitives live in :mod:`pfdem.analysis.spiers_law` (:func:`fit_spiers`,
:func:`fit_spiers_offset` and their results, re-exported here); this module applies them to
the strain history of a run (paper §3 "Results"):

- :func:`strain_levels`: the history at the couplings (one point per run of equal strain, at
  the time of the coupling that set it when the series records it), which the windows and the
  local exponent are computed on; :func:`level_time_source`: where those times come from;
- :func:`fit_spiers_windows`: :func:`fit_spiers` over the whole run, ε ≤ 0.05, ε ≤ 0.1 and the
  late part of the run;
- :func:`local_exponents`: the local slope ``s = d ln ε / d ln t`` and ``n_loc = 1/s - 1``;
  :func:`late_local_exponent`: its median over the late part of the run, NaN with a reason
  when that part holds too few strain levels;
- :func:`spiers_summary`: all of these as the flat ``spiers_*`` keys of a run's summary.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pfdem.analysis.spiers_law import (
    LOG_FLOAT_MAX,
    SpiersFit,
    SpiersOffsetFit,
    fit_spiers,
    fit_spiers_offset,
    positive_history,
)

__all__ = [
    "EDGE",
    "LOG_FLOAT_MAX",
    "MIN_POINTS",
    "SPIERS_WINDOWS",
    "SUMMARY_MIN_LEVELS",
    "SpiersFit",
    "SpiersOffsetFit",
    "fit_spiers",
    "fit_spiers_offset",
    "fit_spiers_windows",
    "late_local_exponent",
    "level_time_source",
    "local_exponents",
    "spiers_summary",
    "strain_levels",
]

SPIERS_WINDOWS = ("whole", "eps_le_0.05", "eps_le_0.1", "late")
"""Names of the windows of :func:`fit_spiers_windows`."""

MIN_POINTS = 4
"""Fewest points a window needs to be fitted."""

EDGE = 1.0 - 1e-9
"""A level at the start of the late window to round-off is in it (evenly spaced couplings put
one there exactly)."""


def strain_levels(
    t: ArrayLike, eps: ArrayLike, level_times: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One point per run of equal strain (rows with t > 0 and ε > 0), at its exact time.

    In a PF-DEM run ε changes only when the DEM moves the grain, at a coupling; series rows
    written more often than the couplings repeat the last value. Across a repeated value the
    local slope d ln ε / d ln t is 0, or round-off (≈ 1e-13, i.e. n_loc ≈ 1e12), and a window
    that holds one plateau fits b → 0. So each run of equal strain is one level, and the level
    takes the time at which that strain was set: ``level_times`` at its first row (the
    series' ``coupling_time_s``, the time of the latest coupling). Where ``level_times`` is
    None or NaN (run folders written before that column, rows of a run resumed from such a
    checkpoint) the level keeps the time of its first row instead, which lags the coupling by
    up to one row interval (the fallback).

    Parameters
    ----------
    t : row times [s], shape (m,)
    eps : strain ε of each row (dimensionless), shape (m,)
    level_times : time [s] at which each row's strain was set, 0 ≤ level_times ≤ t, shape
        (m,); NaN where unknown

    Returns
    -------
    t, eps : the levels, in time order (a level set at t = 0 is dropped)
    """
    times, strains, _ = _levels(t, eps, level_times)
    return times, strains


def level_time_source(t: ArrayLike, eps: ArrayLike, level_times: ArrayLike | None) -> str:
    """Where the times of the :func:`strain_levels` come from: ``"coupling"`` (every level's
    coupling time is known), ``"first_row"`` (none is: the lagged fallback) or ``"mixed"``."""
    known = _levels(t, eps, level_times)[2]
    if known.all():
        return "coupling"
    return "first_row" if not known.any() else "mixed"


def _levels(
    t: ArrayLike, eps: ArrayLike, level_times: ArrayLike | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """The :func:`strain_levels` and whether each one's coupling time was known."""
    ta = np.asarray(t, dtype=float).ravel()
    ea = np.asarray(eps, dtype=float).ravel()
    if level_times is None:
        la = np.full(ta.shape, np.nan)
    else:
        la = np.asarray(level_times, dtype=float).ravel()
        if la.shape != ta.shape:
            raise ValueError(f"level_times must have the length of t, got {la.size} and {ta.size}")
    known_rows = ~np.isnan(la)
    la = np.where(known_rows, la, ta)
    if not np.all(np.isfinite(la)) or np.any(la < 0.0):
        raise ValueError("level_times must be finite and >= 0 (NaN where unknown)")
    if np.any(la > ta * (1.0 + 1e-12)):
        worst = int(np.argmax(la - ta))
        raise ValueError(
            f"level_times must not be later than their row: row {worst} at t = {ta[worst]:.6g} s "
            f"has level time {la[worst]:.6g} s"
        )
    _, strains = positive_history(ta, ea)  # checks t and ε
    keep = (ta > 0.0) & (ea > 0.0)
    times, known = la[keep], known_rows[keep]
    new = np.ones(strains.size, dtype=bool)
    new[1:] = strains[1:] != strains[:-1]
    times, strains, known = times[new], strains[new], known[new]
    set_later = times > 0.0
    return times[set_later], strains[set_later], known[set_later]


def fit_spiers_windows(
    t: ArrayLike,
    eps: ArrayLike,
    late_fraction: float = 1.0 / 3.0,
    level_times: ArrayLike | None = None,
) -> dict[str, SpiersFit | None]:
    """:func:`fit_spiers` over :data:`SPIERS_WINDOWS` of the :func:`strain_levels`; None where
    a window holds fewer than :data:`MIN_POINTS` levels or its strain does not grow as a power
    of time.

    ``"whole"``: every level; ``"eps_le_0.05"``, ``"eps_le_0.1"``: the levels with ε ≤ 0.05,
    0.1; ``"late"``: t ≥ (1 - ``late_fraction``) t_end, t_end the last level's time.
    ``level_times``: as in :func:`strain_levels`.
    """
    if not 0.0 < late_fraction <= 1.0:
        raise ValueError(f"late_fraction must be in (0, 1], got {late_fraction}")
    ta, ea = strain_levels(t, eps, level_times)
    masks = {
        "whole": np.ones(ta.size, dtype=bool),
        "eps_le_0.05": ea <= 0.05,
        "eps_le_0.1": ea <= 0.1,
        "late": ta >= (1.0 - late_fraction) * (ta.max() if ta.size else 0.0) * EDGE,
    }
    fits: dict[str, SpiersFit | None] = {}
    for name, mask in masks.items():
        try:
            fits[name] = fit_spiers(ta[mask], ea[mask]) if mask.sum() >= MIN_POINTS else None
        except ValueError:  # that window's strain does not grow as a power of time
            fits[name] = None
    return fits


def local_exponents(
    t: ArrayLike, eps: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Local slope ``s = d ln ε / d ln t`` (second-order differences on the log-log history)
    and the local exponent ``n_loc = 1/s - 1`` (NaN where s ≤ 0).

    Returns
    -------
    t, s, n_loc : at the points with t > 0 and ε > 0
    """
    ta, ea = positive_history(t, eps)
    if ta.size < 3:
        raise ValueError("local exponents need at least three points with t > 0 and eps > 0")
    slope = np.gradient(np.log(ea), np.log(ta))
    with np.errstate(divide="ignore"):
        n_local = np.where(slope > 0, 1.0 / np.where(slope > 0, slope, 1.0) - 1.0, np.nan)
    return ta, slope, n_local


def late_local_exponent(
    t: ArrayLike,
    eps: ArrayLike,
    late_fraction: float = 1.0 / 3.0,
    level_times: ArrayLike | None = None,
) -> tuple[float, str]:
    """Median of the local exponent ``n_loc = 1/(d ln ε / d ln t) - 1`` over the late window.

    Computed on the :func:`strain_levels` (one point per coupling that moved the grain) with
    :func:`local_exponents`; the late window is t ≥ (1 - ``late_fraction``) t_end, t_end the
    last level's time; ``level_times`` as in :func:`strain_levels`.

    Returns
    -------
    n_late, reason : the median and ``""``; or NaN and why (fewer than :data:`MIN_POINTS`
        levels with a positive slope in the window, e.g. a run with few couplings)
    """
    if not 0.0 < late_fraction <= 1.0:
        raise ValueError(f"late_fraction must be in (0, 1], got {late_fraction}")
    ta, ea = strain_levels(t, eps, level_times)
    if ta.size < 3:
        return math.nan, f"the run has {ta.size} strain level(s), fewer than 3"
    t_loc, _, n_loc = local_exponents(ta, ea)
    late = (t_loc >= (1.0 - late_fraction) * t_loc.max() * EDGE) & np.isfinite(n_loc)
    if late.sum() < MIN_POINTS:
        return math.nan, (
            f"the last {late_fraction:.3g} of the run holds {int(late.sum())} strain level(s) "
            f"with a positive slope, fewer than {MIN_POINTS}"
        )
    return float(np.median(n_loc[late])), ""


SUMMARY_MIN_LEVELS = 5
"""Fewest strain levels :func:`spiers_summary` fits."""


def spiers_summary(
    t: ArrayLike,
    eps: ArrayLike,
    initial_strain: float | None,
    level_times: ArrayLike | None = None,
    nominal_strain: float | None = None,
) -> dict[str, Any]:
    """The Spiers fits of one strain history as flat summary keys, on its :func:`strain_levels`.

    ``spiers_n``, ``_k_per_s``, ``_r``, ``_n_ci95``: :func:`fit_spiers` over the whole run (the
    paper's fit); ``spiers_n_<window>``, ``spiers_r_<window>``, ``spiers_n_ci95_<window>``:
    :func:`fit_spiers_windows` (windows with too few levels are left out);
    ``spiers_offset_*``: :func:`fit_spiers_offset` with ε₀ = ``initial_strain`` (left out when
    it is None: no finite initial contact is known), ``spiers_offset_nominal_*`` with ε₀ =
    ``nominal_strain`` (left out when None), ``spiers_offset_free_*`` with ε₀ fitted (each
    left out, with ``<key>_error``, if its fit fails); ``local_n_late``, ``local_n_late_reason``:
    :func:`late_local_exponent`; ``strain_levels``: the number of levels; ``level_times``:
    ``"coupling"`` when every level has its coupling's time,
    ``"first_row"`` when none has (the lagged fallback of :func:`strain_levels`),
    ``"mixed"`` otherwise. Fewer than :data:`SUMMARY_MIN_LEVELS` levels: only ``strain_levels``,
    ``local_n_late`` = NaN and its reason.

    Parameters
    ----------
    t : times [s]
    eps : strain ε (dimensionless)
    initial_strain : ε₀ of the finite initial contact as measured in the run (the grain on a
        plate: the depth whose chord is the DEM overlap's width at the first coupling, over
        2R); None if not known
    level_times : time [s] at which each row's strain was set (``coupling_time_s``); None or
        NaN where unknown (:func:`strain_levels`)
    nominal_strain : another ε₀ to fit with, kept beside it (the grain on a plate: the ideal
        disc's d₀ / 2R of the configured overlap); None: no such fit
    """
    ta, ea = strain_levels(t, eps, level_times)
    out: dict[str, Any] = {
        "strain_levels": int(ta.size),
        "level_times": level_time_source(t, eps, level_times),
    }
    if ta.size < SUMMARY_MIN_LEVELS:
        out["local_n_late"] = math.nan
        out["local_n_late_reason"] = (
            f"the run has {ta.size} strain level(s), fewer than {SUMMARY_MIN_LEVELS}"
        )
        return out
    try:
        fit = fit_spiers(ta, ea)
    except ValueError as exc:
        out["spiers_error"] = str(exc)
        out["local_n_late"], out["local_n_late_reason"] = math.nan, str(exc)
        return out
    out.update(
        {
            "spiers_n": fit.n,
            "spiers_k_per_s": fit.k,
            "spiers_r": fit.r,
            "spiers_n_ci95": list(fit.ci95["n"]),
        }
    )
    for name, window in fit_spiers_windows(ta, ea).items():
        if window is not None:
            out[f"spiers_n_{name}"] = window.n
            out[f"spiers_r_{name}"] = window.r
            out[f"spiers_n_ci95_{name}"] = list(window.ci95["n"])
    given_offsets = [("spiers_offset", initial_strain), ("spiers_offset_nominal", nominal_strain)]
    offsets = [(key, e0) for key, e0 in given_offsets if e0 is not None]
    for key, given in [*offsets, ("spiers_offset_free", None)]:
        try:
            offset = fit_spiers_offset(ta, ea, initial_strain=given)
        except (RuntimeError, ValueError) as exc:  # no convergence of the 3-parameter fit
            out[f"{key}_error"] = str(exc)
            continue
        out[f"{key}_n"] = offset.n
        out[f"{key}_r"] = offset.r
        out[f"{key}_eps0"] = offset.eps0
        out[f"{key}_n_ci95"] = list(offset.ci95["n"])
    out["local_n_late"], out["local_n_late_reason"] = late_local_exponent(ta, ea)
    return out
