"""series.csv written from a growing list of rows: the same bytes as formatting every row
each time (csv.DictWriter of the repr of each value), rows formatted once."""

from __future__ import annotations

import csv
import io
import math

from pfdem.io.run_folder import RunFolder, SeriesText


def _reference(rows: list[dict[str, float]]) -> str:
    columns = list(dict.fromkeys(k for row in rows for k in row))
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: repr(float(row.get(k, math.nan))) for k in columns})
    return out.getvalue()


def test_a_growing_series_gives_the_text_of_all_its_rows() -> None:
    series = SeriesText()
    rows: list[dict[str, float]] = []
    for k in range(7):
        rows.append({"time_s": 0.1 * k, "x_m": 1e-7 * k**2, "y": -0.0 if k == 3 else k / 3})
        assert series.text(list(rows)) == _reference(rows)


def test_a_new_column_or_other_rows_are_formatted_again() -> None:
    series = SeriesText()
    rows = [{"a": 1.0}, {"a": 2.0}]
    assert series.text(rows) == _reference(rows)
    wider = [*rows, {"a": 3.0, "b": 4.0}]  # an earlier row lacks b: NaN there
    assert series.text(wider) == _reference(wider)
    assert "nan" in series.text(wider)
    resumed = [{"a": 9.0}]  # fewer rows, other objects (a resume from an earlier state)
    assert series.text(resumed) == _reference(resumed)
    same_count = [{"a": 5.0}, {"a": 6.0}]
    series.text(same_count[:1])
    replaced = [{"a": 7.0}, {"a": 8.0}]  # as many rows as seen, but not the same ones
    assert series.text(replaced) == _reference(replaced)


def test_the_folder_writes_and_reads_the_series(tmp_path) -> None:
    folder = RunFolder(tmp_path)
    rows = [{"time_s": 0.0, "v": 1.5}, {"time_s": 1.0, "v": 2.5}]
    folder.write_series(rows[:1])
    folder.write_series(rows)
    assert (tmp_path / "series.csv").read_bytes().decode() == _reference(rows)
    assert list(folder.read_series()["v"]) == [1.5, 2.5]
