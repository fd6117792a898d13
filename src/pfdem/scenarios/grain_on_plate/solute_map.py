"""Grain on plate, coupling step 5: the κ_c map, its exchange targets and the stranded solute.

At each coupling (:meth:`SoluteMap.update_diffusivity`) the κ_c map of ``diffusivity_map``
(:mod:`pfdem.coupling.diffusivity_map`) is built for the current η and contact zone: film value
κ_c·w / film_width [m²/s] in the contact, ``pore_diffusivity_factor`` × that in the pore; by
default ("connected") every interface cell is diffusive, "legacy" cuts off the grain half of the
interface and the plate outside the contact, "authors" is the reference code's dilated map.
Solute in non-diffusive cells (κ_c = 0; "connected": also κ_c < Δx²/Δt_c,
:func:`exchange_floor`, :meth:`SoluteMap.map_floor`) goes to the nearest diffusive cell
(connected, authors); with "connected" each such cell also exchanges through that cell at every
step until the next coupling (:func:`exchange_redirect`: its tilt sees that cell's c, its solute
source goes there), so nothing is trapped within an interval.

The bookkeeping, over Σ V|c - c_eq| before the push-out (:func:`stranded_split`):
``stranded_fraction`` (solute in the new map's non-diffusive cells: what the push-out moves),
``trapped_fraction`` (in cells non-diffusive through the last interval), ``displaced_fraction``
(in cells the new map made non-diffusive); ``coupling_mass_error`` is the relative change of
∫(c + βη) by the map switch and push-out (round-off).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from pfdem.coupling.diffusivity_map import (
    DIFFUSIVITY_MAPS,
    build_diffusivity_map,
    exchange_floor,
    install_exchange_targets,
    install_map,
    stranded_split,
)
from pfdem.grid import Grid
from pfdem.phasefield.model import PhaseFieldModel
from pfdem.scenarios.grain_on_plate.config import GrainOnPlateSection
from pfdem.units import Scaling


class SoluteMap:
    """Mixin of :class:`~pfdem.scenarios.grain_on_plate.scenario.GrainOnPlate`: the κ_c map
    switch of each coupling and its stranded-solute fractions (module doc)."""

    s: GrainOnPlateSection
    model: PhaseFieldModel
    scaling: Scaling
    grid: Grid
    plate_mask: NDArray[np.bool_]
    film_diffusivity_m2_per_s: float
    stranded_fraction: float
    trapped_fraction: float
    displaced_fraction: float
    coupling_mass_error: float

    split_scalars: ClassVar[tuple[str, ...]] = ("trapped_fraction", "displaced_fraction")
    """Checkpointed as ``grain_on_plate.<name>``; older checkpoints lack them: 0."""

    def init_solute_map(self) -> None:
        """Film κ_c = κ_c·w / film_width [m²/s] of the section; the fractions 0 (no coupling
        yet)."""
        self.film_diffusivity_m2_per_s = (
            self.s.diffusivity_times_width_m3_per_s / self.s.film_width_m
        )
        self.stranded_fraction = 0.0
        self.trapped_fraction = 0.0
        self.displaced_fraction = 0.0
        self.coupling_mass_error = 0.0

    def phase_outside(self) -> str:
        """How step 3 fills η beyond the domain walls for the run's map (``outside`` of
        :func:`move_phase_map`): "nearest" (continued) for maps with
        ``phase_continued_at_walls``, else "zero"."""
        rule = DIFFUSIVITY_MAPS[self.s.diffusivity_map]
        return "nearest" if rule.phase_continued_at_walls else "zero"

    def update_diffusivity(self, zone: NDArray[np.bool_]) -> None:
        """κ_c map of ``diffusivity_map`` for the current η and contact zone; push-out and
        (connected map) the exchange targets of its non-diffusive cells until the next coupling.

        Records, over Σ V|c - c_eq| before the push-out, ``stranded_fraction`` (solute in the new
        map's non-diffusive cells: what the push-out moves), ``trapped_fraction`` (in cells
        non-diffusive through the last interval) and ``displaced_fraction`` (in cells the new
        map made non-diffusive; :func:`stranded_split`); ``coupling_mass_error``: the relative
        change of ∫(c + βη) by the map switch and push-out (round-off)."""
        s, model = self.s, self.model
        film = float(self.scaling.diffusivity_to_internal(self.film_diffusivity_m2_per_s))
        diffusivity = build_diffusivity_map(
            s.diffusivity_map,
            model.eta,
            zone,
            film,
            s.pore_diffusivity_factor * film,
            self.plate_mask,
            s.contact_criterion,
        )
        floor = self.map_floor()
        volumes = self.grid.cell_volumes
        split = stranded_split(model.c, model.diffusivity, diffusivity, volumes, floor=floor)
        self.stranded_fraction = split.stranded_fraction
        self.trapped_fraction = split.trapped_fraction
        self.displaced_fraction = split.displaced_fraction
        before = model.conserved_mass()
        install_map(model, s.diffusivity_map, diffusivity, floor)
        self.coupling_mass_error = abs(model.conserved_mass() - before) / abs(before)

    def map_floor(self) -> float:
        """κ_c under which a cell is non-diffusive for the run's map (internal):
        :meth:`nondiffusive_floor` for maps with ``effective_floor``, else 0 (κ_c = 0 only)."""
        if not DIFFUSIVITY_MAPS[self.s.diffusivity_map].effective_floor:
            return 0.0
        film = float(self.scaling.diffusivity_to_internal(self.film_diffusivity_m2_per_s))
        return self.nondiffusive_floor(film)

    def nondiffusive_floor(self, film: float) -> float:
        """Non-diffusive below this κ_c (internal): Δx²/Δt_c, at most the film value."""
        interval = self.scaling.time_to_internal(self.s.coupling_interval_s)
        return min(exchange_floor(interval), film)

    def solute_state(self) -> dict[str, Any]:
        """Checkpoint entries ``grain_on_plate.<name>`` of :attr:`split_scalars`."""
        return {f"grain_on_plate.{k}": getattr(self, k) for k in self.split_scalars}

    def load_solute_state(self, state: Mapping[str, Any], coupled: bool) -> None:
        """:attr:`split_scalars` from a checkpoint (0 where it predates them) and, once
        ``coupled`` (none before the first coupling), the loaded map's exchange targets (the map
        and the push-out are in the checkpoint; :func:`install_exchange_targets`)."""
        for key in self.split_scalars:
            setattr(self, key, float(state.get(f"grain_on_plate.{key}", 0.0)))
        if coupled:
            install_exchange_targets(self.model, self.s.diffusivity_map, self.map_floor())
