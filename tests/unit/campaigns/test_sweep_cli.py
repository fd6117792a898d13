"""``pfdem sweep --dry-run`` validates every case without running any."""

from __future__ import annotations

from pathlib import Path

import pytest

from pfdem.cli import main

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "planar_front.toml"


def _campaign(tmp_path: Path, lengths: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(
        f'[campaign]\nname = "c"\nbase = "{EXAMPLE.as_posix()}"\nquantity = "front_speed_m_per_s"\n'
        f'[axes]\n"planar_front.length_cells" = [{lengths}]\n',
        encoding="utf-8",
    )
    return path


def test_dry_run_lists_valid_cases(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(_campaign(tmp_path, "64, 128")), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "length_cells=64: ok" in out and "c: 3 case(s), all valid" in out
    assert not (tmp_path / "runs").exists()


def test_dry_run_exits_2_naming_the_invalid_case(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sweep", str(_campaign(tmp_path, "64, 4")), "--dry-run"]) == 2
    captured = capsys.readouterr()
    line = next(x for x in captured.out.splitlines() if x.startswith("length_cells=4"))
    assert "invalid" in line and "planar_front.length_cells" in line and ">= 8" in line
    assert "1 of 3 case(s) invalid" in captured.err
