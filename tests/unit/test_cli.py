"""The pfdem command line: every subcommand has --help; errors are clear and exit 2."""

from __future__ import annotations

import json

import pytest

from pfdem.cli import main

SUBCOMMANDS = ["run", "sweep", "plot", "verify", "bench", "calibrate"]


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_has_help(name, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([name, "--help"])
    assert exit_info.value.code == 0
    assert f"pfdem {name}" in capsys.readouterr().out


def test_bad_override_is_exit_2_with_key_value_and_range(examples_dir, capsys, tmp_path):
    code = main(
        [
            "run",
            str(examples_dir / "indentation.toml"),
            "--out",
            str(tmp_path / "r"),
            "--set",
            "indentation.pressure_pa=-1",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert "indentation.pressure_pa = -1.0" in err and "> 0" in err
    assert not (tmp_path / "r").exists(), "nothing may be computed or written for bad input"


def test_missing_config_file(capsys):
    assert main(["run", "nope.toml"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_run_writes_folder_and_plot_redraws(examples_dir, tmp_path, capsys):
    out = tmp_path / "pf"
    code = main(
        [
            "run",
            str(examples_dir / "planar_front.toml"),
            "--out",
            str(out),
            "--no-progress",
            "--set",
            "run.end_time_s=86400",
        ]
    )
    assert code == 0 and "completed" in capsys.readouterr().out
    meta = json.loads((out / "meta.json").read_text())
    assert meta["command"].startswith("pfdem ") or "run" in meta["command"]
    figure = out / "figures" / "front_position.png"
    figure.unlink()
    assert main(["plot", str(out)]) == 0
    assert figure.is_file()


def test_verify_json_is_one_object(capsys):
    code = main(["verify", "--json", "--case", "tilt_sign"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0
    case = payload["cases"]["tilt_sign"]
    assert set(case) >= {"error", "threshold", "passed"} and case["passed"] is True


def test_every_option_of_every_subcommand_has_help():
    import argparse

    from pfdem.cli import build_parser

    parser = build_parser()
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    assert set(SUBCOMMANDS) <= set(commands.choices)
    for name, sub in commands.choices.items():
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help and action.help.strip(), f"pfdem {name} {action.dest}: no help"
            assert "%%" not in sub.format_help(), f"pfdem {name} --help prints '%%'"
