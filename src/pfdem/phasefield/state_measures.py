"""Measures of a :class:`~pfdem.phasefield.model.PhaseFieldModel`'s state, each one compiled
pass over the grid: the state check of every step and the conserved mass of every series row.

Internal units (c in c_eq, volumes in grid cells); the compiled passes give NumPy's values to
the last bit (:mod:`pfdem.phasefield.kernels`, :mod:`pfdem.reductions`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pfdem.grid import Grid
from pfdem.phasefield import kernels
from pfdem.phasefield.redirect import SourceRedirect
from pfdem.phasefield.step_size import StepConstants


class StateMeasures:
    """Mixin of :class:`~pfdem.phasefield.model.PhaseFieldModel` (module doc)."""

    grid: Grid
    params: StepConstants
    eta: NDArray[np.float64]
    c: NDArray[np.float64]
    solid_activity: NDArray[np.float64]
    prescribed_tilt: NDArray[np.float64] | None
    redirect: SourceRedirect | None

    def state_check(self, eta_low: float, eta_high: float) -> tuple[bool | None, float | None]:
        """Whether every η is in ``[eta_low, eta_high]`` and every a_s and c is finite, in
        one compiled pass (:func:`pfdem.phasefield.kernels.state_is_sound`), and the
        ``max |e_d|`` of this state that :meth:`suggest_dt` reads, from the same call where
        the tilt is c's own (coupled, no exchange targets, a full a_s map; else None).

        ``(None, None)`` where η, a_s or c is not a C-contiguous float64 array of the grid's
        shape (the caller checks with NumPy). Pass the tilt to the next :meth:`suggest_dt`
        only if nothing changed c or a_s in between.
        """
        eta, a_s, c = self.eta, self.solid_activity, self.c
        if not (
            eta.dtype == a_s.dtype == c.dtype == np.float64
            and eta.flags.c_contiguous
            and a_s.flags.c_contiguous
            and c.flags.c_contiguous
        ):
            return None, None
        if self.prescribed_tilt is None and self.redirect is None and a_s.shape == c.shape:
            p = self.params
            sound, tilt = kernels.state_is_sound_with_tilt(
                eta, a_s, c, eta_low, eta_high, p.k_diss, p.k_prec
            )
            return bool(sound), float(tilt)
        return bool(kernels.state_is_sound(eta, a_s, c, eta_low, eta_high)), None

    def conserved_mass(self) -> float:
        """∫(c + β Σ_j η_j) dV (internal units); one compiled pass
        (:func:`pfdem.phasefield.kernels.conserved_mass`, NumPy's value to the last bit) for
        the usual C-contiguous float arrays."""
        c, eta, volumes = self.c, self.eta, self.grid.cell_volumes
        if (
            eta.shape[0]
            and c.dtype == eta.dtype == np.float64
            and c.flags.c_contiguous
            and eta.flags.c_contiguous
        ):
            return float(kernels.conserved_mass(c, eta, self.params.beta, volumes))
        return self.grid.integrate(c + self.params.beta * eta.sum(axis=0))
