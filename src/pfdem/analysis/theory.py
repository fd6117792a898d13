"""Simulated against theory (paper §2.3): ``y_theory = α f``.

``f`` is a product of powers of the parameters (:func:`theory_shape`) and α the mean of
``y_sim / f`` (or given); :func:`sim_vs_theory` reports the mean and largest relative errors
``|y_sim - y_theory| / |y_theory|``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def theory_shape(
    features: Mapping[str, ArrayLike], exponents: Mapping[str, float]
) -> NDArray[np.float64]:
    """``f = Π_j features[j] ** exponents[j]``, the parameter dependence of a theory.

    For the diffusion-limited indentation (paper eq. "strain rate diffusion")
    ``exponents = {"kappa_w": 1, "c_eq": 1, "P": 1.4, "d": -2}``.
    """
    missing = sorted(set(exponents) - set(features))
    if missing:
        raise KeyError(f"theory needs feature(s) {', '.join(missing)}")
    if not exponents:
        raise ValueError("theory needs at least one factor")
    out: NDArray[np.float64] | None = None
    for name, power in exponents.items():
        term = np.power(np.asarray(features[name], dtype=float), float(power))
        out = term if out is None else out * term
    assert out is not None
    return out


@dataclass(frozen=True)
class SimVsTheory:
    """Simulated vs theory (paper §2.3): ``y_theory = α f``.

    Attributes
    ----------
    alpha : the coefficient α (units of y / units of f)
    y_theory : α f, shape (m,)
    relative_error : ``|y_sim - y_theory| / |y_theory|``, shape (m,)
    mean_relative_error, max_relative_error : their mean and largest value
    alpha_from : ``"mean"`` (α = mean of y_sim / f) or ``"given"``
    """

    alpha: float
    y_theory: NDArray[np.float64]
    relative_error: NDArray[np.float64]
    mean_relative_error: float
    max_relative_error: float
    alpha_from: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "alpha": self.alpha,
            "alpha_from": self.alpha_from,
            "y_theory": self.y_theory.tolist(),
            "relative_error": self.relative_error.tolist(),
            "mean_relative_error": self.mean_relative_error,
            "max_relative_error": self.max_relative_error,
        }


def sim_vs_theory(y_sim: ArrayLike, shape: ArrayLike, *, alpha: float | None = None) -> SimVsTheory:
    """Compare simulated values with ``α f`` (paper §2.3).

    Parameters
    ----------
    y_sim : simulated values, shape (m,)
    shape : the theory's parameter dependence ``f`` (e.g. from :func:`theory_shape`), shape (m,)
    alpha : fixed α; default: α = mean(y_sim / f), "estimated from the average of the
        different data" as the paper does

    Examples
    --------
    >>> r = sim_vs_theory([2.0, 4.2, 5.8], [1.0, 2.0, 3.0])
    >>> round(r.alpha, 6), round(r.max_relative_error, 4)
    (2.011111, 0.0442)
    """
    ys = np.asarray(y_sim, dtype=float).ravel()
    fs = np.asarray(shape, dtype=float).ravel()
    if ys.shape != fs.shape or ys.size == 0:
        raise ValueError(
            f"y_sim and shape must have the same non-zero length, got {ys.size}, {fs.size}"
        )
    if np.any(fs == 0.0) or not np.all(np.isfinite(fs)):
        raise ValueError("theory shape must be finite and non-zero")
    if alpha is None:
        alpha_value, alpha_from = float(np.mean(ys / fs)), "mean"
    else:
        alpha_value, alpha_from = float(alpha), "given"
    y_theory = alpha_value * fs
    rel = np.abs(ys - y_theory) / np.abs(y_theory)
    return SimVsTheory(
        alpha=alpha_value,
        y_theory=y_theory,
        relative_error=rel,
        mean_relative_error=float(rel.mean()),
        max_relative_error=float(rel.max()),
        alpha_from=alpha_from,
    )
