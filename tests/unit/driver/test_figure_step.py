"""The figures of a finished run start before its last files are on disk, and summary.json
comes once they are; errors on either side end as before."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import pfdem
import pfdem.driver.runner as runner
import pfdem.plots.run_figures as run_figures
from conftest import PLANAR_FRONT, PLANAR_FRONT_SHORT
from pfdem.driver.simulation import Simulation
from pfdem.plots.figure_process import FigureProcess

EXAMPLE, SHORT = PLANAR_FRONT, PLANAR_FRONT_SHORT


def _watch_the_last_files(monkeypatch, events: list[str], out: Path) -> None:
    wait = Simulation.wait_for_files

    def watched(self):  # type: ignore[no-untyped-def]
        events.append("files waited for")
        assert not (out / "summary.json").exists()
        wait(self)
        events.append("files on disk")

    monkeypatch.setattr(Simulation, "wait_for_files", watched)


def test_in_process_the_figures_are_drawn_while_the_last_files_are_written(tmp_path, monkeypatch):
    events: list[str] = []
    out = tmp_path / "run"
    _watch_the_last_files(monkeypatch, events, out)
    draw = run_figures.draw_finished_run

    def drawn(run_dir, record):  # type: ignore[no-untyped-def]
        assert record is not None  # from memory
        events.append("figures drawn")
        return draw(run_dir, record)

    monkeypatch.setattr(run_figures, "draw_finished_run", drawn)
    result = pfdem.run(EXAMPLE, out, SHORT)
    assert events == ["figures drawn", "files waited for", "files on disk"]
    meta = json.loads((out / "meta.json").read_text())
    assert meta["figures_drawn_by"] == "run process" and meta["files_wait_s"] >= 0.0
    assert meta["figures_wall_time_s"] > 0.0 and sorted((out / "figures").iterdir())
    assert result.summary == json.loads((out / "summary.json").read_text())


def test_the_figure_process_gets_the_run_before_the_last_files_are_written(tmp_path, monkeypatch):
    events: list[str] = []
    out = tmp_path / "run"
    _watch_the_last_files(monkeypatch, events, out)
    start, finish = FigureProcess.start_drawing, FigureProcess.finish_drawing

    def started(self, run_dir, record):  # type: ignore[no-untyped-def]
        events.append("handed over")
        start(self, run_dir, record)

    def finished(self):  # type: ignore[no-untyped-def]
        assert (out / "summary.json").exists()
        events.append("figures on disk")
        return finish(self)

    preview = FigureProcess.preview

    def previewed(self, record):  # type: ignore[no-untyped-def]
        assert record.first_snapshot is record.last_snapshot and record.first_snapshot.time_s == 0
        assert not record.summary and not record.series  # the run has not stepped yet
        events.append("preview")
        preview(self, record)

    monkeypatch.setattr(FigureProcess, "preview", previewed)
    monkeypatch.setattr(FigureProcess, "start_drawing", started)
    monkeypatch.setattr(FigureProcess, "finish_drawing", finished)
    monkeypatch.setattr(runner, "allowed_cores", lambda: 2)
    pfdem.run(EXAMPLE, out, SHORT, figures_in_child=True)
    assert events == [
        "preview",
        "handed over",
        "files waited for",
        "files on disk",
        "figures on disk",
    ]
    meta = json.loads((out / "meta.json").read_text())
    assert meta["figures_drawn_by"] == "child process"
    assert meta["figures_prepared"] == 0  # planar_front lists no FIGURES: drawn afresh
    assert sorted(p.name for p in (out / "figures").iterdir())


def test_a_figure_error_is_raised_after_the_results_are_written(tmp_path, monkeypatch):
    def broken(run_dir, record):  # type: ignore[no-untyped-def]
        raise ValueError("cannot draw")

    monkeypatch.setattr(run_figures, "draw_finished_run", broken)
    with pytest.raises(ValueError, match="cannot draw"):
        pfdem.run(EXAMPLE, tmp_path / "run", SHORT)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert json.loads((tmp_path / "run" / "meta.json").read_text())["status"] == "completed"


@pytest.mark.parametrize("cores", [1, 2])
def test_a_failed_last_write_fails_the_run_and_stops_the_figure_process(
    tmp_path, monkeypatch, cores
):
    closed: list[bool] = []
    close = FigureProcess.close

    def closing(self):  # type: ignore[no-untyped-def]
        closed.append(self._drawing is not None)  # a drawing handed over, not waited for
        close(self)

    def full(self):  # type: ignore[no-untyped-def]
        self.abandon_files()
        raise OSError(28, "No space left on device", "series.csv")

    monkeypatch.setattr(FigureProcess, "close", closing)
    monkeypatch.setattr(Simulation, "wait_for_files", full)
    monkeypatch.setattr(runner, "allowed_cores", lambda: cores)
    with pytest.raises(OSError, match="No space left"):
        pfdem.run(EXAMPLE, tmp_path / "run", SHORT, figures_in_child=True)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["status"] == "failed" and "No space left" in meta["error"]
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert closed == ([True] if cores == 2 else [])
