"""The Spiers creep law ``ε̇ = k ε^{-n}`` fitted to a strain history (paper §3 "Results").

- :func:`fit_spiers`: ``ε(t) = ((n+1) k t)^{1/(n+1)}`` (paper eq. "Spiers Equation
  Solution"), a power law ``ε = a t^b`` fitted by nonlinear least squares on ε
  (:func:`pfdem.analysis.regression.fit_power`), ``n = 1/b - 1``, ``k = b a^{1/b}``;
- :func:`fit_spiers_offset`: the same law for a contact that starts at a finite size, written
  with an offset strain ε₀: ``ε̇ = k (ε + ε₀)^{-n}`` ⇒
  ``ε(t) = ((n+1) k t + ε₀^{n+1})^{1/(n+1)} - ε₀`` (ε₀ fitted, or fixed by the geometry, e.g.
  the initial indentation d₀/2R);
- :func:`fit_spiers_windows`: :func:`fit_spiers` over the whole run, ε ≤ 0.05, ε ≤ 0.1 and the
  late part of the run;
- :func:`local_exponents`: the local slope ``s = d ln ε / d ln t`` and ``n_loc = 1/s - 1``;
  :func:`late_local_exponent`: its median over the late part of the run, NaN with a reason
  when that part holds too few strain levels;
- :func:`spiers_summary`: all of these as the flat ``spiers_*`` keys of a run's summary;
- :func:`strain_levels`: the history at the couplings (one point per run of equal strain, at
  the time of the coupling that set it when the series records it), which the windows and the
  local exponent are computed on.

Every fit reports the correlation r between ε and the fitted ε (the paper's "r ≈ 0.997") and
95 % confidence intervals (Student's t on the residual degrees of freedom, transformed through
the monotone map from the fitted parameters to n, k).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pfdem.analysis.regression import Fit, fit_power, t_quantile_975

SPIERS_WINDOWS = ("whole", "eps_le_0.05", "eps_le_0.1", "late")
"""Names of the windows of :func:`fit_spiers_windows`."""

MIN_POINTS = 4
"""Fewest points a window needs to be fitted."""

EDGE = 1.0 - 1e-9
"""A level at the start of the late window to round-off is in it (evenly spaced couplings put
one there exactly)."""

LOG_FLOAT_MAX = math.log(np.finfo(float).max)
"""Largest ln of a finite float (a Spiers k beyond it is not a fit)."""


@dataclass(frozen=True)
class SpiersFit:
    """Fit of ``ε(t) = ((n+1) k t)^{1/(n+1)}`` (paper §3 "Results").

    Attributes
    ----------
    n : slowdown exponent (dimensionless)
    k : rate factor [1/s] (``ε̇ = k / εⁿ``)
    r : correlation coefficient between ε and the fitted ε (the paper's "≈ 0.997")
    r_squared : ``1 - SSR / Σ(ε - ε̄)²``
    stderr : standard errors of ``n`` and ``k`` (delta method from the power fit)
    power : the underlying fit ``ε = a t^b`` with ``b = 1/(n+1)``, ``a = ((n+1) k)^b``
    ci95 : 95 % confidence intervals of ``n`` (from that of b) and ``k`` (delta method)
    n_points : points fitted
    """

    n: float
    k: float
    r: float
    r_squared: float
    stderr: dict[str, float]
    power: Fit
    ci95: dict[str, tuple[float, float]] = field(default_factory=dict)
    n_points: int = 0

    def predict(self, t: ArrayLike) -> NDArray[np.float64]:
        """ε at times ``t`` [s]."""
        return np.power((self.n + 1.0) * self.k * np.asarray(t, dtype=float), 1.0 / (self.n + 1.0))

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "spiers",
            "formula": "eps = ((n+1) k t)^(1/(n+1))",
            "n": self.n,
            "k_per_s": self.k,
            "r": self.r,
            "r_squared": self.r_squared,
            "stderr": dict(self.stderr),
            "ci95": {k: list(v) for k, v in self.ci95.items()},
            "n_points": self.n_points,
            "power": self.power.to_dict(),
        }


def _history(t: ArrayLike, eps: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    ta = np.asarray(t, dtype=float).ravel()
    ea = np.asarray(eps, dtype=float).ravel()
    if ta.shape != ea.shape:
        raise ValueError(f"t and eps must have the same length, got {ta.size} and {ea.size}")
    if not (np.all(np.isfinite(ta)) and np.all(np.isfinite(ea))):
        raise ValueError("t and eps must be finite")
    keep = (ta > 0.0) & (ea > 0.0)
    return ta[keep], ea[keep]


def fit_spiers(t: ArrayLike, eps: ArrayLike) -> SpiersFit:
    """Fit the Spiers creep law ``ε = ((n+1) k t)^{1/(n+1)}`` to a strain history.

    The law is the power ``ε = a t^b`` with ``b = 1/(n+1)`` and ``a = ((n+1) k)^b``, so it is
    fitted with :func:`fit_power` (nonlinear least squares on ε) and converted:
    ``n = 1/b - 1``, ``k = a^{1/b} b``. Points with ``t <= 0`` or ``ε <= 0`` (the start of the
    run) are dropped.

    Parameters
    ----------
    t : times [s], shape (m,)
    eps : vertical strain ε = Δy / 2R (dimensionless), shape (m,)
    """
    ta, ea = _history(t, eps)
    if ta.size < 3:
        raise ValueError("Spiers fit needs at least three points with t > 0 and eps > 0")
    power = fit_power(ta, ea)
    a, b = power.params["a"], power.params["b"]
    # ln k = ln(a)/b + ln b: a strain that barely grows (b -> 0) gives a k beyond floats.
    log_k = math.log(a) / b + math.log(b) if a > 0.0 and b > 0.0 else math.inf
    if not log_k < LOG_FLOAT_MAX:
        raise ValueError(
            f"the strain does not grow as a power of time (fitted eps = a t^b with a = {a:.3g}, "
            f"b = {b:.3g}): no Spiers fit (b must be > 0 and k = b a^(1/b) finite)"
        )
    n = 1.0 / b - 1.0
    k = math.exp(log_k)
    # Delta method: dn/db = -1/b²; ln k = ln(a)/b + ln b, so dk/da = k/(a b) and
    # dk/db = k (1/b - ln(a)/b²).
    se_a, se_b = power.stderr["a"], power.stderr["b"]
    se_n = se_b / b**2
    se_k = math.hypot(k / (a * b) * se_a, k * (1.0 / b - math.log(a) / b**2) * se_b)
    b_lo, b_hi = power.ci95["b"]
    n_ci = (1.0 / b_hi - 1.0, 1.0 / b_lo - 1.0) if b_lo > 0 else (1.0 / b_hi - 1.0, math.inf)
    t_q = t_quantile_975(power.dof) if power.dof > 0 else math.nan
    fitted = power.predict(ta)
    r = float(np.corrcoef(ea, fitted)[0, 1])
    return SpiersFit(
        n=n,
        k=k,
        r=r,
        r_squared=power.r_squared,
        stderr={"n": se_n, "k": se_k},
        power=power,
        ci95={"n": n_ci, "k": (k - t_q * se_k, k + t_q * se_k)},
        n_points=int(ta.size),
    )


@dataclass(frozen=True)
class SpiersOffsetFit:
    """Fit of ``ε(t) = ((n+1) k t + ε₀^{n+1})^{1/(n+1)} - ε₀`` (finite initial contact).

    Attributes
    ----------
    n, k : exponent and rate factor [1/s] of ``ε̇ = k (ε + ε₀)^{-n}``
    eps0 : offset strain ε₀ (fitted, or given)
    eps0_fixed : whether ε₀ was given
    r : correlation between ε and the fitted ε
    stderr, ci95 : standard errors and 95 % intervals of n, k (and ε₀ when fitted)
    n_points : points fitted
    """

    n: float
    k: float
    eps0: float
    eps0_fixed: bool
    r: float
    stderr: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    n_points: int

    def predict(self, t: ArrayLike) -> NDArray[np.float64]:
        """ε at times ``t`` [s]."""
        m = self.n + 1.0
        base = m * self.k * np.asarray(t, dtype=float) + self.eps0**m
        return np.asarray(np.power(base, 1.0 / m) - self.eps0)

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "spiers_offset",
            "formula": "eps = ((n+1) k t + eps0^(n+1))^(1/(n+1)) - eps0",
            "n": self.n,
            "k_per_s": self.k,
            "eps0": self.eps0,
            "eps0_fixed": self.eps0_fixed,
            "r": self.r,
            "stderr": dict(self.stderr),
            "ci95": {k: list(v) for k, v in self.ci95.items()},
            "n_points": self.n_points,
        }


def fit_spiers_offset(
    t: ArrayLike, eps: ArrayLike, initial_strain: float | None = None
) -> SpiersOffsetFit:
    """Fit ``ε̇ = k (ε + ε₀)^{-n}`` to a strain history; ε₀ fitted unless ``initial_strain``.

    Nonlinear least squares on ε in the scaled variables τ = t/t_max, e = ε/ε_max with the
    parameters m = n + 1 ∈ [0.2, 50], K = k ε_max^{-m} t_max > 0 and e₀ = ε₀/ε_max ≥ 0;
    covariance from the Jacobian (scaled by the residual variance), intervals with Student's
    t. Points with t ≤ 0 or ε ≤ 0 are dropped.

    Parameters
    ----------
    t : times [s]
    eps : strain ε (dimensionless)
    initial_strain : ε₀ if known (e.g. the initial indentation d₀ / 2R); fitted when None
    """
    ta, ea = _history(t, eps)
    n_params = 2 if initial_strain is not None else 3
    if ta.size < n_params + 1:
        raise ValueError(f"offset Spiers fit needs at least {n_params + 1} points, got {ta.size}")
    t_ref, e_ref = float(ta.max()), float(ea.max())
    tau, e = ta / t_ref, ea / e_ref
    guess = fit_spiers(ta, ea)
    m0 = guess.n + 1.0
    k0 = guess.k * t_ref / e_ref**m0

    def model(tt: NDArray[np.float64], m: float, kk: float, e0: float) -> NDArray[np.float64]:
        return np.asarray(np.power(m * kk * tt + e0**m, 1.0 / m) - e0)

    from scipy import optimize

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optimize.OptimizeWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        if initial_strain is None:
            popt, pcov = optimize.curve_fit(
                model,
                tau,
                e,
                p0=(max(m0, 1.0), k0, 0.1),
                bounds=([0.2, 1e-12, 0.0], [50.0, np.inf, 100.0]),
                maxfev=20_000,
            )
            m, kk, e0 = (float(v) for v in popt)
        else:
            e0 = float(initial_strain) / e_ref
            popt, pcov = optimize.curve_fit(
                lambda tt, m, kk: model(tt, m, kk, e0),
                tau,
                e,
                p0=(max(m0, 1.0), k0),
                bounds=([0.2, 1e-12], [50.0, np.inf]),
                maxfev=20_000,
            )
            m, kk = (float(v) for v in popt)
    se = np.sqrt(np.clip(np.diag(pcov), 0.0, None)) if np.all(np.isfinite(pcov)) else None
    dof = ta.size - n_params
    t_q = t_quantile_975(dof)
    k = kk * e_ref**m / t_ref
    se_m = float(se[0]) if se is not None else math.nan
    # ln k = ln K + m ln ε_max - ln t_max: se(k) from se(K) and se(m) (delta method)
    se_k = k * math.hypot(float(se[1]) / kk, math.log(e_ref) * se_m) if se is not None else math.nan
    stderr = {"n": se_m, "k": se_k}
    ci95 = {
        "n": (m - 1.0 - t_q * se_m, m - 1.0 + t_q * se_m),
        "k": (k - t_q * se_k, k + t_q * se_k),
    }
    if initial_strain is None:
        se_e0 = float(se[2]) * e_ref if se is not None else math.nan
        stderr["eps0"] = se_e0
        ci95["eps0"] = (e0 * e_ref - t_q * se_e0, e0 * e_ref + t_q * se_e0)
    fitted = model(tau, m, kk, e0) * e_ref
    return SpiersOffsetFit(
        n=m - 1.0,
        k=k,
        eps0=e0 * e_ref,
        eps0_fixed=initial_strain is not None,
        r=float(np.corrcoef(ea, fitted)[0, 1]),
        stderr=stderr,
        ci95=ci95,
        n_points=int(ta.size),
    )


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
    _, strains = _history(ta, ea)  # checks t and ε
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
    ta, ea = _history(t, eps)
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
) -> dict[str, Any]:
    """The Spiers fits of one strain history as flat summary keys, on its :func:`strain_levels`.

    ``spiers_n``, ``_k_per_s``, ``_r``, ``_n_ci95``: :func:`fit_spiers` over the whole run (the
    paper's fit); ``spiers_n_<window>``, ``spiers_r_<window>``, ``spiers_n_ci95_<window>``:
    :func:`fit_spiers_windows` (windows with too few levels are left out);
    ``spiers_offset_*``: :func:`fit_spiers_offset` with ε₀ = ``initial_strain`` (left out when
    it is None: no finite initial contact is known), ``spiers_offset_free_*`` with ε₀ fitted
    (left out if the fit fails); ``local_n_late``, ``local_n_late_reason``:
    :func:`late_local_exponent`; ``strain_levels``: the number of levels; ``level_times``:
    ``"coupling"`` when every level has its coupling's time,
    ``"first_row"`` when none has (the lagged fallback of :func:`strain_levels`),
    ``"mixed"`` otherwise. Fewer than :data:`SUMMARY_MIN_LEVELS` levels: only ``strain_levels``,
    ``local_n_late`` = NaN and its reason.

    Parameters
    ----------
    t : times [s]
    eps : strain ε (dimensionless)
    initial_strain : ε₀ of the finite initial contact, e.g. d₀ / 2R; None if not known
    level_times : time [s] at which each row's strain was set (``coupling_time_s``); None or
        NaN where unknown (:func:`strain_levels`)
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
    offsets = [("spiers_offset", initial_strain)] if initial_strain is not None else []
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
