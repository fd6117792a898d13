"""Step-size rules of :class:`~pfdem.phasefield.model.PhaseFieldModel` (internal units).

Internal time is in units of the Allen-Cahn relaxation time (mobility 1), lengths in grid
units, c in c_eq; every step below is an internal time.

Explicit (forward Euler) stability limit, with safety ``s``, ``ρ`` the bound on the spectral
radius of ∇², ``h`` the barrier height, ``κ`` the gradient coefficient and ``e_d`` the tilt:

    Δt_x = 2 s / (ρκ + 2h + 6 max|e_d| + r),    Δt_ref = 2 s / (ρκ + 2h)  (within dt_max),

``r`` the rate of the local η-c exchange the step must resolve: u = a_s - c relaxes as
``-6βkη(1-η) u``, at most ``r = 1.5 β k_max`` (``k_max = max(k_diss, k_prec)``, β = 1/(V_m
c_eq)); ``r = 0`` with a prescribed tilt or when the exchange is implicit ("semi_implicit").

Accuracy target: ``Δt max|∂η/∂t| ≤ max_eta_change`` (the rate of the last step). The step
taken is a rung of the ladder ``Δt_ref 2^(-k/2)`` (:data:`LADDER_RATIO`), the largest within
both limits, so the number of distinct steps (and LU factorisations) stays small.
``"imex_rk2"`` has no diffusion or exchange limit: the largest rung ``Δt_ref 2^(k/2)`` (k of
either sign, at most ``dt_max``) within the accuracy target and the explicit reaction's own
limit ``2 s / (2h + 6 max|e_d|)``. A caller's ``bound`` (:meth:`StepSizeRules.suggest_dt`)
never shortens a step below ``Δt_x`` with the exchange term.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from pfdem.grid import Grid
from pfdem.phasefield import kernels
from pfdem.phasefield.implicit_allen_cahn import HelmholtzSolver

LADDER_RATIO = math.sqrt(2.0)
"""Ratio between successive allowed steps (at most a factor √2 below the limit)."""


class StepConstants(Protocol):
    """The model constants the step rules read (:class:`~pfdem.phasefield.model.
    PhaseFieldParameters`)."""

    @property
    def barrier_height(self) -> float: ...
    @property
    def kappa(self) -> float: ...
    @property
    def k_diss(self) -> float: ...
    @property
    def k_prec(self) -> float: ...
    @property
    def beta(self) -> float: ...


class StepSizeRules:
    """Mixin of :class:`~pfdem.phasefield.model.PhaseFieldModel`: the stability and accuracy
    limits of its step and the ladder it is taken from (module doc)."""

    grid: Grid
    params: StepConstants
    eta: NDArray[np.float64]
    solid_activity: NDArray[np.float64]
    prescribed_tilt: NDArray[np.float64] | None
    allen_cahn_scheme: str
    stability_safety: float
    max_eta_change: float
    last_max_rate: float
    dt_ref: float
    dt_max: float | None
    _rho: float
    _helmholtz: HelmholtzSolver | None

    if TYPE_CHECKING:

        def tilt(self) -> NDArray[np.float64]: ...
        def seen_c(self) -> NDArray[np.float64]: ...
        def allen_cahn_rate(self, tilt: NDArray[np.float64]) -> NDArray[np.float64]: ...

    @property
    def chemical_stiffness(self) -> float:
        """Rate 1.5 β k_max of the local η-c exchange (u = a_s - c relaxes as -6βkη(1-η)u).

        Zero when the tilt is prescribed (no feedback of c on η) or the exchange is implicit
        (``allen_cahn_scheme = "semi_implicit"``).
        """
        return self._exchange_rate() if self.allen_cahn_scheme == "explicit" else 0.0

    def _exchange_rate(self) -> float:
        """1.5 β k_max whatever the scheme (0 with a prescribed tilt)."""
        if self.prescribed_tilt is not None:
            return 0.0
        return 1.5 * self.params.beta * max(self.params.k_diss, self.params.k_prec)

    @property
    def largest_dt(self) -> float:
        """No step of this model is longer (internal time).

        ``dt_ref`` for the explicit and semi-implicit schemes; for ``"imex_rk2"`` the explicit
        reaction's limit at zero tilt, ``2 s / (2h)`` (:meth:`suggest_dt`), within ``dt_max``.
        """
        if self._helmholtz is None:
            return self.dt_ref
        reaction_limit = self.stability_safety / self.params.barrier_height
        return reaction_limit if self.dt_max is None else min(reaction_limit, self.dt_max)

    def suggest_dt(self, bound: float | None = None, max_abs_tilt: float | None = None) -> float:
        """Largest ladder step ``dt_ref 2^(-k/2)`` within the stability and accuracy limits.

        ``"imex_rk2"``: no diffusion or exchange limit; the largest ladder step
        ``dt_ref 2^(k/2)`` (k of either sign, at most ``dt_max``) with
        ``Δt max|∂η/∂t| ≤ max_eta_change``, the rate being that of the last step (before the
        first, the explicit rate of the state), and within the explicit reaction's own limit
        ``2 s / (2h + 6 max|e_d|)``.

        ``bound``: the longest step (internal time) the caller's own time scales allow (a
        scenario's :meth:`~pfdem.scenarios.base.Scenario.step_bound`); the step is then the
        largest ladder step within ``max(bound, Δt_x)``, with ``Δt_x = 2 s / (ρκ + 2h +
        6 max|e_d| + 1.5 β k)`` the explicit scheme's limit with the exchange term: a bound
        never makes a step shorter than the explicit scheme's, so explicit runs are
        unchanged by it and an implicit run never takes more steps than an explicit one.

        ``max_abs_tilt``: max |e_d| of the current state when the caller has it already
        (:meth:`~pfdem.phasefield.model.PhaseFieldModel.state_check` of this state); else
        computed here.
        """
        # max |e_d| is a pass over the grid: once per call, for the rule and the bound
        if max_abs_tilt is None:
            computed = self.eta.size or self._helmholtz is not None
            max_abs_tilt = self._max_abs_tilt() if computed else 0.0
        tilt_max = max_abs_tilt if self.eta.size else 0.0
        if self._helmholtz is not None:
            dt = self._accuracy_dt(max_abs_tilt)
        else:
            dt = self._ladder_dt(tilt_max)
        if bound is None or dt <= bound:
            return dt
        within = max(bound, self._explicit_limit(tilt_max, self._exchange_rate()))
        if dt <= within:
            return dt
        rungs = math.floor(math.log(within / self.dt_ref, LADDER_RATIO) + 1e-12)
        return self.dt_ref * LADDER_RATIO**rungs

    def _explicit_limit(self, tilt_max: float, exchange: float) -> float:
        """Forward Euler's stability step ``s 2 / (ρκ + 2h + 6 max|e_d| + exchange)``
        (internal time), ``exchange`` the η-c exchange rate it must resolve (0 when implicit)."""
        p = self.params
        return (
            self.stability_safety
            * 2.0
            / (self._rho * p.kappa + 2.0 * p.barrier_height + 6.0 * tilt_max + exchange)
        )

    def _ladder_dt(self, tilt_max: float) -> float:
        """Largest rung ``dt_ref 2^(-k/2)`` within the explicit limit at ``tilt_max`` and the
        accuracy target."""
        limit = self._explicit_limit(tilt_max, self.chemical_stiffness)
        if self.last_max_rate > 0.0:
            limit = min(limit, self.max_eta_change / self.last_max_rate)
        if limit >= self.dt_ref:
            return self.dt_ref
        rungs = math.ceil(math.log(self.dt_ref / limit, LADDER_RATIO) - 1e-12)
        return self.dt_ref * LADDER_RATIO**-rungs

    def _accuracy_dt(self, tilt_max: float) -> float:
        """``"imex_rk2"``: largest rung within the accuracy target and the explicit reaction's
        limit at ``tilt_max``, at most ``dt_max``."""
        rate = self.last_max_rate
        if rate <= 0.0 and self.eta.size:
            rate = float(np.max(np.abs(self.allen_cahn_rate(self.tilt()))))
        p = self.params
        reaction_limit = self.stability_safety * 2.0 / (2.0 * p.barrier_height + 6.0 * tilt_max)
        limit = reaction_limit if rate <= 0.0 else min(self.max_eta_change / rate, reaction_limit)
        rungs = math.floor(math.log(limit / self.dt_ref, LADDER_RATIO))
        dt = self.dt_ref * LADDER_RATIO**rungs
        return dt if self.dt_max is None else min(dt, self.dt_max)

    def _max_abs_tilt(self) -> float:
        if self.prescribed_tilt is not None:
            return float(np.max(np.abs(self.prescribed_tilt)))
        p = self.params
        if self.solid_activity.shape != self.grid.shape:
            return float(np.max(np.abs(self.tilt())))
        return float(
            kernels.max_abs_coupled_tilt(
                self.seen_c(), np.ascontiguousarray(self.solid_activity), p.k_diss, p.k_prec
            )
        )
