"""Sphere on plate in (r, z): the spherical cap, the axial DEM, conservation, a short run."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import pfdem
from pfdem.config import ConfigError, load_config
from pfdem.phasefield.free_energy import equilibrium_profile
from pfdem.scenarios.grain_on_plate.geometry import (
    axial_equilibrium,
    cap_depth_for_fraction,
    cap_radius,
    cap_volume,
    lower_surface_heights,
    overlap_volume,
)
from pfdem.scenarios.grain_on_plate.scenario import GrainOnPlate

SHORT = [
    "run.end_time_s=86400",
    "output.figures=false",
    "output.vtk=false",
    "output.progress=false",
]
DEPTHS = (0.05, 0.1, 0.15, 0.25, 0.4)  # d / R


def sphere_eta(radius: float, depth: float, plane: float):
    """η (tanh profile, η = ½ on the sphere, width √(2κ/h) = 1.4 cells) of a sphere of radius
    R pressed ``depth`` below ``plane`` (lengths in cells)."""
    n_r, n_z = round(radius + 10), round(plane + 2 * radius + 10)
    i, j = np.indices((n_r, n_z), dtype=float) + 0.5
    centre = plane + radius - depth
    return equilibrium_profile(np.hypot(i, j - centre) - radius, 1.0, 1.0)


def test_cap_formulas():
    assert cap_volume(2.0, 2.0) == pytest.approx(0.5 * 4 / 3 * math.pi * 8.0)
    assert cap_radius(2.0, 2.0) == pytest.approx(2.0)
    d = cap_depth_for_fraction(40.0, 0.016)
    assert cap_volume(40.0, d) == pytest.approx(0.016 * 4 / 3 * math.pi * 40.0**3, rel=1e-12)


@pytest.mark.parametrize("depth_fraction", DEPTHS)
def test_overlap_volume_of_the_eta_profile_converges_to_the_cap(depth_fraction):
    """The overlap volume of revolution of the η = ½ level of a sphere's η (R/h = 10 … 80)
    approaches π d²(3R − d)/3 at second order (least-squares slope of log error against log h;
    the error oscillates with the sub-cell position of the cap's tip)."""
    errors = []
    for radius in (10.0, 20.0, 40.0, 80.0):  # R/h
        depth = depth_fraction * radius
        plane = depth + 5.3  # the cap's tip stays inside the grid
        heights = lower_surface_heights(sphere_eta(radius, depth, plane))
        exact = cap_volume(radius, depth)
        errors.append(abs(overlap_volume(heights, plane) - exact) / exact)
    order = -np.polyfit(np.log([10.0, 20.0, 40.0, 80.0]), np.log(errors), 1)[0]
    assert errors[-1] < 2e-3
    assert order > 1.8, (errors, order)


@pytest.mark.parametrize("depth_fraction", DEPTHS)
def test_axial_equilibrium_recovers_the_cap_depth_and_radius(depth_fraction):
    radius, plane, force = 40.0, 30.0, 2.0
    depth = depth_fraction * radius
    # the sphere placed just touching the plate, then pressed by F = k_n V_cap(d)
    heights = lower_surface_heights(sphere_eta(radius, 0.0, plane))
    k_n = force / cap_volume(radius, depth)
    u, volume = axial_equilibrium(heights, plane, 1.0, k_n, force)
    assert k_n * volume == pytest.approx(force, rel=1e-9)
    assert -u == pytest.approx(depth, abs=0.01)
    inside = heights + u < plane
    a = (np.nonzero(inside)[0].max() + 0.5) if inside.any() else 0.0
    assert a == pytest.approx(cap_radius(radius, depth), abs=1.0)


def test_initial_coupling_presses_the_sphere_by_the_force(examples_dir):
    scenario = GrainOnPlate(load_config(examples_dir / "sphere_on_plate.toml", SHORT))
    assert scenario.grid.geometry == "axisymmetric"
    scenario.couple()
    c = scenario.contact
    assert c["normal_force_n"] == pytest.approx(1.0, rel=1e-9)
    # the η ≥ 0.1 zone ends δ atanh(0.8) outside the η = ½ sphere: a = √(2R'd' - d'²)
    dx = 2.5e-6
    delta = math.sqrt(2 * scenario.model.params.kappa) * dx
    d0 = cap_depth_for_fraction(100e-6, 0.016)
    r, d = 100e-6 + delta * math.atanh(0.8), d0 + delta * math.atanh(0.8)
    a = 0.5 * c["contact_width_m"]
    assert a == pytest.approx(cap_radius(r, d), abs=dx)
    assert 0.5 * c["overlap_width_m"] == pytest.approx(cap_radius(100e-6, d0), abs=0.5 * dx)
    assert c["pressure_pa"] == pytest.approx(1.0 / (math.pi * a**2))
    assert scenario.initial_settlement_m == pytest.approx(0.0, abs=0.05 * dx)
    assert (scenario.model.solid_activity > 1.0).any()


def test_short_run_dissolves_under_load_and_conserves(examples_dir, tmp_path):
    result = pfdem.run(examples_dir / "sphere_on_plate.toml", tmp_path / "s", SHORT)
    s = result.summary
    assert s["status"] == "completed"
    assert s["mass_balance_relative_error"] < 1e-9
    assert s["max_coupling_mass_error"] < 1e-12
    with open(result.out_dir / "series.csv") as f:
        strain = [float(row["strain"]) for row in csv.DictReader(f)]
    assert strain[-1] > 0.0 and np.all(np.diff(strain) >= -1e-12)
    assert s["final_solid_activity"] > 1.0


@pytest.mark.parametrize("example", ["grain_on_plate.toml", "sphere_on_plate.toml"])
def test_grid_cells_is_the_grid_the_scenario_builds(examples_dir, example):
    config = load_config(examples_dir / example, SHORT)
    assert GrainOnPlate.grid_cells(config) == GrainOnPlate(config).grid.size


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("grain_on_plate.geometry='sphere'", r"geometry = 'sphere'.*axisymmetric"),
        ("grain_on_plate.initial_overlap_fraction=1e-5", r"initial_overlap_fraction = 1e-05"),
    ],
)
def test_bad_sphere_input(examples_dir, override, message):
    with pytest.raises(ConfigError, match=message):
        load_config(examples_dir / "sphere_on_plate.toml", [*SHORT, override])


def test_figures_draw_the_sphere_mirrored_about_the_axis():
    import xarray as xr

    from pfdem.plots.grain_on_plate import meridian_section

    eta = np.random.default_rng(0).random((1, 4, 3))
    plate = np.zeros((4, 3))
    plate[:, 0] = 1.0
    ds = xr.Dataset(
        {"eta": (("grain", "r_m", "z_m"), eta), "plate": (("r_m", "z_m"), plate)},
        coords={"r_m": (np.arange(4) + 0.5) * 1e-6, "z_m": (np.arange(3) + 0.5) * 1e-6},
    )
    x, z, section, mask, xlabel, _ = meridian_section(ds)
    assert np.allclose(x, -x[::-1]) and x.size == 8 and z.size == 3
    assert np.array_equal(section[4:], eta[0]) and np.array_equal(section[:4], eta[0][::-1])
    assert mask.shape == (8, 3) and xlabel.startswith("r")
