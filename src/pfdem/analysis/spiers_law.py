"""The Spiers creep law ``ε̇ = k ε^{-n}`` fitted to a strain history (paper §3 "Results").

The fitting primitives (one fit of one set of points):

- :func:`fit_spiers`: ``ε(t) = ((n+1) k t)^{1/(n+1)}`` (paper eq. "Spiers Equation
  Solution"), a power law ``ε = a t^b`` fitted by nonlinear least squares on ε
  (:func:`pfdem.analysis.regression.fit_power`), ``n = 1/b - 1``, ``k = b a^{1/b}``;
- :func:`fit_spiers_offset`: the same law for a contact that starts at a finite size, written
  with an offset strain ε₀: ``ε̇ = k (ε + ε₀)^{-n}`` ⇒
  ``ε(t) = ((n+1) k t + ε₀^{n+1})^{1/(n+1)} - ε₀`` (ε₀ fitted, or fixed by the geometry, e.g.
  the initial indentation d₀/2R);
- :func:`positive_history`: the checked history points with t > 0 and ε > 0 that both fit.

Every fit reports the correlation r between ε and the fitted ε (the paper's "r ≈ 0.997") and
95 % confidence intervals (Student's t on the residual degrees of freedom, transformed through
the monotone map from the fitted parameters to n, k). The layer that applies them to a run
(strain levels, windows, local exponents, summary keys) is :mod:`pfdem.analysis.spiers`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pfdem.analysis.regression import Fit, fit_power, t_quantile_975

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


def positive_history(
    t: ArrayLike, eps: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The points of a strain history with ``t > 0`` and ``ε > 0`` (the start of a run dropped).

    Parameters
    ----------
    t : times [s], shape (m,)
    eps : strain ε (dimensionless), shape (m,)

    Raises
    ------
    ValueError
        When ``t`` and ``eps`` differ in length or hold a non-finite value.
    """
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
    ta, ea = positive_history(t, eps)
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
    ta, ea = positive_history(t, eps)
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
