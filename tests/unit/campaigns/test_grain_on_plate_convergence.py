"""Refitting two grain-on-plate campaigns over one window and checking |Δn|."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.campaigns.grain_on_plate_convergence import (
    _matches,
    _where,
    compare,
    initial_strains,
    main,
    table,
)
from pfdem.plots.grain_on_plate_campaign import CaseRun

DAY = 86400.0
GROUP = "connected, pore ×100, harmonic"


def case(ratio: float, n: float, days: float, rows: int) -> CaseRun:
    t = np.linspace(0.0, days * DAY, rows + 1)
    eps = np.power((n + 1.0) * 1e-9 * t, 1.0 / (n + 1.0))
    summary = {"spiers_offset_eps0": 0.045, "mass_balance_relative_error": 1e-11}
    return CaseRun(ratio, GROUP, {"time_s": t, "strain": eps}, summary, None)  # type: ignore[arg-type]


def test_cases_are_refitted_over_the_shorter_run_and_checked():
    a = [case(0.5, 0.30, 30.0, 200), case(16.0, 0.80, 30.0, 200)]
    b = [case(0.5, 0.32, 10.0, 200), case(16.0, 0.90, 10.0, 200), case(2.0, 0.4, 10.0, 200)]
    lines, ok = compare(a, b, None, tolerance=0.05)
    assert lines[0].startswith("window: t ≤ 10 days")
    rows = [line for line in lines if line.startswith("| 0.5 ") or line.startswith("| 16 ")]
    assert len(rows) == 2 and not ok  # ratio 2 is only in B; Δn = 0.10 at 16 fails
    assert "+0.0200" in rows[0] and rows[0].endswith("yes |")
    assert "+0.1000" in rows[1] and rows[1].endswith("NO |")
    assert compare(a[:1], b[:1], 5 * DAY, tolerance=0.05)[1]
    with pytest.raises(ValueError, match="no case in common"):
        compare(a[:1], b[2:], None, tolerance=0.05)


def test_where_filters_on_the_run_config():
    config = {"grain_on_plate": {"coupling_interval_s": 4320.0, "diffusivity_map": "authors"}}
    assert _matches(config, _where(["grain_on_plate.coupling_interval_s=4320"], "--a-where"))
    assert not _matches(config, [("grain_on_plate.coupling_interval_s", "8640")])
    assert _matches(config, [("grain_on_plate.diffusivity_map", "authors")])
    assert not _matches(config, [("grain_on_plate.face_mean", "harmonic")])
    with pytest.raises(ValueError, match="KEY=VALUE"):
        _where(["grain_on_plate.coupling_interval_s"], "--a-where")


def test_bad_input_exits_2(tmp_path, capsys):
    assert main([str(tmp_path / "missing"), str(tmp_path)]) == 2
    assert main([str(tmp_path), str(tmp_path), "--tolerance", "0"]) == 2
    assert "tolerance" in capsys.readouterr().err


def test_table_of_one_campaign_refits_over_the_window():
    lines = table([case(0.5, 0.30, 30.0, 200), case(16.0, 0.80, 30.0, 200)], 10 * DAY)
    assert lines[0] == "window: t ≤ 10 days; level times: first_row" and len(lines) == 6
    assert lines[4].startswith("| 0.5 | " + GROUP + " | 0.3000 ")
    assert lines[5].startswith("| 16 | " + GROUP + " | 0.8000 ")


def test_levels_are_timed_by_their_coupling_unless_row_times():
    # couplings every 0.1 day, rows every 0.15 day: each row carries the latest coupling's
    # strain and time (series.csv's coupling_time_s)
    t_c = np.arange(0, 301) * 0.1 * DAY
    t_r = np.arange(0, 201) * 0.15 * DAY
    latest = np.searchsorted(t_c, t_r, side="left") - 1
    latest[0] = 0
    eps_c = np.power(1.5 * 1e-9 * t_c, 1.0 / 1.5)  # n = 0.5
    series = {"time_s": t_r, "strain": eps_c[latest], "coupling_time_s": t_c[latest]}
    run = CaseRun(0.5, GROUP, series, {"spiers_offset_eps0": 0.045}, None)  # type: ignore[arg-type]
    exact = table([run], None)
    assert exact[0].endswith("level times: coupling")
    assert exact[4].startswith("| 0.5 | " + GROUP + " | 0.5000 | 0.5000 | 0.5000 ")
    lagged = table([run], None, row_times=True)
    assert lagged[0].endswith("level times: first_row")
    assert not lagged[4].startswith("| 0.5 | " + GROUP + " | 0.5000 ")


def test_initial_strains_of_new_and_old_run_folders(tmp_path):
    from types import SimpleNamespace

    from pfdem.scenarios.grain_on_plate.geometry import initial_contact_strain

    series = {"time_s": np.zeros(1), "strain": np.zeros(1), "overlap_width_m": np.array([84e-6])}
    new = {"spiers_offset_eps0": 0.0464, "spiers_offset_nominal_eps0": 0.045}
    assert initial_strains(CaseRun(0.5, GROUP, series, new, None)) == (0.0464, 0.045)  # type: ignore[arg-type]
    # a folder written before the run's own ε₀: spiers_offset_eps0 was d₀/2R; measure it
    old = {"spiers_offset_eps0": 0.045}
    (tmp_path / "config.toml").write_text("[grain_on_plate]\ngrain_radius_m = 1e-4\n")
    folder = SimpleNamespace(path=tmp_path)
    measured, nominal = initial_strains(CaseRun(0.5, GROUP, series, old, folder))  # type: ignore[arg-type]
    assert nominal == 0.045
    assert measured == pytest.approx(initial_contact_strain(1e-4, 84e-6), rel=1e-12)
    assert measured == pytest.approx((1e-4 - np.sqrt(1e-8 - 42e-6**2)) / 2e-4, rel=1e-12)
    # nothing to measure from: d₀/2R for both
    assert initial_strains(CaseRun(0.5, GROUP, {"time_s": np.zeros(1)}, old, None)) == (
        0.045,
        0.045,
    )  # type: ignore[arg-type]
