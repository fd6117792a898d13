"""κ_c maps from phase fields and masks; push-out of stranded solute; face-averaging rules."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.csgraph as csgraph

from pfdem.coupling.dem_to_pf import contact_zone
from pfdem.coupling.diffusivity_map import (
    DIFFUSIVITY_MAPS,
    authors_map,
    build_diffusivity_map,
    connected_map,
    exchange_floor,
    legacy_map,
    non_diffusive,
    push_out_stranded,
    solid_fraction,
    stranded_excess,
    stranded_split,
)
from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix
from pfdem.phasefield.free_energy import equilibrium_profile

FILM, PORE = 1.0, 100.0


def disc_on_plate(
    n: int = 48, radius: float = 14.0, plate_top: int = 12, depth: float = 3.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """η of a tanh disc (6-cell interface) overlapping a plate; plate mask; contact zone."""
    i, j = np.indices((n, n), dtype=float) + 0.5
    r = np.hypot(i - n / 2, j - (plate_top + radius - depth))
    eta = equilibrium_profile(r - radius, 36 / 9.86, 1.0)[None]
    plate = np.zeros((n, n), dtype=bool)
    plate[:, :plate_top] = True
    return eta, plate, contact_zone(eta[0], plate, 0.1)


def connected_to_pore(kappa: np.ndarray, pore: np.ndarray) -> np.ndarray:
    """Cells joined to a pore cell by faces of non-zero harmonic transmissibility."""
    grid = Grid(kappa.shape)
    k = diffusion_matrix(grid, kappa)
    _, labels = csgraph.connected_components(abs(k) > 0, directed=False)
    flat = labels.reshape(kappa.shape)
    return np.isin(flat, np.unique(flat[pore]))


def test_solid_fraction_sums_and_clips():
    eta = np.stack([np.full((3, 3), 0.7), np.full((3, 3), 0.6)])
    assert np.all(solid_fraction(eta) == 1.0)
    with pytest.raises(ValueError, match="stacked"):
        solid_fraction(np.zeros(3))


def test_connected_map_reaches_every_interface_cell():
    eta, plate, zone = disc_on_plate()
    kappa = connected_map(eta, zone, FILM, PORE, plate, 0.1)
    phi = eta[0]
    interface = (phi > 1e-6) & (phi < 1 - 1e-6)
    assert np.all(kappa[interface] > 0)
    pore = (phi < 0.5) & ~plate
    reached = connected_to_pore(kappa, pore)
    assert np.all(reached[interface])
    assert np.all(kappa[zone] == FILM)
    assert np.all(kappa[pore & (phi < 0.5)] == PORE)
    # the grading is bounded by the film value off the pore
    assert np.all(kappa[~pore] <= FILM)


def test_legacy_map_cuts_off_the_grain_half_of_the_interface():
    eta, plate, zone = disc_on_plate()
    kappa = legacy_map(eta, zone, FILM, PORE, plate)
    phi = eta[0]
    assert np.all(kappa[(phi >= 0.5) & ~plate] == 0.0)
    assert np.all(kappa[plate & ~zone] == 0.0)
    interface = (phi > 1e-3) & (phi < 1 - 1e-3)
    reached = connected_to_pore(kappa, (phi < 0.5) & ~plate)
    assert not np.all(reached[interface])  # the defect the connected map removes


def test_authors_map_dilates_pore_and_contact_by_two_cells():
    eta, plate, zone = disc_on_plate()
    kappa = authors_map(eta, zone, FILM, PORE, plate, 0.1, dilation_cells=2)
    phi = eta[0]
    pore = (phi < 0.1) & ~plate
    assert np.all(kappa[pore] == PORE)
    assert np.all(kappa[zone] == FILM)
    film_only = kappa == FILM
    # two plate rows below the contact are in the dilated map, a third is not
    column = eta.shape[1] // 2
    lowest = int(np.nonzero(zone[column])[0].min())
    assert film_only[column, lowest - 2] and kappa[column, lowest - 3] == 0.0
    assert kappa[column, 30] == 0.0  # the grain bulk


def test_build_by_name_and_unknown_name():
    eta, plate, zone = disc_on_plate()
    for name in DIFFUSIVITY_MAPS:
        kappa = build_diffusivity_map(name, eta, zone, FILM, PORE, plate, 0.1)
        assert kappa.shape == zone.shape and np.all(kappa >= 0)
    with pytest.raises(ValueError, match="unknown"):
        build_diffusivity_map("nope", eta, zone, FILM, PORE, plate)
    with pytest.raises(ValueError, match="> 0"):
        connected_map(eta, zone, 0.0, PORE, plate)


def test_multi_grain_contact_film_between_two_grains():
    n = 40
    i, j = np.indices((n, n), dtype=float) + 0.5
    eta = np.stack(
        [
            equilibrium_profile(np.hypot(i - 12.0, j - 20.0) - 9.0, 36 / 9.86, 1.0),
            equilibrium_profile(np.hypot(i - 28.0, j - 20.0) - 9.0, 36 / 9.86, 1.0),
        ]
    )
    film = contact_zone(eta[0], eta[1], 0.1)
    assert film.any()
    kappa = connected_map(eta, film, FILM, PORE, None, 0.1)
    assert np.all(kappa[film] == FILM)
    phi = solid_fraction(eta)
    interface = (phi > 1e-6) & (phi < 1 - 1e-6)
    assert np.all(connected_to_pore(kappa, phi < 0.5)[interface])


def test_push_out_conserves_and_empties_dead_cells():
    rng = np.random.default_rng(3)
    c = 1.0 + rng.normal(0, 0.2, (20, 20))
    kappa = np.zeros((20, 20))
    kappa[5:15, 5:15] = 1.0
    volumes = Grid((20, 20), 1.0, "axisymmetric").cell_volumes
    out = push_out_stranded(c, kappa, volumes)
    assert np.sum(out * volumes) == pytest.approx(np.sum(c * volumes), rel=1e-14)
    assert np.all(out[kappa == 0] == 1.0)
    assert stranded_excess(out, kappa, volumes) == 0.0
    assert stranded_excess(c, kappa, volumes) > 0.0
    # a corner cell's excess lands on the nearest diffusive cell
    c2 = np.ones((20, 20))
    c2[0, 0] = 2.0
    out2 = push_out_stranded(c2, kappa, np.ones((20, 20)))
    assert out2[5, 5] == pytest.approx(2.0) and np.sum(out2) == pytest.approx(400.0 + 1.0)


def test_exchange_floor_and_effectively_non_diffusive_cells():
    assert exchange_floor(0.25) == pytest.approx(4.0)
    assert exchange_floor(8.0, cell_size=2.0) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="coupling_interval"):
        exchange_floor(0.0)
    kappa = np.array([0.0, 1e-20, 0.3, 0.5, 2.0])
    np.testing.assert_array_equal(non_diffusive(kappa), [True, False, False, False, False])
    np.testing.assert_array_equal(non_diffusive(kappa, 0.5), [True, True, True, False, False])


def test_push_out_with_a_floor_empties_the_band_cells_of_negligible_kappa():
    # the connected map's grain side: κ_c = D_f [2(1 - φ)]² reaches 1e-20 D_f, never 0
    eta, plate, zone = disc_on_plate()
    kappa = connected_map(eta, zone, FILM, PORE, plate, 0.1)
    rng = np.random.default_rng(5)
    c = 1.0 + rng.normal(0, 0.1, kappa.shape)
    volumes = np.ones(kappa.shape)
    floor = 1e-3 * FILM
    band = (kappa > 0) & (kappa < floor)
    assert band.any() and not (kappa <= 0).any()
    assert np.allclose(push_out_stranded(c, kappa, volumes), c)  # κ_c = 0 only: untouched
    out = push_out_stranded(c, kappa, volumes, floor=floor)
    assert np.all(out[band] == 1.0) and stranded_excess(out, kappa, volumes, floor=floor) == 0.0
    assert np.sum(out) == pytest.approx(np.sum(c), rel=1e-14)
    assert np.all(out[kappa >= floor] != 1.0)  # diffusive cells keep their own and gain


def test_stranded_split_separates_trapped_from_displaced_solute():
    previous = np.array([1.0, 0.0, 0.0, 1.0, 1.0])
    current = np.array([1.0, 0.0, 1.0, 0.0, 1.0])
    c = np.array([1.5, 1.2, 0.7, 1.1, 1.0])
    split = stranded_split(c, previous, current, np.ones(5))
    # cells 1 and 2 sat in κ_c = 0 through the interval (cell 2 is diffusive again now);
    # cell 3 was diffusive and is cut off by the new map: displaced, pushed out at once
    assert split.trapped == pytest.approx(0.2 + 0.3)
    assert split.displaced == pytest.approx(0.1)
    assert split.total == pytest.approx(0.5 + 0.2 + 0.3 + 0.1)
    assert split.trapped_fraction == pytest.approx(0.5 / 1.1)
    assert split.displaced_fraction == pytest.approx(0.1 / 1.1)
    # stranded: what the push-out moves, the new map's non-diffusive cells 1 and 3
    assert split.stranded == pytest.approx(0.2 + 0.1)
    assert split.stranded == pytest.approx(stranded_excess(c, current, np.ones(5)))
    assert split.stranded_fraction == pytest.approx(0.3 / 1.1)
    assert stranded_split(np.ones(5), previous, current, np.ones(5)).trapped_fraction == 0.0
    # a floor makes the weak cell 4 (κ_c = 0.5 < 0.6) non-diffusive in both maps: trapped
    weak = np.array([1.0, 0.0, 0.0, 1.0, 0.5])
    c[4] = 1.4
    assert stranded_split(c, weak, weak, np.ones(5), floor=0.6).trapped == pytest.approx(0.9)


@pytest.mark.parametrize("face_mean", ["harmonic", "arithmetic"])
def test_face_means_keep_the_matrix_conservative(face_mean):
    grid = Grid((6, 5))
    kappa = np.zeros(grid.shape)
    kappa[:3] = 2.0
    k = diffusion_matrix(grid, kappa, face_mean=face_mean).toarray()
    assert np.allclose(k, k.T) and np.allclose(k.sum(axis=0), 0.0)
    # the face between a diffusive and a dead cell: 0 (harmonic) or half (arithmetic)
    a, b = np.ravel_multi_index((2, 0), grid.shape), np.ravel_multi_index((3, 0), grid.shape)
    assert k[a, b] == (0.0 if face_mean == "harmonic" else pytest.approx(1.0))
    solver = make_diffusion_solver("lu", grid, face_mean=face_mean)
    assert solver.face_mean == face_mean
    with pytest.raises(ValueError, match="face_mean"):
        diffusion_matrix(grid, kappa, face_mean="geometric")
    with pytest.raises(ValueError, match="face_mean"):
        make_diffusion_solver("lu", grid, face_mean="geometric")
