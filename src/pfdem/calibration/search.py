"""Calibration of the indentation model against measured rates (paper §2.3).

1. Fit the data (``y = aP``, ``y = aP^b``) with their 75 % envelopes (:mod:`envelopes`).
2. Find κ_c·w so that the simulated rates match the target fit at ``n_pressures`` pressures
   spanning the data: the misfit ``g(x) = mean_k ln(ẏ_sim(P_k) / ẏ_fit(P_k))`` is a function of
   ``x = ln κ_c·w`` with slope ≈ 1 in the diffusion-limited regime (ẏ ∝ κ_c·w), so the search
   takes a Newton step with slope 1, then secant steps, until ``|g| < tolerance``
   (typically 2-3 iterations).
3. Check the numerical criterion sat_film ≥ 80 % at every pressure; where it fails, k_diss is
   doubled and κ_c·w searched again (the paper: "k_diss is adapted to verify the diffusion
   rate-limiting scenario").
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pfdem.analysis.regime import DIFFUSION_LIMITED
from pfdem.api import run
from pfdem.calibration.data import RateData
from pfdem.calibration.envelopes import EnvelopedFit, fit_data
from pfdem.config import Config, ConfigError, load_config

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from pfdem.campaigns.executors import Executor

log = logging.getLogger(__name__)

BASE_CONFIG = "base_indentation.toml"
"""The default base config, shipped in this package (same run as examples/indentation.toml)."""


def default_base_config() -> Path:
    """Path of the packaged base config (independent of the current directory)."""
    return Path(str(resources.files("pfdem.calibration").joinpath(BASE_CONFIG)))


@dataclass
class SimulatedPoint:
    kappa_w_m3_per_s: float
    k_diss: float
    pressure_pa: float
    rate_m_per_s: float
    sat_film_mean: float
    run_dir: str


@dataclass
class CalibrationResult:
    kappa_w_m3_per_s: float
    k_diss: float
    misfit: float
    converged: bool
    iterations: int
    target_fit: str
    fits: dict[str, EnvelopedFit]
    pressures_pa: list[float]
    tolerance: float
    points: list[SimulatedPoint] = field(default_factory=list)

    def final_points(self) -> list[SimulatedPoint]:
        return [
            p
            for p in self.points
            if p.kappa_w_m3_per_s == self.kappa_w_m3_per_s and p.k_diss == self.k_diss
        ]

    def model_rate(self, pressure_pa: NDArray[np.float64]) -> NDArray[np.float64]:
        """Simulated rate at the final κ_c·w, k_diss, interpolated in log-log between the
        simulated pressures (a power law; the nearest segment's beyond them) [m/s]."""
        final = sorted(self.final_points(), key=lambda p: p.pressure_pa)
        lp = np.log([p.pressure_pa for p in final])
        ly = np.log([p.rate_m_per_s for p in final])
        x = np.log(np.asarray(pressure_pa, dtype=float))
        if lp.size == 1:
            return np.full(x.shape, math.exp(ly[0]))
        slope_lo = (ly[1] - ly[0]) / (lp[1] - lp[0])
        slope_hi = (ly[-1] - ly[-2]) / (lp[-1] - lp[-2])
        inside = np.interp(x, lp, ly)
        below = ly[0] + slope_lo * (x - lp[0])
        above = ly[-1] + slope_hi * (x - lp[-1])
        return np.exp(np.where(x < lp[0], below, np.where(x > lp[-1], above, inside)))

    def data_misses(self, data: RateData) -> list[dict[str, float]]:
        """How far the calibrated model misses each measured point: ln(model / measured)."""
        model = self.model_rate(data.pressure_pa)
        return [
            {
                "pressure_pa": float(p),
                "measured_rate_m_per_s": float(y),
                "model_rate_m_per_s": float(m),
                "log_ratio_model_to_measured": float(math.log(m / y)),
            }
            for p, y, m in zip(data.pressure_pa, data.rate_m_per_s, model, strict=True)
        ]

    def to_dict(self) -> dict[str, Any]:
        final = self.final_points()
        return {
            "kappa_c_times_w_m3_per_s": self.kappa_w_m3_per_s,
            "k_diss": self.k_diss,
            "misfit_mean_log_ratio": self.misfit,
            "converged": self.converged,
            "tolerance": self.tolerance,
            "iterations": self.iterations,
            "target_fit": self.target_fit,
            "sat_film_min": min(p.sat_film_mean for p in final) if final else None,
            "diffusion_limited": all(p.sat_film_mean >= DIFFUSION_LIMITED for p in final),
            "pressures_pa": self.pressures_pa,
            "fits": {k: v.to_dict() for k, v in self.fits.items()},
            "runs": [p.__dict__ for p in self.points],
        }


def calibration_pressures(data: RateData, n: int) -> list[float]:
    """``n`` pressures spanning the data (log-spaced between its min and max)."""
    lo, hi = float(data.pressure_pa.min()), float(data.pressure_pa.max())
    if n == 1 or lo == hi:
        return [math.sqrt(lo * hi)]
    return [float(p) for p in np.geomspace(lo, hi, n)]


class Calibrator:
    """Runs the model at given (κ_c·w, k_diss, P) into ``out/runs`` and remembers results."""

    def __init__(self, base: Config, out: Path, overrides: Sequence[str] = ()) -> None:
        if base.run.scenario != "indentation":
            raise ConfigError(
                f"calibration needs an indentation config, got run.scenario = {base.run.scenario!r}"
            )
        self.base = base
        self.out = out
        self.overrides = list(overrides)
        self.points: list[SimulatedPoint] = []

    def _overrides(self, kappa_w: float, k_diss: float, pressure: float) -> list[str]:
        return [
            *self.overrides,
            f"indentation.diffusivity_times_width_m3_per_s={kappa_w!r}",
            f"chemistry.k_diss={k_diss!r}",
            f"indentation.pressure_pa={pressure!r}",
            "output.figures=false",
            "output.vtk=false",
        ]

    def _folder(self, kappa_w: float, k_diss: float, pressure: float) -> Path:
        return self.out / "runs" / f"kw={kappa_w:.4e}_kdiss={k_diss:.4g}_P={pressure:.4g}"

    def _known(self, kappa_w: float, k_diss: float, pressure: float) -> SimulatedPoint | None:
        for p in self.points:
            if (p.kappa_w_m3_per_s, p.k_diss, p.pressure_pa) == (kappa_w, k_diss, pressure):
                return p
        return None

    def simulate(self, kappa_w: float, k_diss: float, pressure: float) -> SimulatedPoint:
        """The run at (κ_c·w, k_diss, P), in this process (or the one already made)."""
        return self.simulate_many(kappa_w, k_diss, [pressure])[0]

    def simulate_many(
        self,
        kappa_w: float,
        k_diss: float,
        pressures: Sequence[float],
        executor: Executor | None = None,
    ) -> list[SimulatedPoint]:
        """The runs at (κ_c·w, k_diss) and each of ``pressures``: those not made yet run side
        by side on ``executor`` (one after the other in this process without one); the
        points are recorded in the order of ``pressures``."""
        missing = [p for p in dict.fromkeys(pressures) if self._known(kappa_w, k_diss, p) is None]
        jobs = [
            (self.base, self._folder(kappa_w, k_diss, p), self._overrides(kappa_w, k_diss, p))
            for p in missing
        ]
        if executor is None:
            summaries = [_run_point(job) for job in jobs]
        else:
            futures = [executor.submit(_run_point, job, key=job[1].name) for job in jobs]
            summaries = [f.result() for f in futures]
        for pressure, (folder, rate, sat_film) in zip(missing, summaries, strict=True):
            point = SimulatedPoint(kappa_w, k_diss, pressure, rate, sat_film, folder)
            log.info(
                "run %d: κw=%.3e k_diss=%.3g P=%.3g MPa: rate %.3e m/s, sat_film %.2f",
                len(self.points) + 1,
                kappa_w,
                k_diss,
                pressure / 1e6,
                point.rate_m_per_s,
                point.sat_film_mean,
            )
            self.points.append(point)
        known = [self._known(kappa_w, k_diss, p) for p in pressures]
        return [p for p in known if p is not None]


def _run_point(job: tuple[Config, Path, list[str]]) -> tuple[str, float, float]:
    """One calibration run (module level: it may run in a worker process); returns its
    folder, rate [m/s] and mean film saturation."""
    base, folder, overrides = job
    result = run(base, folder, overrides, force=True, progress=False)  # owns its runs/ folder
    summary = result.summary
    return str(result.out_dir), float(summary["rate_m_per_s"]), float(summary["sat_film_mean"])


def calibrate(
    data: RateData,
    base: Config,
    out: Path,
    *,
    overrides: Sequence[str] = (),
    target_fit: str = "power",
    n_pressures: int = 3,
    tolerance: float = 0.01,
    max_iterations: int = 8,
    max_k_doublings: int = 4,
    executor: Executor | None = None,
) -> CalibrationResult:
    """Calibrate κ_c·w (and k_diss by sat_film ≥ 80 %) against ``data``; see module doc.

    With ``executor`` the ``n_pressures`` runs of each iteration run side by side on it
    (same results: each run is independent of the others).
    """
    if not (math.isfinite(tolerance) and 0.0 < tolerance <= 1.0):
        raise ConfigError(
            f"tolerance = {tolerance!r}: allowed 0 < tolerance <= 1 (|mean ln(simulated/fit)|)"
        )
    if not 1 <= n_pressures <= 20:
        raise ConfigError(f"n_pressures = {n_pressures!r}: allowed 1 .. 20 pressures")
    fits = fit_data(data)
    if target_fit not in fits:
        raise ConfigError(f"target_fit = {target_fit!r}: allowed one of {', '.join(fits)}")
    pressures = calibration_pressures(data, n_pressures)
    target = fits[target_fit].fit.predict(np.array(pressures))
    sim = Calibrator(base, out, overrides)
    section = base.scenario
    kappa_w = float(section.diffusivity_times_width_m3_per_s)  # type: ignore[attr-defined]
    k_diss = base.chemistry.k_diss

    def misfit(kw: float, kd: float) -> tuple[float, list[SimulatedPoint]]:
        pts = sim.simulate_many(kw, kd, pressures, executor)
        rates = np.array([p.rate_m_per_s for p in pts])
        if np.any(rates <= 0):
            raise RuntimeError(f"non-positive simulated rate at κ_c·w = {kw:g}: {rates}")
        return float(np.mean(np.log(rates / target))), pts

    iterations = 0
    converged = False
    g = math.nan
    for _ in range(max_k_doublings + 1):
        x = math.log(kappa_w)
        g, pts = misfit(kappa_w, k_diss)
        iterations += 1
        log.info("iteration %d: misfit %+.4f (tolerance %g)", iterations, g, tolerance)
        x_prev, g_prev = x, g
        x = x - g  # Newton step with slope 1 (ẏ ∝ κ_c·w)
        while abs(g) > tolerance and iterations < max_iterations:
            kappa_w = math.exp(x)
            g, pts = misfit(kappa_w, k_diss)
            iterations += 1
            log.info("iteration %d: misfit %+.4f (tolerance %g)", iterations, g, tolerance)
            slope = (g - g_prev) / (x - x_prev) if x != x_prev else 1.0
            if not 0.2 < slope < 5.0:
                slope = 1.0
            x_prev, g_prev = x, g
            x = x - g / slope
        converged = abs(g) <= tolerance
        if all(p.sat_film_mean >= DIFFUSION_LIMITED for p in pts):
            break
        log.info("sat_film < 80 %% at k_diss = %g: doubling k_diss", k_diss)
        k_diss *= 2.0
    return CalibrationResult(
        kappa_w_m3_per_s=kappa_w,
        k_diss=k_diss,
        misfit=g,
        converged=converged,
        iterations=iterations,
        target_fit=target_fit,
        fits=fits,
        pressures_pa=pressures,
        tolerance=tolerance,
        points=sim.points,
    )


def load_base(config: str | Path, overrides: Sequence[str]) -> Config:
    return load_config(config, overrides)
