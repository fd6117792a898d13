"""Least-squares fits of a swept quantity against a parameter (paper §2.3-2.4, §3).

Three models of a swept quantity ``y`` against a parameter ``X``:

* proportional ``y = a X`` -- ordinary least squares through the origin;
* linear ``y = a X + b`` -- ordinary least squares;
* power ``y = a X^b`` -- nonlinear least squares on ``y`` itself (Levenberg-Marquardt,
  :func:`scipy.optimize.curve_fit`), started from the log-log least-squares fit. Fitting in
  ``y``-space minimises the same residuals as the two other models, so the three R² compare
  directly; ``method="loglog"`` gives the log-log fit instead (R² still reported in
  ``y``-space).

Every fit returns a :class:`Fit`: parameters, standard errors from the residual variance
``s² = SSR / (n - p)`` and the (linearised) covariance, 95 % confidence intervals
``θ ± t_{0.975, n-p} se(θ)`` (Student's t), and ``R² = 1 - SSR / Σ(y - ȳ)²``. The same
centred R² is used for the fit through the origin, so a proportional fit that is worse than
the mean reads as R² < 0.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FitModel = Literal["proportional", "linear", "power"]
FIT_MODELS: tuple[FitModel, ...] = ("proportional", "linear", "power")

_FORMULAS: dict[str, str] = {
    "proportional": "y = a X",
    "linear": "y = a X + b",
    "power": "y = a X^b",
}


@dataclass(frozen=True)
class Fit:
    """Result of a least-squares fit.

    Attributes
    ----------
    model : ``"proportional"``, ``"linear"`` or ``"power"``
    params : fitted parameters by name (``a``, and ``b`` for linear/power), units of y and X
    stderr : standard error of each parameter (NaN when ``dof == 0``)
    ci95 : 95 % confidence interval ``(low, high)`` of each parameter (NaN when ``dof == 0``)
    r_squared : ``1 - SSR / Σ(y - ȳ)²`` of the fitted curve on ``y``
    n_points : number of data points
    dof : residual degrees of freedom ``n - p``
    method : how it was fitted (``"ols"``, ``"nonlinear"``, ``"loglog"``)
    """

    model: str
    params: dict[str, float]
    stderr: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    r_squared: float
    n_points: int
    dof: int
    method: str
    formula: str = field(default="")

    def predict(self, x: ArrayLike) -> NDArray[np.float64]:
        """Evaluate the fitted model at ``x``."""
        return _evaluate(self.model, self.params, np.asarray(x, dtype=float))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready representation (as written to ``fits.json``)."""
        return {
            "model": self.model,
            "formula": self.formula,
            "method": self.method,
            "params": dict(self.params),
            "stderr": dict(self.stderr),
            "ci95": {k: list(v) for k, v in self.ci95.items()},
            "r_squared": self.r_squared,
            "n_points": self.n_points,
            "dof": self.dof,
        }


def t_quantile_975(dof: float) -> float:
    """Student-t 97.5 % quantile with ``dof`` degrees of freedom (two-sided 95 % interval).

    scipy.stats is imported here, at first use: it costs more than a second of start-up
    on the run path, where no fit needs it.
    """
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))


def _evaluate(
    model: str, params: Mapping[str, float], x: NDArray[np.float64]
) -> NDArray[np.float64]:
    if model == "proportional":
        return params["a"] * x
    if model == "linear":
        return params["a"] * x + params["b"]
    if model == "power":
        return params["a"] * np.power(x, params["b"])
    raise ValueError(f"unknown fit model {model!r}; valid: {', '.join(FIT_MODELS)}")


def _as_xy(
    x: ArrayLike, y: ArrayLike, n_params: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    xa = np.asarray(x, dtype=float).ravel()
    ya = np.asarray(y, dtype=float).ravel()
    if xa.shape != ya.shape:
        raise ValueError(f"x and y must have the same length, got {xa.size} and {ya.size}")
    if not (np.all(np.isfinite(xa)) and np.all(np.isfinite(ya))):
        raise ValueError("x and y must be finite")
    if xa.size < n_params:
        raise ValueError(f"need at least {n_params} points for this fit, got {xa.size}")
    return xa, ya


def _r_squared(y: NDArray[np.float64], y_fit: NDArray[np.float64]) -> float:
    ssr = float(np.sum((y - y_fit) ** 2))
    sst = float(np.sum((y - y.mean()) ** 2))
    if sst == 0.0:
        return 1.0 if ssr == 0.0 else -math.inf
    return 1.0 - ssr / sst


def _finish(
    model: str,
    names: tuple[str, ...],
    theta: NDArray[np.float64],
    cov_unscaled: NDArray[np.float64] | None,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    method: str,
) -> Fit:
    """Standard errors, CIs and R² from the parameters and ``(JᵀJ)⁻¹``."""
    params = {n: float(v) for n, v in zip(names, theta, strict=True)}
    y_fit = _evaluate(model, params, x)
    n, p = x.size, len(names)
    dof = n - p
    if dof > 0 and cov_unscaled is not None:
        s2 = float(np.sum((y - y_fit) ** 2)) / dof
        se = np.sqrt(np.clip(np.diag(cov_unscaled) * s2, 0.0, None))
        t = t_quantile_975(dof)
    else:
        se = np.full(p, np.nan)
        t = np.nan
    stderr = {nm: float(s) for nm, s in zip(names, se, strict=True)}
    ci95 = {nm: (params[nm] - t * stderr[nm], params[nm] + t * stderr[nm]) for nm in names}
    return Fit(
        model=model,
        params=params,
        stderr=stderr,
        ci95=ci95,
        r_squared=_r_squared(y, y_fit),
        n_points=n,
        dof=dof,
        method=method,
        formula=_FORMULAS[model],
    )


def fit_proportional(x: ArrayLike, y: ArrayLike) -> Fit:
    """Fit ``y = a X`` by least squares through the origin: ``a = Σxy / Σx²``.

    ``se(a) = s / sqrt(Σx²)`` with ``s² = SSR / (n - 1)``.

    Examples
    --------
    >>> fit_proportional([1.0, 2.0, 3.0], [2.0, 4.0, 6.0]).params["a"]
    2.0
    """
    xa, ya = _as_xy(x, y, 1)
    sxx = float(np.dot(xa, xa))
    if sxx == 0.0:
        raise ValueError("proportional fit needs at least one non-zero x")
    a = float(np.dot(xa, ya)) / sxx
    return _finish("proportional", ("a",), np.array([a]), np.array([[1.0 / sxx]]), xa, ya, "ols")


def fit_linear(x: ArrayLike, y: ArrayLike) -> Fit:
    """Fit ``y = a X + b`` by ordinary least squares (covariance ``s² (AᵀA)⁻¹``).

    Examples
    --------
    >>> f = fit_linear([0.0, 1.0, 2.0], [1.0, 3.0, 5.0])
    >>> round(f.params["a"], 12), round(f.params["b"], 12)
    (2.0, 1.0)
    """
    xa, ya = _as_xy(x, y, 2)
    design = np.column_stack([xa, np.ones_like(xa)])
    if np.ptp(xa) == 0.0:
        raise ValueError("linear fit needs at least two distinct x values")
    theta, *_ = np.linalg.lstsq(design, ya, rcond=None)
    cov = np.linalg.inv(design.T @ design)
    return _finish("linear", ("a", "b"), np.asarray(theta, dtype=float), cov, xa, ya, "ols")


def fit_power(
    x: ArrayLike, y: ArrayLike, *, method: Literal["nonlinear", "loglog"] = "nonlinear"
) -> Fit:
    """Fit ``y = a X^b``; needs ``X > 0`` and ``y > 0``.

    ``method="loglog"`` is ordinary least squares of ``ln y = ln a + b ln X`` (the standard
    error of ``a`` by the delta method, ``se(a) = a se(ln a)``, its CI ``exp`` of the CI of
    ``ln a``). ``method="nonlinear"`` (default) refines it by least squares on ``y`` and
    takes the covariance from the Jacobian at the optimum.

    Examples
    --------
    >>> f = fit_power([1.0, 2.0, 4.0], [3.0, 12.0, 48.0])
    >>> round(f.params["a"], 9), round(f.params["b"], 9)
    (3.0, 2.0)
    """
    xa, ya = _as_xy(x, y, 2)
    if np.any(xa <= 0.0) or np.any(ya <= 0.0):
        raise ValueError("power fit needs x > 0 and y > 0")
    lx, ly = np.log(xa), np.log(ya)
    if np.ptp(lx) == 0.0:
        raise ValueError("power fit needs at least two distinct x values")
    design = np.column_stack([lx, np.ones_like(lx)])
    (b0, lna0), *_ = np.linalg.lstsq(design, ly, rcond=None)
    if method == "loglog":
        params = {"a": float(np.exp(lna0)), "b": float(b0)}
        y_fit = _evaluate("power", params, xa)
        dof = xa.size - 2
        if dof > 0:
            s2 = float(np.sum((ly - design @ np.array([b0, lna0])) ** 2)) / dof
            cov = np.linalg.inv(design.T @ design) * s2
            se_b, se_lna = float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))
            t = t_quantile_975(dof)
        else:
            se_b = se_lna = t = math.nan
        return Fit(
            model="power",
            params=params,
            stderr={"a": params["a"] * se_lna, "b": se_b},
            ci95={
                "a": (float(np.exp(lna0 - t * se_lna)), float(np.exp(lna0 + t * se_lna))),
                "b": (b0 - t * se_b, b0 + t * se_b),
            },
            r_squared=_r_squared(ya, y_fit),
            n_points=xa.size,
            dof=dof,
            method="loglog",
            formula=_FORMULAS["power"],
        )
    if method != "nonlinear":
        raise ValueError(f"method must be 'nonlinear' or 'loglog', got {method!r}")
    # Fit in scaled variables (x/x_ref, y/y_ref) so that a ~ 1 whatever the SI magnitudes.
    x_ref, y_ref = float(np.exp(lx.mean())), float(np.exp(ly.mean()))
    xs, ys = xa / x_ref, ya / y_ref
    a0s = float(np.exp(lna0)) * x_ref**b0 / y_ref
    from scipy import optimize

    with warnings.catch_warnings():  # the covariance is computed below, from the Jacobian
        warnings.simplefilter("ignore", optimize.OptimizeWarning)
        popt, _ = optimize.curve_fit(
            lambda t, a, b: a * np.power(t, b), xs, ys, p0=(a0s, b0), maxfev=10_000
        )
    a_s, b = float(popt[0]), float(popt[1])
    a = a_s * y_ref / x_ref**b
    # Unscaled (JᵀJ)⁻¹ in the original parameters: J = [X^b, a X^b ln X].
    jac = np.column_stack([np.power(xa, b), a * np.power(xa, b) * lx])
    try:
        cov_unscaled = np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov_unscaled = None
    return _finish("power", ("a", "b"), np.array([a, b]), cov_unscaled, xa, ya, "nonlinear")


def fit_model(model: str, x: ArrayLike, y: ArrayLike) -> Fit:
    """Fit one of :data:`FIT_MODELS` by name."""
    if model == "proportional":
        return fit_proportional(x, y)
    if model == "linear":
        return fit_linear(x, y)
    if model == "power":
        return fit_power(x, y)
    raise ValueError(f"unknown fit model {model!r}; valid: {', '.join(FIT_MODELS)}")
