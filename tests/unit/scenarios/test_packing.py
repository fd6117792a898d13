"""Packing scenario: grains input and checks, shared order parameters, coupling, resume."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

import pfdem
from conftest import crash_and_resume
from pfdem.config import ConfigError, load_config
from pfdem.dem import regular_polygon
from pfdem.io.run_folder import RunFolder
from pfdem.scenarios.packing.phase_maps import GrainBoxes, colour_grains
from pfdem.scenarios.packing.scenario import Packing

QUIET = ["output.figures=false", "output.vtk=false", "output.progress=false"]
SHORT = ["run.end_time_s=43200", *QUIET]
R = 50e-6


def write_csv(path, polygons):  # type: ignore[no-untyped-def]
    rows = ["grain,x_m,y_m"]
    for k, p in enumerate(polygons):
        rows += [f"g{k},{float(x)!r},{float(y)!r}" for x, y in np.asarray(p)]
    path.write_text("\n".join(rows) + "\n")
    return path


def write_geojson(path, polygons):  # type: ignore[no-untyped-def]
    feats = [
        {"type": "Feature", "properties": {},
         "geometry": {"type": "Polygon", "coordinates": [[*np.asarray(p).tolist(), p[0].tolist()]]}}
        for p in polygons
    ]  # fmt: skip
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


def two_grains() -> list[np.ndarray]:
    return [regular_polygon(24, R, center=(1.2 * R, R)).vertices,
            regular_polygon(24, R, center=(3.3 * R, R)).vertices]  # fmt: skip


def file_config(examples_dir, path, extra=()):  # type: ignore[no-untyped-def]
    return load_config(
        examples_dir / "packing.toml",
        [*QUIET, "packing.source=file", f"packing.grains_file={path}",
         f"packing.box_width_m={4.5 * R}", *extra],
    )  # fmt: skip


def test_csv_and_geojson_give_the_same_grains(examples_dir, tmp_path):
    a = Packing(file_config(examples_dir, write_csv(tmp_path / "g.csv", two_grains())))
    b = Packing(file_config(examples_dir, write_geojson(tmp_path / "g.geojson", two_grains())))
    np.testing.assert_array_equal(a.model.eta, b.model.eta)
    assert a.n_grains == 2
    # touching-free grains of one order parameter would be fine; these two boxes touch
    assert a.boxes.colour.tolist() == [0, 1]


@pytest.mark.parametrize(
    ("polygons", "match"),
    [
        ([], "no grains"),
        ([regular_polygon(24, R, center=(-0.5 * R, R)).vertices], "grain 0 lies outside the box"),
        ([regular_polygon(24, R, center=(1.2 * R, R)).vertices,
          regular_polygon(24, R, center=(1.8 * R, R)).vertices], "grains 0 and 1 overlap"),
        ([[[0, 0], [3 * R, 2 * R], [3 * R, 0], [0, R]]], "grain .g0.*self-intersect"),
    ],
)  # fmt: skip
def test_bad_grains_are_refused_naming_the_grain(examples_dir, tmp_path, polygons, match):
    path = write_csv(tmp_path / "g.csv", polygons)
    with pytest.raises(ConfigError, match=match):
        Packing(file_config(examples_dir, path))


def test_unparsable_files_and_bad_keys(examples_dir, tmp_path):
    bad = tmp_path / "bad.geojson"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="does not parse"):
        Packing(file_config(examples_dir, bad))
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("grain,x_m,y_m\ng0,1e-5,abc\n")
    with pytest.raises(ConfigError, match="line 2"):
        Packing(file_config(examples_dir, bad_csv))
    with pytest.raises(ConfigError, match="stress_pa"):
        load_config(examples_dir / "packing.toml", ["packing.stress_pa=0"])
    with pytest.raises(ConfigError, match="n_grains"):
        load_config(examples_dir / "packing.toml", ["packing.n_grains=0"])
    with pytest.raises(ConfigError, match="grains_file"):
        load_config(examples_dir / "packing.toml", ["packing.source=file"])


def test_moving_a_grain_by_whole_cells_shifts_its_map_exactly():
    eta = np.zeros((2, 40, 40))
    eta[0, 10:20, 10:20] = np.random.default_rng(0).uniform(0.2, 1.0, (10, 10))
    eta[0, 8:10, 8:22] = 0.0
    boxes = GrainBoxes(np.array([0]), np.array([[8, 22, 8, 22]]), 4)
    ref = eta[0].copy()
    boxes.move(eta, 0, np.array([3.0, -2.0]), 0.0, np.array([15.0, 15.0]),
               np.array([11, 25, 6, 20]))  # fmt: skip
    np.testing.assert_allclose(eta[0, 13:23, 8:18], ref[10:20, 10:20], atol=1e-12)
    assert eta[0].sum() == pytest.approx(ref.sum(), rel=1e-12)


def test_colouring_keeps_touching_boxes_apart_and_recolours_on_contact():
    boxes = np.array([[0, 10, 0, 10], [8, 18, 0, 10], [30, 40, 0, 10]])
    colour = colour_grains(boxes, 2, 2)
    assert colour.tolist() == [0, 1, 0]
    eta = np.zeros((3, 50, 12))
    eta[0, 30:40, 0:10] = 1.0
    g = GrainBoxes(colour, boxes.copy(), 2)
    g.box[2] = [5, 15, 0, 10]  # grain 2 came next to grain 0, same order parameter
    eta[0, 30:40] = 0.0
    eta[0, 5:15, 0:10] += 0.5
    total = eta.sum()
    assert g.separate(eta) >= 1
    near = [(a, b) for a in range(3) for b in range(a + 1, 3)]
    for a, b in near:
        if g._touching(a, 1)[b]:
            assert g.colour[a] != g.colour[b]
    assert eta.sum() == pytest.approx(total)


def test_grains_about_to_meet_are_recoloured_before_they_move():
    # grains 0 and 1 share order parameter 0, boxes apart; grain 1 is about to move next to 0:
    # it must change order parameter first, with its own η only (grain 0 untouched)
    eta = np.zeros((3, 60, 12))
    eta[0, 2:10, 2:10] = 1.0
    eta[0, 30:38, 2:10] = 1.0
    g = GrainBoxes(np.array([0, 0]), np.array([[0, 12, 0, 12], [28, 40, 0, 12]]), 2)
    grain0 = eta[0, 0:12].copy()
    new_boxes = np.array([[0, 12, 0, 12], [10, 22, 0, 12]])
    assert g.prepare_moves(eta, new_boxes) == 1
    assert g.colour[0] != g.colour[1]
    np.testing.assert_array_equal(eta[g.colour[0], 0:12], grain0)
    g.move(eta, 1, np.array([-18.0, 0.0]), 0.0, np.array([34.0, 6.0]), new_boxes[1])
    assert eta[g.colour[1], 12:20, 2:10].sum() == pytest.approx(64.0)
    assert eta.max() <= 1.0 + 1e-12 and eta.sum() == pytest.approx(128.0)


def test_first_coupling_maps(examples_dir):
    scenario = Packing(load_config(examples_dir / "packing.toml", QUIET))
    scenario.couple()
    assert scenario.dem_status == "CONVERGED"
    assert scenario.model.eta.shape[0] == 8  # order parameters, whatever the grain count
    a_s = scenario.model.solid_activity
    kappa = scenario.scaling.diffusivity_to_si(scenario.model.diffusivity)
    film = scenario.film_diffusivity_m2_per_s
    stressed = a_s > 1.0
    assert stressed.any()
    assert np.allclose(kappa[stressed], film)  # a_s > 1 only in the films
    phi = np.clip(scenario.model.eta.sum(axis=0), 0.0, 1.0)
    walls = np.logical_or.reduce(list(scenario.masks.values()))
    bulk = (phi >= 0.9) & ~stressed & ~walls
    assert np.all(kappa[bulk] <= 0.04 * film * (1 + 1e-12))  # graded film · [2(1 - φ)]²
    interface = (phi > 1e-6) & (phi < 1.0 - 1e-6) & ~walls
    assert np.all(kappa[interface] > 0.0)  # every interface cell exchanges solute
    c = scenario.contact
    assert c["n_grain_contacts"] >= scenario.n_grains - 1
    assert c["mean_pressure_pa"] > 0.5 * scenario.s.stress_pa


def test_rearrangement_measures():
    from pfdem.scenarios.packing.rearrangement import contact_changes, pair_array, strong_network

    before = pair_array({(0, 1), (1, 2), (2, 5)})
    assert contact_changes(None, {(0, 1)}) == (0, 0)
    assert contact_changes(before, {(0, 1), (2, 5), (3, 4), (0, 4)}) == (2, 1)
    share, force = strong_network(np.array([1.0, 1.0, 1.0, 5.0, 0.0]))
    assert share == pytest.approx(0.25) and force == pytest.approx(5.0 / 8.0)
    assert np.isnan(strong_network(np.zeros(3))[0])


def test_grid_cells_without_building(examples_dir, tmp_path):
    config = file_config(examples_dir, write_csv(tmp_path / "g.csv", two_grains()))
    assert Packing.grid_cells(config) == Packing(config).grid.size  # file grains: exact
    generated = load_config(examples_dir / "packing.toml", QUIET)
    estimate, actual = Packing.grid_cells(generated), Packing(generated).grid.size
    assert actual <= estimate <= 1.3 * actual  # packed height from the porosity bound


def test_short_run_creeps_and_conserves(examples_dir, tmp_path):
    from pfdem.scenarios.packing.dem_series import read_dem_frames

    result = pfdem.run(examples_dir / "packing.toml", tmp_path / "p", SHORT)
    frames = read_dem_frames(tmp_path / "p")
    assert len(frames) >= 2  # the DEM state of every snapshot, for the network and the VTK
    time_s, n_grains, frame = frames[-1]
    assert n_grains == 12 and frame.n_bodies == 16 and frame.n_contacts >= 12
    assert time_s == pytest.approx(43200.0)
    series = RunFolder(tmp_path / "p").read_series()
    assert np.all(series["contacts_made"] >= 0) and np.all(series["contacts_lost"] >= 0)
    assert np.all(series["max_grain_rotation_rad"] >= 0)
    assert np.all((series["strong_force_share"] > 0.5) & (series["strong_force_share"] <= 1))
    s = result.summary
    assert s["status"] == "completed" and s["last_dem_status"] == "CONVERGED"
    assert 0 < s["final_axial_strain"] < 0.05
    assert s["final_porosity"] < s["initial_porosity"]
    assert s["mass_balance_relative_error"] < 1e-9
    assert s["max_remap_drift_relative"] < 1e-3
    assert s["contacts_made_total"] >= 0 and s["rearrangement_couplings"] >= 0
    assert 0.5 < s["mean_strong_force_share"] <= 1.0
    assert s["mean_p90_over_p10"] >= 1.0
    assert 0 < s["largest_strain_step_share"] <= 1.0
    # each coupling is at the end of the step reaching k × the interval, on a fixed schedule,
    # and the rows from it on hold the new equilibrium and its time; the creep law is fitted
    # on one point per coupling, at that time
    t, t_c, count = series["time_s"], series["coupling_time_s"], series["couplings"]
    first = np.flatnonzero(np.diff(count) != 0.0) + 1
    times = np.unique(t_c)
    k = np.arange(times.size)
    assert times.size == s["couplings"] and np.all(t_c <= t)
    assert np.all(times >= k * 8640.0 - 1e-6) and np.all(times < k * 8640.0 + 2000.0)
    assert np.all(t_c[first] > t[first - 1]) and np.all(np.diff(t_c[first]) > 0.0)
    assert np.all(np.diff(series["axial_strain"][np.r_[0, first]]) != 0.0)
    assert s["level_times"] == "coupling"
    assert s["spiers_points"] == s["couplings"] - 1  # t = 0 is dropped


def test_checkpoint_without_coupling_time_gives_the_scheduled_one(examples_dir):
    """A checkpoint written before coupling_time_s was kept: the latest coupling was one
    coupling interval before the next one scheduled."""
    scenario = Packing(load_config(examples_dir / "packing.toml", SHORT))
    scenario.measure()  # couples at t = 0
    state = scenario.state_dict()
    assert state["packing.coupling_time_s"] == 0.0
    del state["packing.coupling_time_s"]
    state["packing.next_coupling"] = scenario.scaling.time_to_internal(3.5 * 8640.0)
    scenario.load_state_dict(state)
    assert scenario.coupling_time_s == pytest.approx(2.5 * 8640.0, rel=1e-12)


def test_run_stops_at_the_axial_strain(examples_dir, tmp_path):
    result = pfdem.run(examples_dir / "packing.toml", tmp_path / "s",
                       [*SHORT, "packing.stop_axial_strain=0.002"])  # fmt: skip
    assert "reached packing.stop_axial_strain" in result.summary["stop_reason"]
    assert 0.002 <= result.summary["final_axial_strain"] < 0.01
    # the run stops at the first coupling whose equilibrium passes 0.2 % (which coupling that
    # is moves with the platform's round-off: the second or the third on the machines seen)
    series = RunFolder(tmp_path / "s").read_series()
    strain, count = series["axial_strain"], series["couplings"]
    first_past = int(count[np.flatnonzero(strain >= 0.002)[0]])
    assert result.summary["couplings"] == first_past
    assert np.all(strain[count < first_past] < 0.002)
    assert count[-1] == first_past and strain[-1] == result.summary["final_axial_strain"]


def test_interrupted_run_resumes_to_the_same_result(examples_dir, tmp_path, monkeypatch):
    reference, resumed = crash_and_resume(
        Packing,
        examples_dir / "packing.toml",
        [*SHORT, "run.end_time_s=30000", "output.checkpoint_interval_s=10000"],
        tmp_path,
        monkeypatch,
        crash_step=20,
    )
    assert resumed.summary["final_axial_strain"] == reference.summary["final_axial_strain"]


def test_dem_vtk_series_at_the_snapshot_times(examples_dir, tmp_path):
    from xml.etree import ElementTree

    out = tmp_path / "v"
    overrides = [*SHORT, "run.end_time_s=17280", "output.snapshot_interval_s=8640",
                 "output.vtk=true", "output.figures=true"]  # fmt: skip
    pfdem.run(examples_dir / "packing.toml", out, overrides)
    for kind in ("bodies", "contacts"):
        entries = list(ElementTree.parse(out / "fields" / f"dem_{kind}.pvd").iter("DataSet"))
        times = [float(e.get("timestep", "nan")) for e in entries]
        assert times[0] == 0.0 and times[-1] == pytest.approx(17280.0) and len(times) == 3
        for e in entries:
            assert (out / "fields" / str(e.get("file"))).is_file()
    text = (out / "fields" / "dem_bodies_0002.vtu").read_text(errors="replace")
    assert 'NumberOfCells="16"' in text  # 12 grains and 4 walls
    assert (out / "figures" / "movie.gif").is_file()


def test_dem_that_does_not_converge_stops_the_run_with_its_checkpoint(
    examples_dir, tmp_path, monkeypatch
):
    from pfdem.driver.simulation import SimulationDivergedError
    from pfdem.scenarios.packing import scenario as module

    with pytest.raises(module.PackingDEMError) as info:  # the first equilibrium needs ~300
        Packing(load_config(examples_dir / "packing.toml",
                            [*QUIET, "packing.dem_max_iterations=100"])).couple()  # fmt: skip
    assert info.value.status == "NOT_CONVERGED"
    calls = {"n": 0}
    original = module.Packing.dem_equilibrium

    def failing_later(self, polygons):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == 4:
            raise module.PackingDEMError("NOT_CONVERGED", "DEM equilibrium NOT_CONVERGED")
        return original(self, polygons)

    monkeypatch.setattr(module.Packing, "dem_equilibrium", failing_later)
    out = tmp_path / "dem"
    with pytest.raises(SimulationDivergedError, match="NOT_CONVERGED"):
        overrides = [*SHORT, "run.end_time_s=30000", "output.checkpoint_interval_s=10000"]
        pfdem.run(examples_dir / "packing.toml", out, overrides)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "failed" and "NOT_CONVERGED" in meta["error"]
    monkeypatch.setattr(module.Packing, "dem_equilibrium", original)
    resumed = pfdem.api.resume(out, progress=False)
    assert resumed.summary["status"] == "completed"


def test_each_coupling_bounds_the_tilt_and_warns_beyond_the_travelling_wave(examples_dir, caplog):
    """The packing's a_s exists only after a DEM equilibrium: the coupling bounds |e_d| by
    max(k_diss a_s,max, k_prec (a_s,max - 1)) and warns (once) beyond 2h/3."""
    quiet = Packing(load_config(examples_dir / "packing.toml", QUIET))
    with caplog.at_level(logging.WARNING, logger="pfdem.scenarios.packing.scenario"):
        quiet.couple()
    p, a_max = quiet.model.params, float(quiet.model.solid_activity.max())
    expected = max(p.k_diss * a_max, p.k_prec * (a_max - 1.0)) / p.barrier_height
    assert quiet.contact["largest_tilt_over_barrier"] == pytest.approx(expected, rel=1e-12)
    assert expected < 2.0 / 3.0 and not caplog.records  # the example stays inside

    fast = Packing(load_config(examples_dir / "packing.toml", [*QUIET, "chemistry.k_diss=0.05"]))
    with caplog.at_level(logging.WARNING, logger="pfdem.scenarios.packing.scenario"):
        fast.couple()
        fast.couple()
    assert fast.contact["largest_tilt_over_barrier"] > 2.0 / 3.0
    (record,) = [r for r in caplog.records if "travelling-wave" in r.getMessage()]
    assert "chemistry.k_diss = 0.05" in record.getMessage()
    assert "packing.stress_pa" in record.getMessage()
