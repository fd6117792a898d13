"""Config loading, overrides and validation messages."""

from __future__ import annotations

import pytest

from pfdem.config import ConfigError, load_config, parse_override

BASE = {
    "run": {"scenario": "planar_front", "end_time_s": 1000.0},
    "planar_front": {"length_cells": 64},
}


def test_defaults_filled_and_round_trip():
    cfg = load_config(BASE)
    assert cfg.phase_field.interface_width_cells == 6.0
    assert cfg.chemistry.c_eq_mol_per_m3 == 730.0
    again = load_config(cfg.to_mapping())
    assert again == cfg
    import tomllib

    assert tomllib.loads(cfg.to_toml())["planar_front"]["length_cells"] == 64


def test_overrides_convert_types():
    cfg = load_config(
        BASE,
        [
            "run.end_time_s=5e3",
            "planar_front.width_cells=3",
            "output.vtk=false",
            "numerics.diffusion_solver=amg",
        ],
    )
    assert cfg.run.end_time_s == 5000.0
    assert cfg.scenario.width_cells == 3  # type: ignore[attr-defined]
    assert cfg.output.vtk is False
    assert cfg.numerics.diffusion_solver == "amg"
    assert parse_override("a.b=[1, 2]") == ("a", "b", [1, 2])


def test_unknown_key_lists_valid_keys():
    with pytest.raises(ConfigError, match=r"unknown key\(s\) phase_field.widht.*valid keys"):
        load_config(BASE, ["phase_field.widht=4"])


def test_unknown_section_rejected():
    with pytest.raises(ConfigError, match=r"unknown section\(s\) \[physics\]"):
        load_config({**BASE, "physics": {}})


def test_unknown_scenario_lists_valid():
    with pytest.raises(ConfigError, match="planar_front"):
        load_config({"run": {"scenario": "nope", "end_time_s": 1.0}})


@pytest.mark.parametrize(
    ("override", "pattern"),
    [
        ("phase_field.interface_width_cells=2", r"interface_width_cells = 2.0 .*>= 3"),
        ("planar_front.cell_size_m=-1e-6", r"cell_size_m = -1e-06 .*> 0"),
        ("run.end_time_s=nan", r"end_time_s = nan: must be a finite number; allowed > 0"),
        ("chemistry.k_diss=-0.1", r"k_diss = -0.1 .*>= 0"),
        ("numerics.diffusion_solver=cholesky", r"one of 'lu', 'amg'"),
        ("planar_front.width_cells=2.5", r"expected an integer"),
    ],
)
def test_bad_values_name_key_value_and_range(override, pattern):
    with pytest.raises(ConfigError, match=pattern):
        load_config(BASE, [override])


def test_cross_field_check():
    with pytest.raises(ConfigError, match="2 interface widths"):
        load_config(BASE, ["planar_front.length_cells=16"])


def test_missing_required_key():
    with pytest.raises(ConfigError, match="missing required key run.end_time_s"):
        load_config({"run": {"scenario": "planar_front"}})


def test_bad_override_syntax():
    with pytest.raises(ConfigError, match="section.key=value"):
        load_config(BASE, ["end_time_s"])


def test_non_table_entries_are_config_errors():
    with pytest.raises(ConfigError, match=r"run = 3: every top-level entry must be a table"):
        load_config({"run": 3})
    with pytest.raises(ConfigError, match=r"foo = 1"):
        load_config({**BASE, "foo": 1})


def test_config_reference_doc_is_current(examples_dir):
    from pfdem.config import reference_markdown

    doc = (examples_dir.parent / "docs" / "config.md").read_text()
    assert doc.strip() == reference_markdown().strip(), "regenerate: python -m pfdem.config"


def test_python_m_pfdem_config_prints_the_reference():
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "pfdem.config"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and proc.stdout.startswith("# Configuration reference")


def test_mapping_overrides_take_values_as_they_are():
    cfg = load_config(BASE, {"run.end_time_s": 5, "planar_front.tilt": 0.2})
    assert cfg.run.end_time_s == 5.0 and cfg.scenario.tilt == 0.2  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="must look like section.key"):
        load_config(BASE, {"end_time_s": 5})
