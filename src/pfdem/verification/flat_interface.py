"""A flat interface on a 1-D strip of cells, run through the real :class:`PhaseFieldModel`.

Shared by the ``tanh_profile``, ``front_velocity`` and ``tilt_sign`` cases. Units are the
model's internal ones: cell size 1, mobility L = 1, barrier height h = 1, c in units of c_eq.
An interface of ``w`` cells has ``κ = h w² / 9.86`` and the profile thickness
``δ = √(2κ/h) = w / 2.22`` (:mod:`pfdem.phasefield.free_energy`).

The strip is a ``(n, 1)`` grid; the solid (η = 1) is on the low-x side. Every boundary is
zero-flux, so the strip extends ``margin`` profile thicknesses beyond the interface on each
side, where the tanh tails are below ``1 - tanh(margin)`` (2e-9 for a margin of 10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.phasefield.free_energy import gradient_coefficient, profile_thickness
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters

BARRIER_HEIGHT = 1.0
"""h in internal units."""


@dataclass(frozen=True)
class Strip:
    """A 1-D strip for one interface width.

    Attributes
    ----------
    grid : ``(n_cells, 1)`` Cartesian grid of spacing 1
    kappa : κ = h w² / 9.86
    thickness : δ = √(2κ/h) [cells]
    """

    grid: Grid
    kappa: float
    thickness: float

    @property
    def x(self) -> NDArray[np.float64]:
        """Cell-centre coordinates, shape ``(n_cells,)``."""
        return self.grid.centers(0)


def make_strip(interface_width_cells: float, length_in_thicknesses: float) -> Strip:
    """Strip ``ceil(length δ)`` cells long (rounded up to an even count) for width ``w``."""
    kappa = gradient_coefficient(BARRIER_HEIGHT, interface_width_cells)
    thickness = profile_thickness(kappa, BARRIER_HEIGHT)
    n_cells = 2 * math.ceil(0.5 * length_in_thicknesses * thickness)
    return Strip(Grid((n_cells, 1)), kappa, thickness)


def make_model(
    strip: Strip,
    eta: NDArray[np.float64],
    c_over_ceq: float = 1.0,
    prescribed_tilt: float | None = None,
    solid_activity: float = 1.0,
    k_diss: float = 0.0,
    k_prec: float = 0.0,
    beta: float = 1.0,
    solute_diffusivity: float = 1.0,
    allen_cahn_scheme: str = "explicit",
    max_eta_change: float = 0.05,
) -> PhaseFieldModel:
    """A one-phase :class:`PhaseFieldModel` on the strip (direct-LU solute solver).

    Parameters
    ----------
    eta : initial phase field, shape ``(n_cells,)``
    c_over_ceq : uniform initial solute concentration c / c_eq
    prescribed_tilt : uniform e_d (the solute then does not act on η); ``None`` couples e_d
        to c through e_d = k (a_s - c/c_eq)
    solid_activity : uniform a_s
    k_diss, k_prec, beta, solute_diffusivity : model constants (internal units)
    allen_cahn_scheme, max_eta_change : the model's time scheme and accuracy target
    """
    grid = strip.grid
    params = PhaseFieldParameters(
        barrier_height=BARRIER_HEIGHT, kappa=strip.kappa, k_diss=k_diss, k_prec=k_prec, beta=beta
    )
    tilt = None if prescribed_tilt is None else np.full(grid.shape, float(prescribed_tilt))
    return PhaseFieldModel(
        grid,
        params,
        eta.reshape((1, *grid.shape)).copy(),  # the model steps its η in place
        np.full(grid.shape, float(c_over_ceq)),
        make_diffusion_solver("lu", grid),
        np.full(grid.shape, float(solute_diffusivity)),
        solid_activity=np.full(grid.shape, float(solid_activity)),
        prescribed_tilt=tilt,
        max_eta_change=max_eta_change,
        allen_cahn_scheme=allen_cahn_scheme,
    )


def advance(model: PhaseFieldModel, duration: float) -> None:
    """Step ``model`` with its own suggested steps until ``duration`` more time has passed."""
    end = model.time + duration
    while end - model.time > 1e-12 * max(1.0, abs(end)):
        model.step(min(model.suggest_dt(), end - model.time))


def relaxed_step_profile(strip: Strip, relax_time: float) -> NDArray[np.float64]:
    """Relax a sharp step (η = 1 left of the strip's middle face, 0 right) with zero tilt.

    The step sits on the middle face and the strip is symmetric about it, so the relaxed
    profile stays centred there exactly (the scheme keeps η(x) = 1 - η(-x), which excludes the
    translation mode). The slowest mode compatible with that symmetry decays as
    ``exp(-1.5 h L t)``; ``relax_time`` = 25 brings the residual rate to round-off.

    Returns
    -------
    eta : relaxed profile, shape ``(n_cells,)``
    """
    x = strip.x - 0.5 * strip.grid.shape[0]
    model = make_model(strip, (x < 0.0).astype(float), prescribed_tilt=0.0)
    advance(model, relax_time)
    return np.array(model.eta[0, :, 0])
