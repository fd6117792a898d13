"""Indentation scenario: zones, bad geometry, and a short run's measures."""

from __future__ import annotations

import numpy as np
import pytest

import pfdem
from conftest import crash_and_resume
from pfdem.config import ConfigError, load_config
from pfdem.phasefield.activity import solid_activity
from pfdem.phasefield.front import front_positions, front_positions_array
from pfdem.scenarios.indentation.config import paper_label_to_si
from pfdem.scenarios.indentation.kernels import (
    activity_with_control,
    bands_and_activity,
    film_start_update,
    lowest_front,
    reset_well,
)
from pfdem.scenarios.indentation.scenario import Indentation, regime
from pfdem.scenarios.indentation.zones import (
    IndentationCells,
    activity_map,
    build_zones,
    diffusivity_map,
    film_start_rows,
)

SHORT = [
    "run.end_time_s=43200",
    "output.figures=false",
    "output.vtk=false",
    "output.progress=false",
]


def test_zones_partition_the_grid():
    cells = IndentationCells(radius=40, tube=6, film=8, well=3, material=12, indenter_height=8)
    front = np.full(cells.shape[0], 12.0)
    start = film_start_rows(cells, front)
    zones = build_zones(cells, start)
    masks = [zones.material, zones.film, zones.indenter, zones.tube, zones.well]
    total = sum(m.astype(int) for m in masks)
    assert np.all(total == 1)
    assert zones.film[:40].sum(axis=1).tolist() == [8] * 40
    assert not zones.film[40:].any() and zones.tube[40:, : cells.well_start].all()
    assert zones.well[:, cells.well_start :].all()
    d = diffusivity_map(zones, 2.0, 100.0)
    assert set(np.unique(d)) == {0.0, 2.0, 200.0}
    assert np.all(d[zones.material | zones.indenter] == 0)


def test_band_moves_only_past_hysteresis():
    cells = IndentationCells(radius=10, tube=2, film=6, well=2, material=10, indenter_height=6)
    front = np.full(12, 10.0)
    start = film_start_rows(cells, front)
    assert np.array_equal(film_start_rows(cells, front - 0.9, start), start)
    moved = film_start_rows(cells, front - 1.6, start)
    assert np.all(moved == start - 2)


def test_front_control_raises_activity_where_front_lags():
    cells = IndentationCells(radius=10, tube=2, film=6, well=2, material=10, indenter_height=6)
    front = np.full(12, 10.0)
    front[0] = 10.5  # the centre lags (less dissolved)
    zones = build_zones(cells, film_start_rows(cells, front))
    a_s = activity_map(cells, zones, 2.0, front, control_per_cell=0.2)
    assert a_s[0, 10] > 2.0 > a_s[5, 10] >= 1.0
    assert np.all(a_s[10:, :] == 1.0) and np.all(a_s[:, -1] == 1.0)


def test_compiled_bookkeeping_matches_the_array_versions(examples_dir):
    """a_s with front control, sat_well and sat_film, and the front positions: the compiled
    passes of each step against the array versions, on a state 60 steps into the main job
    (rough front: front control active; a band that has moved)."""
    scenario = Indentation(load_config(examples_dir / "indentation.toml"))
    model = scenario.model
    for _ in range(60):
        dt = model.suggest_dt()
        scenario.before_step(dt)
        model.step(dt)
        scenario.after_step()
    eta = model.eta[0]
    np.testing.assert_array_equal(
        front_positions(eta, axis=1), front_positions_array(np.moveaxis(eta, 1, -1))
    )
    np.testing.assert_array_equal(
        front_positions(eta, axis=0), front_positions_array(np.moveaxis(eta, 0, -1))
    )
    scenario._update_maps()
    reference = activity_map(
        scenario.cells,
        scenario.zones,
        scenario.applied_activity,
        scenario.front,
        scenario.control_per_cell,
    )
    assert np.ptp(reference[scenario.zones.film]) > 0  # the control is acting
    np.testing.assert_allclose(model.solid_activity, reference, rtol=1e-14)
    start = scenario.zones.film_start
    seen = set()
    for shift in (0.0, 0.9, -0.9, 1.2, -1.7):
        front = scenario.front + shift
        expected = film_start_rows(scenario.cells, front, start)
        got = film_start_update(front, start, scenario.cells.film, scenario.cells.well_start, 1.0)
        np.testing.assert_array_equal(got, expected)
        # the one-call version of the step: the same bands, a_s on them, and whether they moved
        cells, grid_shape = scenario.cells, scenario.grid.shape
        args = (scenario.applied_activity, scenario.control_per_cell)
        bands, changed, a_s = bands_and_activity(
            front, start, grid_shape, cells.film, cells.well_start, 1.0, *args
        )
        np.testing.assert_array_equal(bands, expected)
        assert changed == (not np.array_equal(expected, start))
        seen.add(changed)
        separate = activity_with_control(
            grid_shape, cells.radius, cells.film, cells.well_start, expected, front, *args
        )
        np.testing.assert_array_equal(a_s, separate)
    assert seen == {False, True}  # bands kept and moved
    scenario.after_step()
    assert scenario.sat_well_now == pytest.approx(scenario.well_saturation(), rel=1e-12)
    assert scenario.sat_film_now == pytest.approx(scenario.film_saturation(), rel=1e-12)
    # the series row's measures: NumPy's values to the last bit (series.csv unchanged)
    radius = scenario.cells.radius
    volumes = scenario.grid.cell_volumes
    under = scenario.front[:radius]
    height, crossing_mean, roughness = scenario._front_measures()
    assert height == float(np.sum((eta[:radius] * volumes[:radius]).ravel())) / float(
        volumes[:radius, 0].sum()
    )
    assert crossing_mean == float(np.nanmean(under))
    assert roughness == float(np.nanstd(under))
    top = scenario.cells.well_start
    c = model.c.copy()
    expected_removed = float(((c[:, top:] - 1.0) * volumes[:, top:]).ravel().sum())
    assert reset_well(c, volumes, top) == expected_removed != 0.0
    assert np.all(c[:, top:] == 1.0) and np.array_equal(c[:, :top], model.c[:, :top])
    beta = model.params.beta
    assert model.conserved_mass() == float(
        np.sum((model.c + beta * model.eta.sum(axis=0)) * volumes)
    )


def test_front_positions_compiled_edge_columns():
    """No solid: NaN; fully solid: the far face; a crossing: linear interpolation."""
    eta = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 0.7, 0.1], [0.2, 0.9, 0.3]])
    expected = front_positions_array(eta)
    got = front_positions(eta, axis=1)
    np.testing.assert_array_equal(got, expected)
    assert np.isnan(got[0]) and got[1] == 3.0 and got[2] == pytest.approx(1.5 + 0.2 / 0.6)


def test_lowest_front_is_nanmin():
    front = np.array([np.nan, 7.5, 3.25, np.nan, 1.0, 9.0])
    assert lowest_front(front, 4) == np.nanmin(front[:4]) == 3.25
    assert lowest_front(front, 6) == 1.0
    assert np.isnan(lowest_front(np.full(3, np.nan), 3))
    assert np.isnan(lowest_front(front, 0))


def test_regime_thresholds():
    assert regime(0.85) == "diffusion" and regime(0.1) == "dissolution" and regime(0.5) == "mixed"


def test_paper_label_conversion():
    assert paper_label_to_si(4e-14) == pytest.approx(4e-18)


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ("indentation.film_width_m=20e-6", "wider than the material"),
        ("indentation.tube_width_m=200e-6", "must be < the indenter radius"),
        ("indentation.cell_size_m=2e-6", "must hold the interface"),
        ("indentation.pressure_pa=0", r"pressure_pa = 0.0 .*> 0"),
        ("indentation.pressure_pa=-5e6", r"pressure_pa = -5000000.0 .*> 0"),
        ("indentation.well_depth_m=1e-7", "below one cell"),
        ("indentation.geometry=cylindrical", "one of 'axisymmetric', 'plane'"),
    ],
)
def test_bad_geometry_fails_on_load(examples_dir, override, pattern):
    with pytest.raises(ConfigError, match=pattern):
        load_config(examples_dir / "indentation.toml", [override])


def test_initial_state(examples_dir):
    config = load_config(examples_dir / "indentation.toml")
    scenario = Indentation(config)
    assert scenario.grid.shape == (215, 53)
    assert scenario.applied_activity == pytest.approx(2.337, abs=1e-3)
    assert scenario.applied_activity == pytest.approx(float(solid_activity(200e6, 2.2e-5, 623.0)))
    # film starts saturated at the loaded equilibrium, the rest at c_eq
    assert scenario.film_saturation() == pytest.approx(1.0, abs=0.05)
    assert scenario.well_saturation() == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("geometry", ["axisymmetric", "plane"])
def test_short_run_measures(examples_dir, tmp_path, geometry):
    result = pfdem.run(
        examples_dir / "indentation.toml",
        tmp_path / geometry,
        [*SHORT, f"indentation.geometry={geometry}"],
    )
    s = result.summary
    assert s["status"] == "completed" and s["stop_reason"] == "end_time reached"
    assert s["rate_m_per_s"] > 0 and s["rate_uncertainty_m_per_s"] >= 0
    assert s["rate_steady_detected"]
    assert s["sat_well_mean"] == pytest.approx(0.3, abs=0.05)  # steered to the target
    assert s["final_front_roughness_m"] < 2e-6  # front control keeps it flat (< 4 cells)
    assert 0.0 < s["sat_well_mean"] < 1.0 and 0.0 < s["sat_film_mean"] < 1.2
    assert s["regime"] in ("diffusion", "mixed", "dissolution")
    # evacuation removes solute: the balance counts it
    assert s["mass_balance_relative_error"] < 1e-9


def test_more_diffusive_film_is_faster_and_less_saturated(examples_dir, tmp_path):
    base = pfdem.run(examples_dir / "indentation.toml", tmp_path / "a", SHORT)
    fast = pfdem.run(
        examples_dir / "indentation.toml",
        tmp_path / "b",
        [*SHORT, "indentation.diffusivity_times_width_m3_per_s=4e-17"],
    )
    assert fast.summary["rate_m_per_s"] > 2 * base.summary["rate_m_per_s"]
    assert fast.summary["sat_film_mean"] < base.summary["sat_film_mean"]


def test_too_few_series_rows_is_rejected_on_load(examples_dir):
    with pytest.raises(ConfigError, match="steady-rate detection needs"):
        load_config(examples_dir / "indentation.toml", ["output.series_interval_s=100000"])
    with pytest.raises(ConfigError, match="leaves no room"):
        load_config(
            examples_dir / "indentation.toml",
            ["indentation.material_thickness_m=7.5e-6", "indentation.film_width_m=7.5e-6"],
        )


def test_interrupted_run_resumes_to_the_same_result(examples_dir, tmp_path, monkeypatch):
    reference, resumed = crash_and_resume(
        Indentation,
        examples_dir / "indentation.toml",
        [*SHORT, "output.checkpoint_interval_s=2000"],
        tmp_path,
        monkeypatch,
        crash_step=100,
    )
    for key in (
        "rate_m_per_s",
        "sat_well_mean",
        "sat_film_mean",
        "steps",
        "final_evacuation_period_s",
    ):
        assert resumed.summary[key] == reference.summary[key], key
