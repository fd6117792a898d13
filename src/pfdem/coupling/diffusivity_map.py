"""Solute diffusivity maps κ_c(x) built from phase fields and masks (paper §3.2, REFERENCE §3).

Every function but :func:`install_map` and :func:`install_exchange_targets` (which give a
model its map) is pure: arrays in, a new array out, in whatever unit the caller gives the two
diffusivities (m²/s or internal). The inputs are the same for one grain on a plate and for a
packing of several grains:

``eta``
    the grains' phase fields stacked on axis 0, shape ``(n_grains, *grid_shape)`` (one grain:
    ``eta[None]`` or the model's ``eta``). Their sum, clipped to [0, 1], is the solid fraction
    φ = Σ_j η_j (:func:`solid_fraction`).
``film``
    boolean mask of the contact film(s): a grain inside the plate (η ≥ η_criterion there,
    :func:`pfdem.coupling.dem_to_pf.contact_zone`), or the overlap of two grains
    (``contact_zone(eta[i], eta[j])``); the union of all contacts for a packing.
``film_value``, ``pore_value``
    κ_c in the film and in the free pore fluid (the pore is ``pore_diffusivity_factor`` × the
    film in the paper).
``solid_mask``
    optional boolean mask of bodies that do not dissolve and carry no fluid (the plate, walls);
    ``None`` = none (a packing without walls).

The maps (:data:`DIFFUSIVITY_MAPS` by name):

- :func:`connected_map` (default): the film at ``film_value``; outside solids the pore
  (φ < ½) at ``pore_value`` and the grain half of every interface graded as
  ``film_value · [2(1 - φ)]²``; inside solids ``film_value · min(1, φ / η_criterion)²``. Every
  cell with 0 < φ < 1, where dissolution or precipitation puts or takes solute, has κ_c > 0
  and a path of diffusive cells to the pore and the film. The band's ends (φ → 1, φ → 0)
  reach κ_c ~ 1e-20 D_f, as cut off as κ_c = 0 (non-diffusive below
  ``floor = exchange_floor(Δt_c)``, :data:`DIFFUSIVITY_MAPS` ``effective_floor``). Such a cell
  exchanges through its nearest diffusive cell at every step (``redirect``,
  :func:`exchange_redirect`): its tilt sees that cell's c and its solute source goes there,
  so nothing is trapped even within a coupling interval; the coupling pushes out what the
  rigid move of η left in it. The square (an Archie-like law in the local
  fluid fraction) keeps the band thin: a linear grading lets the grain's tail cells
  (η ≈ 0.999) act as a solute reservoir that slows the exchange of a flat surface by 14 %
  against the sharp-interface rate; the square with the floor's push-out and the exchange
  targets gives +5 % … +8 % (``pfdem verify --case flat_precipitation --case
  flat_dissolution``; +3 % … +6 % before the targets).
- :func:`legacy_map` (pfdem ≤ 0.1): pore (φ < ½ outside solids) at ``pore_value``, the film
  at ``film_value``, 0 elsewhere. With harmonic face means every cell with φ > ½ above the
  plate and every plate cell below the criterion is cut off (issue 8).
- :func:`authors_map` (MY_PFDEM_1G_2D): pore = φ < η_criterion outside solids; the union of
  pore and film, dilated by a ``(2d+1)²`` block (d = ``dilation_cells``), at ``film_value``,
  the pore at ``pore_value``, 0 elsewhere; the solute stranded outside is moved to the nearest
  diffusive cell at every coupling (:func:`push_out_stranded`).

:func:`push_out_stranded` and :func:`stranded_excess` act on a concentration field and a map
(any map); they conserve Σ V c exactly. A cell is *non-diffusive* when κ_c = 0 or κ_c is below
a ``floor``: :func:`exchange_floor` gives Δx²/Δt_c, the κ_c under which a cell cannot exchange
solute with a neighbour within one coupling interval Δt_c (the connected map's band cells with
φ → 1 or φ → 0 reach κ_c ~ 1e-20 D_f and hold solute as surely as κ_c = 0).
:func:`stranded_split` splits the solute in non-diffusive cells at a coupling into what sat
there through the last interval (trapped) and what the new map or the rigid move put there
(displaced, returned by the push-out at once).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from pfdem.phasefield.model import PhaseFieldModel
from pfdem.phasefield.redirect import SourceRedirect

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]


def solid_fraction(eta: FloatArray) -> FloatArray:
    """φ = Σ_j η_j clipped to [0, 1]; ``eta`` has shape ``(n_grains, *grid_shape)``."""
    eta = np.asarray(eta, dtype=float)
    if eta.ndim < 2:
        raise ValueError(f"eta must be stacked as (n_grains, *grid_shape), got shape {eta.shape}")
    return np.asarray(np.clip(eta.sum(axis=0), 0.0, 1.0))


def _check(
    phi: FloatArray, film: BoolArray, solid_mask: BoolArray | None, values: tuple[float, float]
) -> BoolArray:
    if film.shape != phi.shape:
        raise ValueError(f"film mask shape {film.shape} != grid shape {phi.shape}")
    film_value, pore_value = values
    if not (film_value > 0 and pore_value > 0 and np.isfinite(film_value + pore_value)):
        raise ValueError(
            f"film_value and pore_value must be finite and > 0, got {film_value}, {pore_value}"
        )
    if solid_mask is None:
        return np.zeros(phi.shape, dtype=bool)
    if solid_mask.shape != phi.shape:
        raise ValueError(f"solid mask shape {solid_mask.shape} != grid shape {phi.shape}")
    return np.asarray(solid_mask, dtype=bool)


def connected_map(
    eta: FloatArray,
    film: BoolArray,
    film_value: float,
    pore_value: float,
    solid_mask: BoolArray | None = None,
    criterion: float = 0.1,
) -> FloatArray:
    """κ_c in which every interface cell exchanges solute with the pore and the film.

    With φ = Σ η (clipped), S the solid mask and F the film mask::

        κ_c = film_value                           in F
            = pore_value                           outside S ∪ F where φ < ½
            = film_value · [2 (1 - φ)]²            outside S ∪ F where φ ≥ ½
            = film_value · min(1, φ / criterion)²  in S outside F

    Parameters
    ----------
    eta : phase fields, shape ``(n_grains, *grid_shape)``
    film : contact film mask (union of all contacts)
    film_value, pore_value : κ_c in the film and in the pore [any diffusivity unit]
    solid_mask : non-dissolving solids (plate, walls), or None
    criterion : η_criterion of the contact (0 < criterion < 1)

    Returns
    -------
    κ_c, shape ``grid_shape``; > 0 wherever 0 < φ < 1 or in F.
    """
    if not 0.0 < criterion < 1.0:
        raise ValueError(f"criterion must be in (0, 1), got {criterion}")
    phi = solid_fraction(eta)
    solid = _check(phi, film, solid_mask, (film_value, pore_value))
    fluid_side = np.where(phi < 0.5, pore_value, film_value * (2.0 * (1.0 - phi)) ** 2)
    in_solid = film_value * np.minimum(1.0, phi / criterion) ** 2
    kappa = np.where(solid, in_solid, fluid_side)
    return np.asarray(np.where(film, film_value, kappa))


def legacy_map(
    eta: FloatArray,
    film: BoolArray,
    film_value: float,
    pore_value: float,
    solid_mask: BoolArray | None = None,
    pore_threshold: float = 0.5,
) -> FloatArray:
    """pfdem ≤ 0.1: ``pore_value`` where φ < ``pore_threshold`` outside S, ``film_value`` in F,
    0 elsewhere (grain bulk and grain half of the interface, solids outside the film)."""
    phi = solid_fraction(eta)
    solid = _check(phi, film, solid_mask, (film_value, pore_value))
    kappa = np.where(film, film_value, 0.0)
    return np.asarray(np.where((phi < pore_threshold) & ~solid & ~film, pore_value, kappa))


def authors_map(
    eta: FloatArray,
    film: BoolArray,
    film_value: float,
    pore_value: float,
    solid_mask: BoolArray | None = None,
    criterion: float = 0.1,
    dilation_cells: int = 2,
) -> FloatArray:
    """The reference code's map (MY_PFDEM_1G_2D, REFERENCE §3).

    Pore ``P = {φ < criterion} \\ S``; the union ``P ∪ F`` dilated by a square block of
    ``2 dilation_cells + 1`` cells is at ``film_value``, ``P`` itself at ``pore_value``, every
    other cell 0. Pair it with :func:`push_out_stranded` at each coupling, as the reference.
    """
    if dilation_cells < 0:
        raise ValueError(f"dilation_cells must be >= 0, got {dilation_cells}")
    phi = solid_fraction(eta)
    solid = _check(phi, film, solid_mask, (film_value, pore_value))
    pore = (phi < criterion) & ~solid
    block = np.ones((2 * dilation_cells + 1,) * phi.ndim, dtype=bool)
    dilated = ndimage.binary_dilation(pore | film, structure=block)
    kappa = np.where(dilated, film_value, 0.0)
    return np.asarray(np.where(pore & ~film, pore_value, kappa))


def exchange_floor(coupling_interval: float, cell_size: float = 1.0) -> float:
    """κ_c below which a cell is non-diffusive over one coupling interval: Δx² / Δt_c.

    A cell of κ_c < Δx²/Δt_c exchanges less than its own content with a neighbour within Δt_c
    (diffusion time Δx²/κ_c longer than the interval). Units: ``cell_size`` and
    ``coupling_interval`` in the units of the map (internal: Δx = 1).
    """
    if not (coupling_interval > 0 and np.isfinite(coupling_interval)):
        raise ValueError(f"coupling_interval must be finite and > 0, got {coupling_interval}")
    return float(cell_size**2 / coupling_interval)


def non_diffusive(diffusivity: FloatArray, floor: float = 0.0) -> BoolArray:
    """Cells of κ_c = 0 or κ_c < ``floor`` (:func:`exchange_floor`; 0 = exactly zero only)."""
    diffusivity = np.asarray(diffusivity, dtype=float)
    return np.asarray((diffusivity <= 0) | (diffusivity < floor))


def stranded_excess(
    c: FloatArray,
    diffusivity: FloatArray,
    volumes: FloatArray,
    reference: float = 1.0,
    floor: float = 0.0,
) -> float:
    """Σ V |c - reference| over the non-diffusive cells (κ_c = 0 or < ``floor``)."""
    dead = non_diffusive(diffusivity, floor)
    return float(np.sum(np.abs(c[dead] - reference) * np.broadcast_to(volumes, c.shape)[dead]))


@dataclass(frozen=True)
class StrandedSplit:
    """Solute Σ V |c - reference| in non-diffusive cells at a coupling, before the push-out.

    Attributes
    ----------
    trapped : in cells that were non-diffusive in the previous map, i.e. through the whole
        last interval (put there by dissolution or precipitation in those cells; the push-out
        frees it, or the new map does when the cell became diffusive)
    displaced : in cells diffusive in the previous map and non-diffusive in the new one (the
        rigid move of η put solid over fluid that kept its c); the push-out returns it at once
    stranded : in the new map's non-diffusive cells, what the push-out moves
        (:func:`stranded_excess` of the new map)
    total : Σ V |c - reference| over all cells (the denominator of the fractions)
    """

    trapped: float
    displaced: float
    stranded: float
    total: float

    @property
    def stranded_fraction(self) -> float:
        return self.stranded / self.total if self.total > 0 else 0.0

    @property
    def trapped_fraction(self) -> float:
        return self.trapped / self.total if self.total > 0 else 0.0

    @property
    def displaced_fraction(self) -> float:
        return self.displaced / self.total if self.total > 0 else 0.0


def stranded_split(
    c: FloatArray,
    previous: FloatArray,
    current: FloatArray,
    volumes: FloatArray,
    reference: float = 1.0,
    floor: float = 0.0,
) -> StrandedSplit:
    """Trapped, displaced and stranded solute at a coupling (:class:`StrandedSplit`).

    Parameters
    ----------
    c : concentration before the push-out
    previous, current : κ_c maps of the last interval and of the new coupling
    volumes : cell volumes (grid shape, or broadcastable to it)
    reference : c_eq in the unit of ``c``
    floor : κ_c under which a cell counts as non-diffusive (:func:`exchange_floor`)
    """
    excess = np.abs(np.asarray(c, dtype=float) - reference) * np.broadcast_to(volumes, c.shape)
    was_dead = non_diffusive(previous, floor)
    now_dead = non_diffusive(current, floor)
    return StrandedSplit(
        trapped=float(excess[was_dead].sum()),
        displaced=float(excess[now_dead & ~was_dead].sum()),
        stranded=float(excess[now_dead].sum()),
        total=float(excess.sum()),
    )


def nearest_diffusive(dead: BoolArray) -> NDArray[np.int64]:
    """Flat index of the nearest cell outside ``dead`` (Euclidean, in cells) for every cell of
    ``dead``, in the order of ``dead``'s flat cells; ``dead`` must leave some cell out."""
    nearest = ndimage.distance_transform_edt(dead, return_distances=False, return_indices=True)
    return np.asarray(
        np.ravel_multi_index(tuple(axis[dead] for axis in nearest), dead.shape), dtype=np.int64
    )


def exchange_redirect(
    diffusivity: FloatArray, volumes: FloatArray, floor: float = 0.0
) -> SourceRedirect | None:
    """Each non-diffusive cell (κ_c = 0 or < ``floor``) exchanging through its nearest
    diffusive cell (:class:`~pfdem.phasefield.redirect.SourceRedirect`, for
    :meth:`~pfdem.phasefield.model.PhaseFieldModel.set_exchange_targets`); None when no cell
    or every cell is non-diffusive."""
    dead = non_diffusive(diffusivity, floor)
    if not dead.any() or dead.all():
        return None
    volumes = np.broadcast_to(np.asarray(volumes, dtype=float), dead.shape)
    return SourceRedirect.build(np.flatnonzero(dead), nearest_diffusive(dead), volumes)


def push_out_stranded(
    c: FloatArray,
    diffusivity: FloatArray,
    volumes: FloatArray,
    reference: float = 1.0,
    floor: float = 0.0,
) -> FloatArray:
    """Move the excess (or deficit) ``V (c - reference)`` of every non-diffusive cell (κ_c = 0
    or < ``floor``) to its nearest diffusive cell (Euclidean, in cells) and reset it to
    ``reference``.

    Σ V c is unchanged (to round-off). When no cell is diffusive, ``c`` is returned unchanged.

    Parameters
    ----------
    c : concentration, grid shape
    diffusivity : κ_c map, grid shape
    volumes : cell volumes (grid shape, or broadcastable to it)
    reference : the value stranded cells are reset to (c_eq in the unit of ``c``)
    floor : κ_c under which a cell counts as non-diffusive (:func:`exchange_floor`)
    """
    c = np.asarray(c, dtype=float)
    dead = non_diffusive(diffusivity, floor)
    if not dead.any() or dead.all():
        return c.copy()
    volumes = np.broadcast_to(np.asarray(volumes, dtype=float), c.shape)
    target = nearest_diffusive(dead)
    moved = np.zeros(c.size)
    np.add.at(moved, target, (c[dead] - reference) * volumes[dead])
    out = c.ravel().copy()
    out += moved / volumes.ravel()
    out[dead.ravel()] = reference
    return out.reshape(c.shape)


@dataclass(frozen=True)
class DiffusivityMapRule:
    """A named map and how the coupling treats the solute it cannot reach.

    Attributes
    ----------
    build : the map function
    push_out : solute in non-diffusive cells is moved to the nearest diffusive cell at each
        coupling (:func:`push_out_stranded`)
    effective_floor : non-diffusive includes κ_c < Δx²/Δt_c (:func:`exchange_floor`), not only
        κ_c = 0 (the connected map's graded band; the other maps have no such values)
    redirect : between couplings each non-diffusive cell exchanges through its nearest
        diffusive cell at every step (:func:`exchange_redirect`), so nothing is trapped within
        an interval; the legacy and authors' variants keep the reference code's cut-off cells
    phase_continued_at_walls : the rigid move continues η across the domain walls
        (``move_phase_map(outside="nearest")``) instead of filling zeros, so a phase field that
        reaches a wall (the plate's bottom) keeps its value there; the legacy and authors'
        variants keep the zero fill of the reference code
    description : one line for the docs
    """

    build: Callable[..., FloatArray]
    push_out: bool
    effective_floor: bool
    redirect: bool
    phase_continued_at_walls: bool
    description: str


DIFFUSIVITY_MAPS: dict[str, DiffusivityMapRule] = {
    "connected": DiffusivityMapRule(
        build=connected_map,
        push_out=True,
        effective_floor=True,
        redirect=True,
        phase_continued_at_walls=True,
        description=(
            "every interface cell exchanges (graded band, cut-off cells through their nearest "
            "diffusive cell), nothing trapped"
        ),
    ),
    "legacy": DiffusivityMapRule(
        build=legacy_map,
        push_out=False,
        effective_floor=False,
        redirect=False,
        phase_continued_at_walls=False,
        description="pore η < ½ outside solids, film in the contact, 0 elsewhere",
    ),
    "authors": DiffusivityMapRule(
        build=authors_map,
        push_out=True,
        effective_floor=False,
        redirect=False,
        phase_continued_at_walls=False,
        description="reference code: pore η < 0.1, dilated by 2 cells, push-out",
    ),
}
"""The κ_c maps by config name (``grain_on_plate.diffusivity_map``)."""


def install_map(
    model: PhaseFieldModel, name: str, diffusivity: FloatArray, floor: float = 0.0
) -> None:
    """Give ``model`` the κ_c map ``diffusivity`` of the rule ``name``: its stranded solute
    pushed out first (``push_out``), then the map, then the exchange targets of its
    non-diffusive cells until the next call (``redirect``); ``floor`` as in
    :func:`non_diffusive`, in the map's unit.

    With ``redirect`` the solver gets κ_c = 0 in the non-diffusive cells: such a cell
    exchanges through its target only, not also by its sub-floor diffusion (which let the
    cells just below the floor fill from their neighbours within an interval and hold 1.6-2.5 %
    of the excess at the next coupling, grain_on_plate example at k_prec/k_diss = 16)."""
    rule = DIFFUSIVITY_MAPS[name]
    if rule.push_out:
        model.c = push_out_stranded(model.c, diffusivity, model.grid.cell_volumes, floor=floor)
    if rule.redirect:
        diffusivity = np.where(non_diffusive(diffusivity, floor), 0.0, diffusivity)
    model.set_diffusivity(diffusivity)
    install_exchange_targets(model, name, floor)


def install_exchange_targets(model: PhaseFieldModel, name: str, floor: float = 0.0) -> None:
    """Rules with ``redirect``: the non-diffusive cells of the model's κ_c map exchange
    through their nearest diffusive cells (:func:`exchange_redirect`); a resumed run calls it
    alone (the map and the push-out are in its checkpoint)."""
    if DIFFUSIVITY_MAPS[name].redirect:
        redirect = exchange_redirect(model.diffusivity, model.grid.cell_volumes, floor)
        model.set_exchange_targets(redirect)


def build_diffusivity_map(
    name: str,
    eta: FloatArray,
    film: BoolArray,
    film_value: float,
    pore_value: float,
    solid_mask: BoolArray | None = None,
    criterion: float = 0.1,
) -> FloatArray:
    """The map registered as ``name`` in :data:`DIFFUSIVITY_MAPS` (common arguments only)."""
    if name not in DIFFUSIVITY_MAPS:
        raise ValueError(f"diffusivity map {name!r} unknown; valid: {', '.join(DIFFUSIVITY_MAPS)}")
    if name == "legacy":
        return legacy_map(eta, film, film_value, pore_value, solid_mask)
    return DIFFUSIVITY_MAPS[name].build(eta, film, film_value, pore_value, solid_mask, criterion)
