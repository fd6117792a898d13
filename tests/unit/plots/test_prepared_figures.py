"""A figure built from the run's preview (its first snapshot) and finished with the record has
the pixels (and bytes) of a fresh draw of that record, for a finished and a partial run; the
figure saving the most is prepared first, and a preparation that fails or does not fit leaves
the figure to be drawn afresh."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

import pfdem
import pfdem.plots.prepared as prepared_module
from conftest import INDENTATION, INDENTATION_SHORT
from pfdem.io.run_data import RunRecord, Snapshot, preview_record, read_run_record
from pfdem.io.run_folder import RunFolder
from pfdem.plots import indentation
from pfdem.plots.prepared import FigureSpec, drawing_functions, prepare_figures
from pfdem.plots.redraw import Background, redraw
from pfdem.plots.style import figure_note

EXAMPLE = INDENTATION
SHORT = [*INDENTATION_SHORT, "output.figures=false"]
PARTIAL_KEYS = ("rate_m_per_s", "rate_steady_from_s", "sat_film_mean", "sat_well_mean", "regime")


@pytest.fixture(scope="module")
def record(tmp_path_factory: pytest.TempPathFactory) -> RunRecord:
    """The record of a short indentation run, read from its folder."""
    out = tmp_path_factory.mktemp("prepared") / "run"
    return read_run_record(RunFolder(pfdem.run(EXAMPLE, out, SHORT).out_dir))


def _pixels(path: Path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image)


def _assert_same_figure(fresh: Path, finished: Path) -> None:
    a, b = _pixels(fresh), _pixels(finished)
    assert a.shape == b.shape and np.array_equal(a, b), f"{finished.name}: pixels differ"
    assert fresh.read_bytes() == finished.read_bytes(), finished.name


def _draw_both(record: RunRecord, preview: RunRecord, tmp_path: Path) -> list[tuple[Path, Path]]:
    pairs = []
    for k, figure in enumerate(indentation.FIGURES):
        assert figure.prepare is not None
        fresh, finished = tmp_path / f"fresh{k}", tmp_path / f"finished{k}"
        fresh.mkdir()
        finished.mkdir()
        finish = figure.prepare(preview)  # built and drawn into memory before the record
        pairs.append((figure.draw(record, fresh), finish(record, finished)))
    return pairs


def test_the_preview_differs_from_the_record(record: RunRecord) -> None:
    # else the tests below could not see a figure left with the preview's data
    first, last = record.first_snapshot.fields, record.last_snapshot.fields
    assert float(np.max(last["a_s"])) != float(np.max(first["a_s"]))
    assert not np.array_equal(first["eta"], last["eta"])


def test_a_prepared_figure_finishes_to_the_pixels_of_a_fresh_draw(
    record: RunRecord, tmp_path: Path
) -> None:
    assert record.summary.get("rate_m_per_s") is not None  # the steady-rate line is drawn
    preview = preview_record(record.scenario, record.first_snapshot)
    for fresh, finished in _draw_both(record, preview, tmp_path):
        _assert_same_figure(fresh, finished)


def test_a_prepared_figure_of_a_partial_run_finishes_to_the_pixels_of_a_fresh_draw(
    record: RunRecord, tmp_path: Path
) -> None:
    summary = {k: v for k, v in record.summary.items() if k not in PARTIAL_KEYS}
    partial = dataclasses.replace(record, summary=summary)
    preview = preview_record(record.scenario, record.first_snapshot)
    with figure_note("PARTIAL: run interrupted, series up to t = 5400 s"):
        pairs = _draw_both(partial, preview, tmp_path)
    for fresh, finished in pairs:
        _assert_same_figure(fresh, finished)


def _cropped(snapshot: Snapshot) -> Snapshot:
    """The snapshot on a grid one column narrower."""
    coords = {k: (v[:-1] if k == "r_m" else v) for k, v in snapshot.coords.items()}
    fields = {k: v[..., :-1, :] for k, v in snapshot.fields.items()}
    return dataclasses.replace(snapshot, coords=coords, fields=fields)


def test_a_preview_on_another_grid_leaves_the_map_to_a_fresh_draw(
    record: RunRecord, tmp_path: Path
) -> None:
    assert "r_m" in record.first_snapshot.coords
    preview = preview_record(record.scenario, _cropped(record.first_snapshot))
    fields = indentation.FIGURES[-1]
    assert fields.prepare is not None
    (tmp_path / "fresh").mkdir()
    (tmp_path / "finished").mkdir()
    finished = fields.prepare(preview)(record, tmp_path / "finished")
    _assert_same_figure(fields.draw(record, tmp_path / "fresh"), finished)


def test_a_prepared_figure_is_finished_once(record: RunRecord, tmp_path: Path) -> None:
    figure = indentation.FIGURES[0]
    assert figure.prepare is not None
    finish = figure.prepare(preview_record(record.scenario, record.first_snapshot))
    finish(record, tmp_path)
    with pytest.raises(RuntimeError, match="already been finished"):
        finish(record, tmp_path)


def test_the_figure_saving_most_is_prepared_first_until_the_record_comes(
    record: RunRecord,
) -> None:
    preview = preview_record(record.scenario, record.first_snapshot)
    asked: list[int] = []

    def stop() -> bool:  # the record comes once one figure is prepared
        asked.append(len(asked))
        return len(asked) > 1

    prepared = prepare_figures(indentation.FIGURES, preview, stop)
    assert list(prepared) == [2] and len(asked) == 3  # fields.png: 0.53 s -> 0.24 s
    fields = prepared[2]
    assert isinstance(fields, prepared_module.PreparedFigure)
    assert not fields.warm  # the record came: its changing artists are drawn by the finish
    chosen = drawing_functions(indentation.FIGURES, prepared)
    assert [draw for draw, _ in chosen[:2]] == [f.draw for f in indentation.FIGURES[:2]]
    assert chosen[2] == (prepared[2], indentation.FIGURES[2].finish_seconds)


def test_a_failing_preparation_leaves_the_figure_to_be_drawn_afresh(
    record: RunRecord, capsys: pytest.CaptureFixture[str]
) -> None:
    def broken(preview: RunRecord) -> indentation.DrawOne:
        raise KeyError("no_such_field")

    figures = [FigureSpec(indentation._displacement, 0.1, broken, 0.05)]
    prepared = prepare_figures(figures, preview_record(record.scenario, record.first_snapshot))
    assert prepared == {}
    assert "preparing _displacement from the preview failed" in capsys.readouterr().err
    assert drawing_functions(figures, prepared) == [(indentation._displacement, 0.1)]


def test_without_a_preview_only_the_frame_only_figures_are_prepared(record: RunRecord) -> None:
    frame_only = [k for k, f in enumerate(indentation.FIGURES) if f.frame_only]
    assert frame_only == [0, 1]  # the time series: their axes need nothing of the run
    early = prepare_figures(indentation.FIGURES, None)
    assert sorted(early) == frame_only
    preview = preview_record(record.scenario, record.first_snapshot)
    later = prepare_figures(indentation.FIGURES, preview, done=early)
    assert sorted(later) == [2]  # the others are not built twice


def test_a_frame_only_figure_prepared_without_a_preview_finishes_to_a_fresh_draw(
    record: RunRecord, tmp_path: Path
) -> None:
    for k, figure in enumerate(indentation.FIGURES):
        if not figure.frame_only:
            continue
        assert figure.prepare is not None
        fresh, finished = tmp_path / f"fresh{k}", tmp_path / f"finished{k}"
        fresh.mkdir()
        finished.mkdir()
        finish = figure.prepare(None)
        _assert_same_figure(figure.draw(record, fresh), finish(record, finished))


def _fields_map_into(record: RunRecord, folder: Path) -> Path:
    """fields.png of ``record`` drawn afresh into a new ``folder``."""
    folder.mkdir()
    return indentation.FIGURES[-1].draw(record, folder)


def test_the_maps_fixed_ticks_are_the_locators_ticks(
    record: RunRecord, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fixed = _fields_map_into(record, tmp_path / "fixed")
    monkeypatch.setattr(indentation, "fixed_ticks", lambda ax: None)
    _assert_same_figure(_fields_map_into(record, tmp_path / "located"), fixed)


def test_the_log_bar_draws_the_ticks_of_its_locators_with_fewer_tick_objects(
    record: RunRecord, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    in_view = _fields_map_into(record, tmp_path / "in_view")
    made: dict[str, int] = {}
    for name in ("in_view", "located"):
        bar = indentation._fields_frame(record.last_snapshot).meshes[3].colorbar
        assert bar is not None
        made[name] = len(bar.ax.yaxis.get_minorticklocs())  # a tick object each, once drawn
        monkeypatch.setattr(indentation, "InView", lambda locator: locator)
    _assert_same_figure(_fields_map_into(record, tmp_path / "located"), in_view)
    assert made["in_view"] < made["located"] / 2  # main job's record: 18 of 48


def test_the_prepared_fields_map_is_saved_from_a_redraw_unless_it_gets_a_banner(
    record: RunRecord,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[int] = []

    def counted(fig: Figure, background: Background) -> np.ndarray:
        calls.append(len(background.changing))
        return redraw(fig, background)

    monkeypatch.setattr(prepared_module, "redraw", counted)
    fields = indentation.FIGURES[-1]
    assert fields.prepare is not None
    preview = preview_record(record.scenario, record.first_snapshot)
    fields.prepare(preview)(record, tmp_path)
    # 4 meshes with 4 spines each, the 3 data-scaled colour bars, the title
    assert calls == [4 * 5 + 3 + 1]
    with figure_note("partial run"):
        fields.prepare(preview)(record, tmp_path)
    assert len(calls) == 1  # drawn whole: the banner moves the axes


def test_with_time_left_the_prepared_map_is_warmed_up_and_finishes_to_a_fresh_draw(
    record: RunRecord, tmp_path: Path
) -> None:
    preview = preview_record(record.scenario, record.first_snapshot)
    prepared = prepare_figures(indentation.FIGURES, preview)  # the record never comes first
    fields = prepared[2]
    assert isinstance(fields, prepared_module.PreparedFigure) and fields.warm
    (tmp_path / "fresh").mkdir()
    (tmp_path / "finished").mkdir()
    fresh = indentation.FIGURES[2].draw(record, tmp_path / "fresh")
    _assert_same_figure(fresh, fields(record, tmp_path / "finished"))
