"""Packing walls: a grain's DEM overlap with a wall stays inside the grid, or the run stops.

Issue 9: at Δx = R̄/62.5 grains on the floor crossed it. The DEM's elastic overlap with a wall
is set by the contact law (k_n = 2σ/(f π R̄)), in metres, whatever the cell size, while the
walls of the grid were 2w + 2 cells thick: at a fine grid the overlap was deeper than the
floor, the grain's box was clipped at the grid's edge and its η reached the bottom row.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfdem.config import load_config
from pfdem.dem import regular_polygon
from pfdem.scenarios.packing.box import overlap_reserve_m, wall_cells
from pfdem.scenarios.packing.scenario import Packing, PackingDEMError

QUIET = ["output.figures=false", "output.vtk=false", "output.progress=false"]
W_CELLS = 4  # interface_width_cells of examples/packing.toml


def one_disc(tmp_path, examples_dir, radius_m, width_m, extra=()):  # type: ignore[no-untyped-def]
    """One disc resting on the floor of a box of inner width ``width_m``, Δx = 1 µm."""
    disc = regular_polygon(24, radius_m, center=(0.5 * width_m, radius_m)).vertices
    path = tmp_path / "disc.csv"
    path.write_text("grain,x_m,y_m\n" + "".join(f"g,{float(x)!r},{float(y)!r}\n" for x, y in disc))
    return load_config(
        examples_dir / "packing.toml",
        [*QUIET, "packing.source=file", f"packing.grains_file={path}",
         f"packing.box_width_m={width_m}", "packing.cell_size_m=1e-6", *extra],
    )  # fmt: skip


def floor_depth_m(scenario: Packing) -> float:
    """Depth of the grain's DEM outline into the floor (m) at the last coupling."""
    frame = scenario.dem_frame
    assert frame is not None
    floor_top = scenario.wall_cells * scenario.s.cell_size_m
    return floor_top - float(frame.vertices_m[: frame.vertex_counts[0], 1].min())


def test_a_deep_wall_overlap_stays_inside_the_grid(tmp_path, examples_dir):
    # f = 0.15: the disc (R = 30 µm, carrying σ·W·t) sinks ~14 µm into the floor, deeper than
    # 2w + 2 = 10 cells of 1 µm
    config = one_disc(tmp_path, examples_dir, 30e-6, 80e-6, ["packing.dem_overlap_fraction=0.15"])
    scenario = Packing(config)
    total = float(scenario.model.eta.sum())
    scenario.couple()
    depth = floor_depth_m(scenario)
    assert depth > (2 * W_CELLS + 2) * 1e-6  # the case of the bug
    assert scenario.wall_cells * 1e-6 >= depth + W_CELLS * 1e-6  # the grid holds it
    eta = scenario.model.eta.sum(axis=0)
    assert eta[:, 0].max() < 1e-2  # no grain at the grid's bottom row
    assert float(scenario.model.eta.sum()) == pytest.approx(total, rel=1e-3)  # nothing clipped


def test_overlap_reserve_is_the_segment_depth_of_the_largest_expected_force():
    radius = 50e-6
    depth = overlap_reserve_m(0.01, radius)
    # circular segment of depth h: area R² acos(1 - h/R) - (R - h) √(2Rh - h²)
    area = radius**2 * math.acos(1 - depth / radius) - (radius - depth) * math.sqrt(
        2 * radius * depth - depth**2
    )
    assert area == pytest.approx(8 * 0.01 * math.pi * radius**2, rel=1e-9)
    assert overlap_reserve_m(0.19, radius) == pytest.approx(radius)  # capped at the radius
    assert wall_cells(4, 3.125e-6, depth) == 10  # R̄/16: 2w + 2, the grids measured before
    assert wall_cells(4, 0.8e-6, depth) == math.ceil(depth / 0.8e-6) + 5


def test_a_grain_pushed_beyond_the_wall_reserve_stops_the_run(tmp_path, examples_dir):
    # one small disc (R = 10 µm) carries the piston of a box 40 diameters wide: 40 × the force
    # σ·2R̄·t the walls are sized for, far beyond the reserve's 8 ×
    config = one_disc(tmp_path, examples_dir, 10e-6, 800e-6)
    scenario = Packing(config)
    with pytest.raises(PackingDEMError, match=r"grain 0 .*floor") as info:
        scenario.couple()
    assert info.value.status == "WALL_PENETRATION"
    assert "dem_overlap_fraction" in str(info.value)
    assert np.all(scenario.model.eta[:, :, 0] == 0.0)  # stopped before the phase maps moved
