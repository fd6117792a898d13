"""Exchange of non-diffusive cells through a diffusive neighbour within a step (issue 8).

A κ_c map may leave interface cells whose κ_c is too small to exchange solute within a
coupling interval (:func:`pfdem.coupling.diffusivity_map.exchange_floor`): "dead" cells d.
Dissolution or precipitation there still moves solute, -β Δη_d per step, which would stay in d
until the next coupling pushes it out. A :class:`SourceRedirect` maps each dead cell to the
diffusive cell t(d) it exchanges with (its nearest one) and, at every step of the model:

* **gather**: the tilt e_d = k (a_s - c) of a dead cell is taken with c of its target,
  ``c_seen[d] = c[t(d)]`` (the fluid the cell dissolves into or precipitates from);
* **scatter**: the solute source increment Δs of a dead cell (and, in the semi-implicit
  scheme, its exchange coefficient a) goes to its target, volume-weighted::

      Δs[t] += Σ_{d: t(d) = t} V_d Δs_d / V_t,     Δs[d] = 0

  so Σ_cells V Δs is unchanged (to round-off) and ∫(c + β Σ η) is conserved as without it.

Both are flat index operations on arrays prepared once per map (:meth:`SourceRedirect.build`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SourceRedirect:
    """Dead cells, their targets and the volume weights, as flat indices of the grid.

    Attributes
    ----------
    dead : flat indices of the non-diffusive cells d
    target : flat index t(d) of each dead cell's diffusive cell (same length as ``dead``)
    receivers : the distinct targets (sorted)
    slot : for each dead cell, the position of its target in ``receivers``
    weight : V_d / V_{t(d)} for each dead cell (1 on uniform grids)
    shape : grid shape
    """

    dead: IntArray
    target: IntArray
    receivers: IntArray
    slot: IntArray
    weight: FloatArray
    shape: tuple[int, ...]

    @classmethod
    def build(cls, dead: IntArray, target: IntArray, volumes: FloatArray) -> SourceRedirect:
        """From flat ``dead`` and ``target`` indices and the cell volumes (grid shape)."""
        dead = np.asarray(dead, dtype=np.int64)
        target = np.asarray(target, dtype=np.int64)
        if dead.shape != target.shape or dead.ndim != 1:
            raise ValueError(
                f"dead and target must be flat index arrays of one length, got shapes "
                f"{dead.shape} and {target.shape}"
            )
        volumes = np.asarray(volumes, dtype=float)
        flat = volumes.ravel()
        if np.isin(target, dead).any():
            raise ValueError("a target cell of the redirect is itself a dead cell")
        receivers, slot = np.unique(target, return_inverse=True)
        return cls(
            dead=dead,
            target=target,
            receivers=receivers,
            slot=slot.astype(np.int64).ravel(),
            weight=flat[dead] / flat[target],
            shape=volumes.shape,
        )

    def gather(self, c: FloatArray) -> FloatArray:
        """``c`` as the dead cells see it: a copy with ``c[d] = c[t(d)]`` (C order)."""
        seen = np.array(c, dtype=float, order="C")
        flat = seen.reshape(-1)
        flat[self.dead] = flat[self.target]
        return seen

    def scatter(self, increment: FloatArray) -> None:
        """In place: the dead cells' ``increment`` moved to their targets, volume-weighted."""
        if not increment.flags.c_contiguous:
            raise ValueError("scatter needs a C-contiguous increment (it is updated in place)")
        flat = increment.reshape(-1)
        moved = np.bincount(
            self.slot, weights=self.weight * flat[self.dead], minlength=self.receivers.size
        )
        flat[self.receivers] += moved
        flat[self.dead] = 0.0
