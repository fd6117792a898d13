"""The compiled zone masks and κ_c map against their NumPy definitions."""

from __future__ import annotations

import numpy as np

from pfdem.scenarios.indentation.zones import IndentationCells, build_zones, diffusivity_map

MASKS = ("material", "film", "indenter", "tube", "well")


def reference_masks(cells: IndentationCells, film_start: np.ndarray) -> dict[str, np.ndarray]:
    """The zones as broadcast comparisons (the module doc's definitions)."""
    nr, nz = cells.shape
    rows = np.arange(nz)[None, :]
    under = np.arange(nr)[:, None] < cells.radius
    start = np.zeros(nr, dtype=np.int64)
    start[: cells.radius] = film_start
    start = start[:, None]
    well = np.broadcast_to(rows >= cells.well_start, (nr, nz))
    film = under & (rows >= start) & (rows < start + cells.film) & ~well
    indenter = under & (rows >= start + cells.film) & ~well
    tube = ~under & ~well
    material = ~(film | indenter | tube | well)
    return dict(zip(MASKS, (material, film, indenter, tube, np.array(well)), strict=True))


def test_masks_and_map_match_their_definitions():
    rng = np.random.default_rng(0)
    for _ in range(100):
        cells = IndentationCells(
            radius=int(rng.integers(1, 30)),
            tube=int(rng.integers(0, 10)),
            film=int(rng.integers(1, 12)),
            well=int(rng.integers(0, 6)),
            material=int(rng.integers(1, 20)),
            indenter_height=int(rng.integers(1, 15)),
        )
        start = rng.integers(-3, cells.shape[1] + 3, cells.radius).astype(np.int64)
        zones = build_zones(cells, start)
        expected = reference_masks(cells, start)
        for name in MASKS:
            got = getattr(zones, name)
            assert got.dtype == np.bool_ and got.flags.writeable
            np.testing.assert_array_equal(got, expected[name], err_msg=name)
        kappa = diffusivity_map(zones, 3e-3, 100.0)
        reference = np.zeros(cells.shape)
        reference[zones.film] = 3e-3
        reference[zones.tube | zones.well] = 100.0 * 3e-3
        np.testing.assert_array_equal(kappa, reference)
