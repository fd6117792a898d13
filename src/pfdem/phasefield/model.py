"""Coupled Allen-Cahn + solute model (paper eqs. 1-3), in internal units (see pfdem.units).

For phases ``η_j`` (j = 1..n) and solute ``c`` (in units of c_eq), with mobility 1:

    ∂η_j/∂t = -(2h η_j(1-η_j)(1-2η_j) + e_d g'(η_j)) + κ ∇²η_j
    ∂c/∂t   = -β Σ_j ∂η_j/∂t + ∇·(κ_c ∇c)

where ``e_d`` is the coupled tilt :func:`pfdem.phasefield.tilt.coupled_tilt` (or a prescribed
map), ``g'(η) = 6η(1-η)`` and ``β = 1/(V_m c_eq)``.

Splitting per step Δt: the Allen-Cahn equations are advanced explicitly (forward Euler,
compiled), then the solute implicitly with the increment ``-β Σ_j (η_j¹ - η_j⁰)`` as source.
Hence ``∫(c + β Σ_j η_j)`` is conserved to round-off in a closed (zero-flux) domain, whatever
the step. The step is the largest ``Δt_ref 2^(-k/2)`` below the explicit stability limit
``2 s / (ρ(∇²) κ + 2h + 6 max|e_d| + 1.5 β k_max)`` (the last term is the local η-c exchange)
and the accuracy limit ``max Δη``, ``Δt_ref`` being the limit without tilt, capped by the
user; the ladder keeps the number of distinct steps (hence LU factorisations) small (the
rules: :mod:`pfdem.phasefield.step_size`).

Semi-implicit scheme (``allen_cahn_scheme = "semi_implicit"``, IMEX): in the coupled problems
the stiffest term is not the Laplacian but the η-c exchange: dissolving η raises c by β Δη,
which lowers the drive u = a_s - c; u relaxes at the rate 6βkη(1-η) ≤ 1.5βk (about 280
against ρκ ≈ 29 in the default indentation run). With k and g_j = 6η_j(1-η_j) frozen at the
start of the step, the tilt is taken with the end-of-step solute c¹:

    Δη_j = Δt (κ∇²η_j - 2hη_j(1-η_j)(1-2η_j)) - Δt k g_j (a_s - c¹),
    (1 + a) c¹ - Δt ∇·(κ_c∇c¹) = c⁰ - β Σ_j Δt(κ∇²η_j - ...) + a a_s,   a = βΔt k Σ_j g_j,

one linear solve for c¹ (the exchange is a sink of the solute system, solved together with
diffusion, so the quasi-steady balance between dissolution and drainage is kept whatever
a = Δt·rate), then η_j in closed form. Substituting shows c¹ - c⁰ = -β Σ_j Δη_j + Δt ∇·(κ_c∇c¹)
exactly, so ``∫(c + β Σ_j η_j)`` is conserved as in the explicit scheme. Laplacian and double
well stay explicit; the 1.5βk term leaves the stability limit, so the step is set by
``max Δη`` (the accuracy target) and the explicit diffusion limit. First order in time, like
forward Euler. With a prescribed tilt there is no exchange and both schemes are the same step.

IMEX scheme (``allen_cahn_scheme = "imex_rk2"``): second-order IMEX Runge-Kutta with the
Laplacian implicit (two DCT solves per phase, or a cached sparse LU on axisymmetric grids),
the exchange as in "semi_implicit"; no stability limit, the step is set by the accuracy
target ``max_eta_change`` alone. See :mod:`pfdem.phasefield.implicit_allen_cahn`.

Exchange targets (:meth:`PhaseFieldModel.set_exchange_targets`, a
:class:`~pfdem.phasefield.redirect.SourceRedirect`): cells a κ_c map leaves non-diffusive
take their tilt with c of a diffusive target cell and give their solute source to it,
volume-weighted, at every step (explicit and semi-implicit schemes; ``imex_rk2`` refuses it).
Unset (the default), the step is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.diffusion import DiffusionSolver
from pfdem.grid import Grid
from pfdem.operators import PARALLEL_MIN_CELLS, Laplacian, kernel_threads
from pfdem.phasefield import kernels
from pfdem.phasefield.free_energy import explicit_step_limit
from pfdem.phasefield.implicit_allen_cahn import HelmholtzSolver, imex_rk2_step
from pfdem.phasefield.redirect import SourceRedirect
from pfdem.phasefield.state_measures import StateMeasures
from pfdem.phasefield.step_size import LADDER_RATIO, StepSizeRules
from pfdem.phasefield.tilt import coupled_tilt

__all__ = ["ALLEN_CAHN_SCHEMES", "LADDER_RATIO", "PhaseFieldModel", "PhaseFieldParameters"]
# LADDER_RATIO re-exported: the step-size rules live in pfdem.phasefield.step_size

ALLEN_CAHN_SCHEMES = ("explicit", "semi_implicit", "imex_rk2")
"""Time schemes of the Allen-Cahn step (see the module docstring)."""


@dataclass(frozen=True)
class PhaseFieldParameters:
    """Model constants in internal units (mobility 1, length = grid unit, c in c_eq).

    Attributes
    ----------
    barrier_height : h
    kappa : gradient coefficient κ [energy × length²]
    k_diss, k_prec : kinetic coefficients of the coupled tilt
    beta : β = 1/(V_m c_eq), solute released per unit of η dissolved
    """

    barrier_height: float
    kappa: float
    k_diss: float
    k_prec: float
    beta: float


class PhaseFieldModel(StepSizeRules, StateMeasures):
    """State and step of the coupled model on one grid.

    Parameters
    ----------
    grid : the finite-volume grid (internal units; spacing usually 1)
    params : :class:`PhaseFieldParameters`
    eta : phase fields, shape ``(n_phases, *grid.shape)``
    c : solute in units of c_eq, shape ``grid.shape``
    diffusion : implicit solver for the solute (its diffusivity set by :meth:`set_diffusivity`)
    solid_activity : a_s map (1 outside contacts)
    prescribed_tilt : if given, e_d is this map and does not depend on c
    stability_safety, max_eta_change, dt_max : step controls (internal time)
    allen_cahn_scheme : ``"explicit"`` (forward Euler), ``"semi_implicit"`` (the local η-c
        exchange taken at the end of the step, see
        :func:`pfdem.phasefield.kernels.fused_step_2d_py`) or ``"imex_rk2"`` (second-order
        IMEX, Laplacian and exchange implicit, step from ``max_eta_change`` only, see
        :mod:`pfdem.phasefield.implicit_allen_cahn`)
    """

    params: PhaseFieldParameters

    def __init__(
        self,
        grid: Grid,
        params: PhaseFieldParameters,
        eta: NDArray[np.float64],
        c: NDArray[np.float64],
        diffusion: DiffusionSolver,
        diffusivity: NDArray[np.float64],
        solid_activity: NDArray[np.float64] | None = None,
        prescribed_tilt: NDArray[np.float64] | None = None,
        stability_safety: float = 0.8,
        max_eta_change: float = 0.05,
        dt_max: float | None = None,
        allen_cahn_scheme: str = "explicit",
    ) -> None:
        if allen_cahn_scheme not in ALLEN_CAHN_SCHEMES:
            raise ValueError(
                f"allen_cahn_scheme must be one of {', '.join(ALLEN_CAHN_SCHEMES)}, "
                f"got {allen_cahn_scheme!r}"
            )
        self.allen_cahn_scheme = allen_cahn_scheme
        if eta.ndim != grid.ndim + 1 or eta.shape[1:] != grid.shape:
            raise ValueError(f"eta must have shape (n_phases, {grid.shape}), got {eta.shape}")
        if c.shape != grid.shape:
            raise ValueError(f"c must have shape {grid.shape}, got {c.shape}")
        self.grid = grid
        self.params = params
        # own copies: stepping updates eta in place
        self.eta = np.array(eta, dtype=float, order="C")
        self.c = np.array(c, dtype=float, order="C")
        self.diffusion = diffusion
        self.laplacian = Laplacian(grid)
        self.solid_activity = (
            np.ones(grid.shape) if solid_activity is None else np.asarray(solid_activity, float)
        )
        self.prescribed_tilt = prescribed_tilt
        self.stability_safety = stability_safety
        self.max_eta_change = max_eta_change
        self.time = 0.0
        self.steps = 0
        self.last_max_rate = 0.0
        self._lap = np.empty(grid.shape)
        self._rate_kernel = (
            kernels.allen_cahn_rate
            if grid.size >= PARALLEL_MIN_CELLS
            else kernels.allen_cahn_rate_serial
        )
        self._fused_kernel = (
            kernels.allen_cahn_rate_2d
            if grid.size >= PARALLEL_MIN_CELLS
            else kernels.allen_cahn_rate_2d_serial
        )
        self._parallel = grid.size >= PARALLEL_MIN_CELLS
        self._rate = np.empty_like(self.eta)
        self._eta_next = np.empty_like(self.eta)
        self._source = np.empty(grid.shape)
        self._reaction = np.zeros(grid.shape)
        self._rate_factor = np.zeros(grid.shape)
        self._row_max_rate = np.empty(grid.shape[0])
        rho = self.laplacian.spectral_radius_bound
        self._rho = rho
        dt_ref = explicit_step_limit(rho, params.kappa, params.barrier_height, stability_safety)
        self.dt_ref = dt_ref if dt_max is None else min(dt_ref, dt_max)
        self.dt_max = dt_max
        self._helmholtz = HelmholtzSolver(grid) if allen_cahn_scheme == "imex_rk2" else None
        self.redirect: SourceRedirect | None = None
        self.set_diffusivity(diffusivity)

    # -- maps -------------------------------------------------------------------------------
    def set_diffusivity(self, diffusivity: NDArray[np.float64]) -> None:
        """Set the κ_c map (internal units); refactorises the implicit solver once."""
        self.diffusivity = np.asarray(diffusivity, dtype=float)
        self.diffusion.set_diffusivity(self.diffusivity)

    def set_solid_activity(self, solid_activity: NDArray[np.float64]) -> None:
        self.solid_activity = np.asarray(solid_activity, dtype=float)

    def set_exchange_targets(self, redirect: SourceRedirect | None) -> None:
        """Non-diffusive cells exchange through their targets until the next call (module
        doc; ``None`` = none). Not with ``allen_cahn_scheme = "imex_rk2"``."""
        if redirect is not None:
            if redirect.shape != self.grid.shape:
                raise ValueError(
                    f"exchange targets are for grid shape {redirect.shape}, the model's is "
                    f"{self.grid.shape}"
                )
            if self._helmholtz is not None:
                raise ValueError(
                    "allen_cahn_scheme = 'imex_rk2' does not support exchange targets (the "
                    "connected κ_c map's redirect of non-diffusive cells); use 'explicit' or "
                    "'semi_implicit'"
                )
        self.redirect = redirect

    def seen_c(self) -> NDArray[np.float64]:
        """c as the tilt sees it: ``c`` itself, or with the exchange targets' c in the
        non-diffusive cells (:meth:`SourceRedirect.gather`)."""
        return self.c if self.redirect is None else self.redirect.gather(self.c)

    def _contiguous_seen_c(self) -> NDArray[np.float64]:
        """:meth:`seen_c` as a C-contiguous float array (``c`` itself when it is one)."""
        return _full_contiguous(self.seen_c(), self.grid.shape)

    # -- physics ----------------------------------------------------------------------------
    def tilt(self) -> NDArray[np.float64]:
        """e_d per cell (prescribed, or coupled to c and a_s)."""
        if self.prescribed_tilt is not None:
            return np.broadcast_to(self.prescribed_tilt, self.grid.shape)
        p = self.params
        return coupled_tilt(self.seen_c(), self.solid_activity, p.k_diss, p.k_prec)

    def allen_cahn_rate(self, tilt: NDArray[np.float64]) -> NDArray[np.float64]:
        """∂η_j/∂t for every phase, shape of ``eta``."""
        tilt = np.ascontiguousarray(tilt, dtype=float)
        p = self.params
        if self.grid.ndim == 2:
            lap = self.laplacian
            for j in range(self.eta.shape[0]):
                self._fused_kernel(
                    self.eta[j],
                    tilt,
                    lap.w_plus,
                    lap.w_minus,
                    lap.w_other,
                    p.barrier_height,
                    p.kappa,
                    self._rate[j],
                )
            return self._rate
        for j in range(self.eta.shape[0]):
            self.laplacian(self.eta[j], out=self._lap)
            self._rate_kernel(
                self.eta[j],
                self._lap,
                tilt,
                self.params.barrier_height,
                self.params.kappa,
                self._rate[j],
            )
        return self._rate

    # -- stepping ---------------------------------------------------------------------------
    @property
    def _implicit_exchange(self) -> bool:
        return self.allen_cahn_scheme == "semi_implicit" and self.prescribed_tilt is None

    def step(self, dt: float) -> None:
        """Advance η and c by ``dt`` (internal time), with the model's Allen-Cahn scheme.

        In 2D the tilt, the rate, the update of every η_j and the solute source are one
        compiled pass (:func:`pfdem.phasefield.kernels.fused_step_2d_py`); η is
        double-buffered, so ``self.eta`` is a new array after each step (hold the model, not
        the array). The semi-implicit scheme
        adds the exchange as a linear sink of the solute solve and then completes η in a
        second pass (:func:`pfdem.phasefield.kernels.finish_exchange_py`).
        """
        if self.eta.shape[0] == 0:
            self.c = self.diffusion.step(self.c, dt)
        elif self._helmholtz is not None:
            self._imex_step(dt)
        elif self.grid.ndim == 2:
            self._fused_step(dt)
        else:
            self._array_step(dt)
        self.time += dt
        self.steps += 1

    def _array_step(self, dt: float) -> None:
        """The same schemes with array operations (any dimension)."""
        p = self.params
        redirect = self.redirect
        if not self._implicit_exchange:
            increment = dt * self.allen_cahn_rate(self.tilt())
            self.last_max_rate = float(np.max(np.abs(increment))) / dt
            self.eta += increment
            source = -p.beta * increment.sum(axis=0)
            if redirect is not None:
                redirect.scatter(source)
            self.c = self.diffusion.step(self.c, dt, source)
            return
        drive = self.solid_activity - self.seen_c()
        k = np.where(drive > 0.0, p.k_diss, p.k_prec)
        base = dt * self.allen_cahn_rate(np.zeros(self.grid.shape))
        weight = 6.0 * self.eta * (1.0 - self.eta)
        reaction = p.beta * dt * k * weight.sum(axis=0)
        source = -p.beta * base.sum(axis=0) + reaction * self.solid_activity
        if redirect is not None:
            redirect.scatter(source)
            redirect.scatter(reaction)
        self.c = self.diffusion.step(self.c, dt, source, reaction=reaction)
        increment = base - dt * k * (self.solid_activity - self.seen_c()) * weight
        self.last_max_rate = float(np.max(np.abs(increment))) / dt
        self.eta += increment

    def _imex_step(self, dt: float) -> None:
        """The ``"imex_rk2"`` scheme (``implicit_allen_cahn.imex_rk2_step``)."""
        assert self._helmholtz is not None
        p = self.params
        self.eta, self.c, self.last_max_rate = imex_rk2_step(
            self._helmholtz,
            self.diffusion,
            self.eta,
            self.c,
            np.broadcast_to(self.solid_activity, self.grid.shape),
            None if self.prescribed_tilt is None else self.tilt(),
            p.barrier_height,
            p.kappa,
            (p.k_diss, p.k_prec, p.beta),
            dt,
        )

    def _fused_step(self, dt: float) -> None:
        coupled = self.prescribed_tilt is None
        shape = self.grid.shape
        if self.prescribed_tilt is None:
            activity = _full_contiguous(self.solid_activity, shape)
            prescribed = self._source  # unused by the kernel
        else:
            activity = self._source  # unused by the kernel
            prescribed = _full_contiguous(self.prescribed_tilt, shape)
        if not (self.eta.flags.c_contiguous and self.eta.dtype == np.float64):
            self.eta = np.array(self.eta, dtype=float, order="C")
        if self._eta_next.shape != self.eta.shape:
            self._eta_next = np.empty_like(self.eta)
        implicit = self._implicit_exchange
        if not self._parallel:  # serial kernels: no thread count to set
            self._run_fused_kernels(dt, implicit, coupled, activity, prescribed, False)
        else:
            with kernel_threads(self.grid.size) as threads:
                # one thread chosen (a loaded machine): the serial kernels, no parallel region
                self._run_fused_kernels(dt, implicit, coupled, activity, prescribed, threads > 1)
        self.eta, self._eta_next = self._eta_next, self.eta

    def _run_fused_kernels(
        self,
        dt: float,
        implicit: bool,
        coupled: bool,
        activity: NDArray[np.float64],
        prescribed: NDArray[np.float64],
        parallel: bool,
    ) -> None:
        p = self.params
        lap = self.laplacian
        step_kernel = kernels.fused_step_2d if parallel else kernels.fused_step_2d_serial
        redirect = self.redirect
        # no diffusive cell, no linear system: the kernel writes c¹ = c + Δs itself
        solute_update = not implicit and self.diffusion.active_cells == 0 and redirect is None
        c_next = np.empty(self.grid.shape) if solute_update else self._source
        max_rate = step_kernel(
            self.eta,
            self._eta_next,
            self._contiguous_seen_c(),
            activity,
            prescribed,
            coupled,
            implicit,
            p.k_diss,
            p.k_prec,
            lap.w_plus,
            lap.w_minus,
            lap.w_other,
            p.barrier_height,
            p.kappa,
            dt,
            p.beta,
            self._source,
            self._reaction,
            self._rate_factor,
            self._row_max_rate,
            c_next,
            solute_update,
        )
        if redirect is not None:
            redirect.scatter(self._source)
            if implicit:
                redirect.scatter(self._reaction)
        if implicit:
            self.c = self.diffusion.step(self.c, dt, self._source, reaction=self._reaction)
            n_phases = self.eta.shape[0]
            self.last_max_rate = float(
                (kernels.finish_exchange if parallel else kernels.finish_exchange_serial)(
                    self.eta.reshape(n_phases, -1),
                    self._eta_next.reshape(n_phases, -1),
                    self._contiguous_seen_c().ravel(),
                    activity.ravel(),
                    self._rate_factor.ravel(),
                    dt,
                )
            )
        else:
            self.last_max_rate = max_rate
            if solute_update:
                self.c = c_next
            else:
                self.c = self.diffusion.step(self.c, dt, self._source)

    # -- checkpoint support -----------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "eta": self.eta.copy(),
            "c": self.c.copy(),
            "solid_activity": self.solid_activity.copy(),
            "diffusivity": self.diffusivity.copy(),
            "time": self.time,
            "steps": self.steps,
            "last_max_rate": self.last_max_rate,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.eta = np.array(state["eta"], dtype=float, order="C")
        self.c = np.array(state["c"], dtype=float, order="C")
        self._rate = np.empty_like(self.eta)
        self._eta_next = np.empty_like(self.eta)
        self.solid_activity = np.asarray(state["solid_activity"], dtype=float)
        self.set_diffusivity(np.asarray(state["diffusivity"], dtype=float))
        self.redirect = None  # the owner sets the targets of the loaded map again
        self.time = float(state["time"])
        self.steps = int(state["steps"])
        self.last_max_rate = float(state["last_max_rate"])


def _full_contiguous(values: NDArray[np.float64], shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``values`` broadcast to ``shape`` as a C-contiguous float array: the array itself when
    it is one already (no ``broadcast_to``, ~5 µs a step)."""
    if values.shape == shape and values.dtype == np.float64 and values.flags.c_contiguous:
        return values
    return np.ascontiguousarray(np.broadcast_to(values, shape), dtype=float)
