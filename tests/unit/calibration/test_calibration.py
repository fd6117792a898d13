"""Calibration: bad CSVs fail before compute; a known κ_c·w is recovered from model data."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

import pfdem
from pfdem.calibration.data import read_rate_csv
from pfdem.calibration.envelopes import fit_data
from pfdem.calibration.search import calibrate
from pfdem.config import ConfigError, load_config

SHORT = ["run.end_time_s=86400", "chemistry.k_diss=0.03"]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("pressure_pa,rate\n1e8,1e-11\n", "missing column"),
        ("pressure_pa,rate_m_per_s\n1e8,1e-11\n2e8,\n3e8,3e-11\n", r":3: rate_m_per_s is missing"),
        (
            "pressure_pa,rate_m_per_s\n1e8,1e-11\n-2e8,2e-11\n3e8,3e-11\n",
            r":3: pressure_pa = -2e8 .*> 0",
        ),
        ("pressure_pa,rate_m_per_s\n1e8,1e-11\n2e8,0\n3e8,3e-11\n", r"rate_m_per_s = 0 .*> 0"),
        ("pressure_pa,rate_m_per_s\n1e8,abc\n2e8,2e-11\n3e8,3e-11\n", "not a number"),
        ("pressure_pa,rate_m_per_s\n1e8,1e-11\n", "at least 3"),
    ],
)
def test_bad_csv_is_a_clear_error(tmp_path, text, pattern):
    with pytest.raises(ConfigError, match=pattern):
        read_rate_csv(_write(tmp_path / "d.csv", text))


def test_envelopes_hold_75_percent(tmp_path):
    rng = np.random.default_rng(0)
    p = np.linspace(50e6, 350e6, 40)
    y = 1e-19 * p**1.3 * np.exp(rng.normal(0, 0.3, p.size))
    lines = "\n".join(f"{a},{b}" for a, b in zip(p, y, strict=True))
    data = read_rate_csv(_write(tmp_path / "d.csv", "pressure_pa,rate_m_per_s\n" + lines + "\n"))
    for env in fit_data(data).values():
        f = env.fit.predict(p)
        assert np.mean(y <= env.upper_factor * f) == pytest.approx(0.75, abs=0.03)
        assert np.mean(y >= env.lower_factor * f) == pytest.approx(0.75, abs=0.03)


def test_recovers_known_kappa_w_from_model_data(examples_dir, tmp_path, caplog):
    true_kw = 6e-18
    rows = []
    for pressure in (100e6, 150e6, 200e6, 250e6, 300e6):
        result = pfdem.run(
            examples_dir / "indentation.toml",
            tmp_path / f"synthetic_{pressure:g}",
            [
                *SHORT,
                f"indentation.diffusivity_times_width_m3_per_s={true_kw}",
                f"indentation.pressure_pa={pressure}",
                "output.figures=false",
                "output.vtk=false",
            ],
            progress=False,
        )
        rows.append(f"{pressure},{result.summary['rate_m_per_s']}")
    data = read_rate_csv(_write(tmp_path / "d.csv", "pressure_pa,rate_m_per_s\n" + "\n".join(rows)))
    base = load_config(examples_dir / "indentation.toml", SHORT)
    assert base.scenario.diffusivity_times_width_m3_per_s == 4e-18  # type: ignore[attr-defined]
    with caplog.at_level(logging.INFO, logger="pfdem.calibration"):
        result = calibrate(data, base, tmp_path / "cal")
    assert result.converged
    assert result.kappa_w_m3_per_s == pytest.approx(true_kw, rel=0.05)
    # progress: one line per simulated run and per iteration of the search
    shown = [r.getMessage() for r in caplog.records if r.name.startswith("pfdem.calibration")]
    assert sum(m.startswith("run ") for m in shown) == len(result.to_dict()["runs"])
    assert any(m.startswith("iteration ") for m in shown)
    report = result.to_dict()
    assert report["diffusion_limited"] and report["sat_film_min"] >= 0.8
    json.dumps(report)  # serialisable


def test_default_base_config_is_packaged_and_matches_the_example(
    examples_dir, tmp_path, monkeypatch
):
    from pfdem.calibration.search import default_base_config

    monkeypatch.chdir(tmp_path)  # not the repository: the default must not depend on cwd
    packaged = load_config(default_base_config())
    assert packaged.to_mapping() == load_config(examples_dir / "indentation.toml").to_mapping()


def test_runs_of_an_iteration_side_by_side_give_the_serial_result(
    examples_dir, tmp_path, monkeypatch
):
    """With an executor the pressures of each iteration run at once (here on threads, with a
    stand-in model ẏ = 1e7 κ_c·w P^1.3 (1 + 0.05 ln κ_c·w/4e-18)): same points, same order."""
    import concurrent.futures as cf

    from pfdem.calibration import search
    from pfdem.campaigns.executors import Executor

    def model(job):
        _, folder, overrides = job
        values = dict(o.split("=", 1) for o in overrides)
        kw = float(values["indentation.diffusivity_times_width_m3_per_s"])
        pressure = float(values["indentation.pressure_pa"])
        rate = 1e7 * kw * pressure**1.3 * (1.0 + 0.05 * np.log(kw / 4e-18))
        return str(folder), rate, 0.9

    class Threads(Executor):
        max_in_flight = None
        lost_together = False
        description = "threads"

        def __init__(self) -> None:
            self.pool = cf.ThreadPoolExecutor(3)
            self.calls = 0

        def submit(self, fn, arg, *, key=""):
            self.calls += 1
            return self.pool.submit(fn, arg)

        def close(self) -> None:
            self.pool.shutdown()

    monkeypatch.setattr(search, "_run_point", model)
    p = np.array([100e6, 150e6, 200e6, 250e6, 300e6])
    rows = "\n".join(f"{a},{1e7 * 6e-18 * a**1.3}" for a in p)
    data = read_rate_csv(_write(tmp_path / "d.csv", "pressure_pa,rate_m_per_s\n" + rows + "\n"))
    base = load_config(examples_dir / "indentation.toml", SHORT)
    serial = calibrate(data, base, tmp_path / "serial")
    threads = Threads()
    try:
        side_by_side = calibrate(data, base, tmp_path / "parallel", executor=threads)
    finally:
        threads.close()
    assert serial.iterations >= 2 and serial.converged
    assert threads.calls == len(side_by_side.points) == len(serial.points)
    assert side_by_side.kappa_w_m3_per_s == serial.kappa_w_m3_per_s
    key = [(q.kappa_w_m3_per_s, q.pressure_pa, q.rate_m_per_s) for q in serial.points]
    assert [(q.kappa_w_m3_per_s, q.pressure_pa, q.rate_m_per_s) for q in side_by_side.points] == key
