"""The tilt preflight: one bound, |e_d| <= 2h/3 (the travelling-wave range), for every scenario."""

from __future__ import annotations

import pytest

from pfdem.config import load_config
from pfdem.driver.preflight import check_config, tilt_estimate, tilt_warnings
from pfdem.phasefield.activity import solid_activity
from pfdem.phasefield.free_energy import selected_front_speed
from pfdem.phasefield.tilt import TRAVELLING_WAVE_LIMIT, largest_coupled_tilt
from pfdem.scenarios import scenario_class
from pfdem.scenarios.grain_on_plate.contact_load import initial_contact_activity
from pfdem.verification.tilt_range import front_departure


@pytest.mark.parametrize(
    ("tilt", "warns"), [(0.5, False), (0.66, False), (0.8, True), (-0.8, True)]
)
def test_planar_front_warns_beyond_two_thirds_of_the_barrier(examples_dir, tilt, warns):
    config = load_config(examples_dir / "planar_front.toml", [f"planar_front.tilt={tilt}"])
    warnings = tilt_warnings(config)
    assert bool(warnings) == warns
    if warns:
        assert f"planar_front.tilt = {tilt}" in warnings[0]
        assert "2h/3 = 0.6667" in warnings[0] and "barrier_height = 1.0" in warnings[0]


def test_the_bound_scales_with_the_barrier_height(examples_dir):
    overrides = ["planar_front.tilt=0.8", "phase_field.barrier_height=2.0"]
    assert tilt_warnings(load_config(examples_dir / "planar_front.toml", overrides)) == []


def test_indentation_estimate_names_the_keys_that_set_it(examples_dir):
    config = load_config(examples_dir / "indentation.toml", ["indentation.pressure_pa=1e8"])
    a_s = float(solid_activity(1e8, 2.2e-5, 623.0, 8.32))
    k = 0.015 * 1e-4 / 0.5e-6  # k_diss rescaled by kinetics_reference_cell_m / cell_size_m
    estimate, _ = tilt_estimate(config)
    assert estimate == pytest.approx(k * a_s)
    (warning,) = check_config(config)
    for text in (
        f"|e_d| = {k * a_s:.4g}",
        "chemistry.k_diss = 0.015",
        "k_prec = 0.0",
        "indentation.cell_size_m = 200",
        f"a_s,max = {a_s:.4g}",
        "indentation.pressure_pa = 100000000.0",
        "2h/3 = 0.6667",
    ):
        assert text in warning, text
    slow = ["indentation.pressure_pa=1e8", "chemistry.k_diss=1e-3"]
    assert tilt_warnings(load_config(examples_dir / "indentation.toml", slow)) == []


def test_precipitation_side_counts(examples_dir):
    # k_prec >> k_diss: the bound is k_prec (a_s,max - 1)
    assert largest_coupled_tilt(0.1, 10.0, 2.0) == pytest.approx(10.0)
    assert largest_coupled_tilt(0.1, 10.0, 1.0) == pytest.approx(0.1)
    overrides = ["chemistry.k_diss=1e-4", "chemistry.k_prec=0.02"]
    config = load_config(examples_dir / "grain_on_plate.toml", overrides)
    a_s, _ = initial_contact_activity(config)
    estimate, _ = tilt_estimate(config)
    factor = 1e-4 / 2.5e-6  # kinetics_reference_cell_m / cell_size_m
    assert estimate == pytest.approx(0.02 * factor * (a_s - 1.0)) and a_s > 1.2


def test_grain_on_plate_warns_on_a_heavy_load(examples_dir):
    config = load_config(examples_dir / "grain_on_plate.toml", ["grain_on_plate.force_n=5.0"])
    (warning,) = tilt_warnings(config)
    assert "grain_on_plate.force_n = 5.0 N" in warning and "initial_overlap_fraction" in warning


@pytest.mark.parametrize(
    ("example", "warns"),
    [
        ("planar_front", False),
        ("grain_on_plate", False),
        ("sphere_on_plate", False),
        ("packing", False),  # its contact pressures are only known from its DEM
        # the paper's indenter kinetics, k_diss = 0.015/dx (= 3 at dx = 0.5 um) with a_s = 2.34,
        # reach |e_d| of 0.7-1.4 h at the front in the run itself (docs/verification.md)
        ("indentation", True),
    ],
)
def test_default_examples(examples_dir, example, warns):
    assert bool(tilt_warnings(load_config(examples_dir / f"{example}.toml"))) == warns


def test_measured_departure_brackets_the_bound():
    """The evidence (docs/verification.md, 'Tilt range'), coarse and short: a steep-edged
    front is the travelling wave within 2 % below the bound and is >= 5 % slower at h."""
    inside = front_departure(0.5, interface_width_cells=6.0, travel_thicknesses=12.0)
    beyond = front_departure(1.0, interface_width_cells=6.0, travel_thicknesses=12.0)
    assert abs(inside.speed_error) < 0.02 and abs(inside.width_change) < 0.03
    assert beyond.speed_error < -0.05 and beyond.width_change < -0.03
    assert beyond.theory_speed_error < -0.05  # the pulled front's speed, 2 L sqrt(k(6e - 2h))


def test_selected_speed_is_continuous_at_the_bound():
    pushed = selected_front_speed(TRAVELLING_WAVE_LIMIT, 1.0, 3.65, 1.0)
    pulled = selected_front_speed(TRAVELLING_WAVE_LIMIT * (1 + 1e-9), 1.0, 3.65, 1.0)
    assert pulled == pytest.approx(pushed, rel=1e-6)
    assert selected_front_speed(-1.0, 1.0, 3.65, 1.0) < 0


def test_a_run_stays_below_its_estimate(examples_dir, tmp_path):
    import pfdem
    from pfdem.verification.tilt_range import run_interface_tilts

    short = ["run.end_time_s=43200", "output.figures=false", "output.vtk=false"]
    pfdem.run(examples_dir / "indentation.toml", tmp_path / "run", short)
    tilts = run_interface_tilts(tmp_path / "run")
    estimate, _ = tilt_estimate(load_config(examples_dir / "indentation.toml"))
    assert len(tilts) >= 2 and tilts[0][1] == 0.0  # the film starts at its loaded solubility
    assert all(0.0 < tilt < estimate for _, tilt in tilts[1:])


def test_grain_on_plate_estimate_bounds_its_first_coupling(examples_dir):
    # the geometric initial contact (83 um) is narrower than the diffuse contact zone the run
    # measures (112 um), so the estimated a_s (1.67) is above the first coupling's (1.46)
    config = load_config(examples_dir / "grain_on_plate.toml")
    scenario = scenario_class(config.run.scenario)(config)
    scenario.measure()  # the first coupling (DEM equilibrium), as at the start of a run
    estimate, _ = initial_contact_activity(config)
    assert 1.0 < scenario.contact["solid_activity"] <= estimate
