"""Grain on plate: geometry, the coupling loop's exchanges and a short run."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import pfdem
from conftest import crash_and_resume
from pfdem.config import ConfigError, load_config
from pfdem.driver.preflight import check_config
from pfdem.io.run_folder import RunFolder
from pfdem.scenarios.grain_on_plate.geometry import initial_contact_strain
from pfdem.scenarios.grain_on_plate.scenario import GrainOnPlate, penetration_for_overlap

SHORT = [
    "run.end_time_s=86400",
    "output.figures=false",
    "output.vtk=false",
    "output.progress=false",
]


def test_penetration_depth_gives_the_overlap_fraction():
    d = penetration_for_overlap(40.0, 0.016)
    area = 40.0**2 * math.acos(1 - d / 40.0) - (40.0 - d) * math.sqrt(2 * 40.0 * d - d * d)
    assert area == pytest.approx(0.016 * math.pi * 40.0**2, rel=1e-12)


def test_initial_coupling_seats_the_grain(examples_dir):
    scenario = GrainOnPlate(load_config(examples_dir / "grain_on_plate.toml", SHORT))
    scenario.couple()
    assert scenario.dem_status == "CONVERGED"
    c = scenario.contact
    assert c["normal_force_n"] == pytest.approx(1.0, rel=0.02)
    # the zone is where η >= 0.1: the disc's η = 0.1 level lies δ atanh(0.8) outside its
    # η = 0.5 radius (δ = √(2κ/h)); its chord at the plate is 2 √(2 R' d' - d'^2)
    dx = 2.5e-6
    delta = math.sqrt(2 * scenario.model.params.kappa) * dx
    r = 100e-6 + delta * math.atanh(0.8)
    d = penetration_for_overlap(100e-6, 0.016) + delta * math.atanh(0.8)
    assert c["contact_width_m"] == pytest.approx(2 * math.sqrt(2 * r * d - d * d), abs=2 * dx)
    assert c["pressure_pa"] == pytest.approx(c["normal_force_n"] / (c["contact_width_m"] * 100e-6))
    assert c["solid_activity"] > 1.0
    zone_cells = scenario.model.solid_activity > 1.0
    assert zone_cells.any() and not zone_cells[:, scenario.plate_top :].any()
    d_map = scenario.model.diffusivity
    eta = scenario.model.eta[0]
    # the default (connected) map: every interface cell diffusive or, below the exchange floor
    # (κ_c = 0 in the solver), exchanging through a diffusive target; the bulk of both not
    redirect = scenario.model.redirect
    assert redirect is not None and np.all(d_map.ravel()[redirect.target] > 0.0)
    linked = (d_map > 0.0).ravel()
    linked[redirect.dead] = True
    assert np.all(linked.reshape(eta.shape)[(eta > 1e-6) & (eta < 1 - 1e-6)])
    assert d_map[eta.shape[0] // 2, round(scenario.centre0[1])] < 1e-6 * d_map.max()
    assert np.all(d_map[:, 0] < 1e-6 * d_map.max())  # the plate bulk


@pytest.mark.parametrize(
    ("name", "face_mean"),
    [("legacy", "harmonic"), ("authors", "harmonic"), ("connected", "arithmetic")],
)
def test_optional_maps_conserve_solute_plus_solid(examples_dir, tmp_path, name, face_mean):
    result = pfdem.run(
        examples_dir / "grain_on_plate.toml",
        tmp_path / name,
        [
            *SHORT,
            "run.end_time_s=43200",
            f"grain_on_plate.diffusivity_map={name!r}",
            f"grain_on_plate.face_mean={face_mean!r}",
        ],
    )
    assert result.summary["status"] == "completed"
    assert result.summary["mass_balance_relative_error"] < 1e-9
    with open(result.out_dir / "series.csv") as f:
        series = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    assert max(row["coupling_mass_error"] for row in series) < 1e-12
    if name == "authors":
        assert series[-1]["stranded_fraction"] > 0.0  # pushed out at the next coupling


def test_short_run_creeps_and_conserves(examples_dir, tmp_path):
    result = pfdem.run(examples_dir / "grain_on_plate.toml", tmp_path / "g", SHORT)
    s = result.summary
    assert s["status"] == "completed" and s["last_dem_status"] == "CONVERGED"
    assert 0 < s["final_strain"] < 0.05
    assert s["mass_balance_relative_error"] < 1e-9
    assert 0.9 < s["spiers_r"] <= 1.0


def test_fast_precipitation_widens_the_contact(examples_dir, tmp_path):
    slow = pfdem.run(
        examples_dir / "grain_on_plate.toml", tmp_path / "a", [*SHORT, "chemistry.k_prec=0.0025"]
    ).summary
    fast = pfdem.run(
        examples_dir / "grain_on_plate.toml", tmp_path / "b", [*SHORT, "chemistry.k_prec=0.04"]
    ).summary
    assert fast["final_pore_supersaturation"] < slow["final_pore_supersaturation"]
    assert fast["final_solid_activity"] <= slow["final_solid_activity"]


def test_fast_precipitation_leaves_no_solute_in_non_diffusive_cells(
    examples_dir, tmp_path, monkeypatch
):
    # k_prec/k_diss = 16: the connected map's band cells (κ_c ~ D_f [2(1-φ)]², down to 1e-20
    # D_f) precipitate between couplings; each exchanges through its nearest diffusive cell
    # at every step, so right before a coupling they hold next to nothing (trapped; 3.9-10.5 %
    # of the excess before the redirect) and the push-out leaves nothing in them (issue 8)
    residual: list[float] = []
    update = GrainOnPlate.update_diffusivity

    def recorded(self, zone):
        update(self, zone)
        floor = 1.0 / self.scaling.time_to_internal(self.s.coupling_interval_s)  # Δx²/Δt_c
        cut_off = self.model.diffusivity < floor
        excess = np.abs(self.model.c - 1.0) * self.grid.cell_volumes
        residual.append(float(excess[cut_off].sum() / excess.sum()) if excess.sum() else 0.0)

    monkeypatch.setattr(GrainOnPlate, "update_diffusivity", recorded)
    result = pfdem.run(
        examples_dir / "grain_on_plate.toml",
        tmp_path / "fast",
        [*SHORT, "run.end_time_s=43200", "chemistry.k_prec=0.08"],
    )
    assert len(residual) >= 5 and max(residual) < 1e-12
    with open(result.out_dir / "series.csv") as f:
        series = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    # the measure sees what sat in those cells through an interval
    assert max(row["trapped_fraction"] for row in series) <= 1e-3
    assert all(row["stranded_fraction"] >= row["displaced_fraction"] for row in series)
    assert max(row["coupling_mass_error"] for row in series) < 1e-9
    assert result.summary["mass_balance_relative_error"] < 1e-9
    assert result.summary["max_trapped_fraction"] <= 1e-3


@pytest.mark.parametrize(("name", "kept"), [("connected", True), ("authors", False)])
def test_upward_move_keeps_the_grain_phase_at_the_plate_bottom(examples_dir, name, kept):
    # at fast precipitation the grain phase grows through the plate to the domain's bottom
    # (η ≈ 0.09 there after ~9 days at k_prec/k_diss = 16); a coupling whose DEM moves the
    # grain up must not erase that row (zero fill), which left κ_c = 0 cells whose η then
    # regrew and drove c below 0 (issue 8: the 28.7 % stranded of the 16 x 6 case)
    scenario = GrainOnPlate(
        load_config(
            examples_dir / "grain_on_plate.toml",
            [*SHORT, f"grain_on_plate.diffusivity_map={name!r}"],
        )
    )
    scenario.couple()
    model = scenario.model
    below = np.abs(np.arange(model.grid.shape[0]) + 0.5 - scenario.centre0[0]) < 20
    model.eta[0][below, :4] = 0.09
    model.c[below, :4] = 1.1
    width = scenario.contact["overlap_width_m"]
    scenario.dem_equilibrium = lambda vertices: (1e-9, 1.0, "CONVERGED", width)  # up by 1 nm
    scenario.couple()
    bottom = model.eta[0][below, 0]
    if kept:
        np.testing.assert_allclose(bottom, 0.09, rtol=1e-6)
        assert np.all(model.diffusivity[below, :4] > 0.0)  # the kept rows stay diffusive
        # and no cell is cut off: each is diffusive or exchanges through a diffusive target
        linked = (model.diffusivity > 0.0).ravel()
        if model.redirect is not None:
            assert np.all(linked[model.redirect.target])
            linked[model.redirect.dead] = True
        assert np.all(linked)
        assert scenario.displaced_fraction == 0.0
    else:  # the reference code's zero fill, kept for the authors' and legacy variants
        assert np.all(bottom == 0.0)
    assert scenario.coupling_mass_error < 1e-12


def test_bad_geometry(examples_dir):
    with pytest.raises(ConfigError, match="at least 4 interface widths"):
        load_config(examples_dir / "grain_on_plate.toml", ["grain_on_plate.cell_size_m=2e-5"])
    with pytest.raises(ConfigError, match=r"force_n = -1.0 .*> 0"):
        load_config(examples_dir / "grain_on_plate.toml", ["grain_on_plate.force_n=-1"])


def test_interrupted_run_resumes_to_the_same_result(examples_dir, tmp_path, monkeypatch):
    reference, resumed = crash_and_resume(
        GrainOnPlate,
        examples_dir / "grain_on_plate.toml",
        [*SHORT, "output.checkpoint_interval_s=10000"],
        tmp_path,
        monkeypatch,
        crash_step=40,
    )
    assert resumed.summary["final_strain"] == reference.summary["final_strain"]


@pytest.mark.parametrize(("name", "redirected"), [("connected", True), ("authors", False)])
def test_exchange_targets_set_at_coupling_and_on_resume(examples_dir, name, redirected):
    # the connected map's non-diffusive cells exchange through their nearest diffusive cells
    # between couplings; a checkpoint holds the map, and loading it sets the targets again
    overrides = [*SHORT, f"grain_on_plate.diffusivity_map={name!r}"]
    scenario = GrainOnPlate(load_config(examples_dir / "grain_on_plate.toml", overrides))
    scenario.couple()
    redirect = scenario.model.redirect
    assert (redirect is not None) == redirected
    resumed = GrainOnPlate(load_config(examples_dir / "grain_on_plate.toml", overrides))
    resumed.load_state_dict(scenario.state_dict())
    if redirect is None:
        assert resumed.model.redirect is None
        return
    floor = scenario.map_floor()
    dead = np.flatnonzero(scenario.model.diffusivity < floor)
    assert dead.size > 100 and floor > 0
    assert resumed.model.redirect is not None
    np.testing.assert_array_equal(resumed.model.redirect.dead, dead)
    np.testing.assert_array_equal(resumed.model.redirect.target, redirect.target)


def test_contact_width_from_zone_and_from_dem_overlap(examples_dir):
    scenario = GrainOnPlate(load_config(examples_dir / "grain_on_plate.toml", SHORT))
    scenario.couple()
    c = scenario.contact
    # the DEM overlap is the η = ½ polygon's: narrower than the η ≥ 0.1 zone (issue 8: 1.4-1.9×)
    ratio = c["contact_width_m"] / c["overlap_width_m"]
    assert 1.2 < ratio < 2.2
    assert c["overlap_pressure_pa"] == pytest.approx(
        c["normal_force_n"] / (c["overlap_width_m"] * 100e-6)
    )
    # the chord of the η = ½ disc at the plate: 2 √(2 R d - d²) within the polygon's error
    d = penetration_for_overlap(100e-6, 0.016)
    assert c["overlap_width_m"] == pytest.approx(2 * math.sqrt(2 * 100e-6 * d - d * d), rel=0.1)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("grain_on_plate.force_n=0", r"force_n = 0.* > 0"),
        ("grain_on_plate.contact_criterion=1.0", r"contact_criterion = 1.0 .*< 1"),
        ("grain_on_plate.contact_criterion=0", r"contact_criterion = 0.* > 0"),
        ("grain_on_plate.initial_overlap_fraction=0", r"initial_overlap_fraction = 0.* > 0"),
        (
            "grain_on_plate.coupling_interval_s=1e7",
            r"coupling_interval_s = 10000000.0 s is longer than the run",
        ),
        ("grain_on_plate.coupling_interval_s=1", r"coupling_interval_s = 1 s is shorter"),
        ("grain_on_plate.diffusivity_map='other'", r"diffusivity_map = 'other'.*connected"),
    ],
)
def test_bad_scenario_input_is_refused_before_compute(examples_dir, override, message):
    with pytest.raises(ConfigError, match=message):
        check_config(load_config(examples_dir / "grain_on_plate.toml", [*SHORT, override]))


def test_dem_that_does_not_converge_stops_the_run_with_its_checkpoint(
    examples_dir, tmp_path, monkeypatch
):
    from pfdem.driver.simulation import SimulationDivergedError
    from pfdem.scenarios.grain_on_plate import scenario as module

    calls = {"n": 0}
    original = module.GrainOnPlate.dem_equilibrium

    def failing_later(self, vertices):
        calls["n"] += 1
        if calls["n"] == 4:
            raise module.DEMEquilibriumError("NOT_CONVERGED", "DEM equilibrium NOT_CONVERGED")
        return original(self, vertices)

    monkeypatch.setattr(module.GrainOnPlate, "dem_equilibrium", failing_later)
    out = tmp_path / "dem"
    with pytest.raises(SimulationDivergedError, match="NOT_CONVERGED"):
        pfdem.run(
            examples_dir / "grain_on_plate.toml",
            out,
            [*SHORT, "run.end_time_s=43200", "output.checkpoint_interval_s=10000"],
        )
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "failed" and "NOT_CONVERGED" in meta["error"]
    monkeypatch.setattr(module.GrainOnPlate, "dem_equilibrium", original)
    from pfdem.api import resume

    resumed = resume(out)
    assert resumed.summary["status"] == "completed"


def test_real_dem_non_convergence_raises(examples_dir):
    config = load_config(
        examples_dir / "grain_on_plate.toml", [*SHORT, "grain_on_plate.dem_max_iterations=100"]
    )
    scenario = GrainOnPlate(config)
    from pfdem.scenarios.grain_on_plate.scenario import DEMEquilibriumError

    with pytest.raises(DEMEquilibriumError) as info:
        scenario.couple()
    assert info.value.status != "CONVERGED" and scenario.couplings == 0


def test_run_stops_at_the_stop_strain(examples_dir, tmp_path):
    result = pfdem.run(
        examples_dir / "grain_on_plate.toml",
        tmp_path / "stop",
        [*SHORT, "grain_on_plate.stop_strain=0.004"],
    )
    s = result.summary
    assert "stop_strain" in s["stop_reason"] and s["end_time_s"] < 86400
    assert 0.004 <= s["final_strain"] < 0.006


def test_summary_reports_every_spiers_window(examples_dir, tmp_path):
    result = pfdem.run(examples_dir / "grain_on_plate.toml", tmp_path / "w", SHORT)
    s = result.summary
    # each strain level is timed by the coupling that set it: after the row before it (the
    # strain changed in between), before its own row, couplings ≥ one interval apart
    series = RunFolder(result.out_dir).read_series()
    t, eps, t_c = series["time_s"], series["strain"], series["coupling_time_s"]
    assert s["level_times"] == "coupling" and np.all(t_c <= t)
    new = np.flatnonzero(np.diff(eps) != 0.0) + 1
    assert new.size >= 5 and np.all(t_c[new] >= t[new - 1]) and np.all(t_c[new] < t[new])
    assert np.all(np.diff(np.unique(t_c)) >= 8640.0 * (1 - 1e-12))
    for key in ("spiers_n_whole", "spiers_n_eps_le_0.05", "spiers_n_late", "spiers_offset_n"):
        assert math.isfinite(s[key]), key
    lo, hi = s["spiers_n_ci95"]
    assert lo < s["spiers_n"] < hi
    # ε₀ of the finite-contact fit: the run's own initial contact (the DEM overlap's width at
    # the first coupling, wider than the ideal disc's chord), the ideal disc's d₀/2R beside it
    nominal = penetration_for_overlap(100e-6, 0.016) / 200e-6
    assert s["spiers_offset_nominal_eps0"] == pytest.approx(nominal, rel=1e-12)
    width0 = series["overlap_width_m"][0]
    assert s["spiers_offset_eps0"] == pytest.approx(
        initial_contact_strain(100e-6, width0), rel=1e-12
    )
    assert width0 > 2 * math.sqrt(200e-6 * nominal * 200e-6 - (nominal * 200e-6) ** 2)
    assert s["spiers_offset_eps0"] > nominal
    assert math.isfinite(s["spiers_offset_nominal_n"])
    assert s["max_coupling_mass_error"] < 1e-12


def test_checkpoint_without_coupling_time_gives_the_scheduled_one(examples_dir):
    """A checkpoint written before coupling_time_s was kept: the latest coupling was one
    coupling interval before the next one scheduled."""
    scenario = GrainOnPlate(load_config(examples_dir / "grain_on_plate.toml", SHORT))
    scenario.measure()  # couples at t = 0
    state = scenario.state_dict()
    del state["grain_on_plate.coupling_time_s"]
    state["grain_on_plate.next_coupling"] = scenario.scaling.time_to_internal(3.5 * 8640.0)
    scenario.load_state_dict(state)
    assert scenario.coupling_time_s == pytest.approx(2.5 * 8640.0, rel=1e-12)
