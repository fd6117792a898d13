"""VTK series written snapshot by snapshot: files placed atomically, each .pvd valid XML after
every write, later entries dropped when a resumed run rewrites a snapshot."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

import pytest

from pfdem.io.atomic import TMP_MARK
from pfdem.io.vtk_series import pvd_entries, write_extra_vtk


def two_series(stem: Path) -> dict[str, Path]:
    written = {}
    for series in ("a_bodies", "a_links"):
        path = stem.with_name(f"{stem.name}_{series}.vtu")
        path.write_text(f"<{series} {stem.name}/>")
        written[series] = path
    return written


def test_each_snapshot_is_placed_and_indexed(tmp_path):
    for index, time_s in enumerate((0.0, 10.0, 20.0)):
        placed = write_extra_vtk(tmp_path, index, time_s, two_series)
        assert sorted(placed) == ["a_bodies", "a_links"]
        for series in placed:
            entries = pvd_entries(tmp_path / f"{series}.pvd")  # parses after every write
            assert entries == [(10.0 * k, f"{series}_{k:04d}.vtu") for k in range(index + 1)]
    assert (tmp_path / "a_links_0002.vtu").read_text().startswith("<a_links .snapshot_0002.")
    assert not list(tmp_path.glob(f"*{TMP_MARK}*"))


def test_rewriting_a_snapshot_drops_the_later_entries(tmp_path):
    for index in range(4):
        write_extra_vtk(tmp_path, index, 10.0 * index, two_series)
    write_extra_vtk(tmp_path, 2, 21.0, two_series)  # a resumed run, from a checkpoint at 1
    assert pvd_entries(tmp_path / "a_bodies.pvd") == [
        (0.0, "a_bodies_0000.vtu"),
        (10.0, "a_bodies_0001.vtu"),
        (21.0, "a_bodies_0002.vtu"),
    ]


def test_a_failed_write_leaves_the_series_as_it_was(tmp_path):
    write_extra_vtk(tmp_path, 0, 0.0, two_series)
    before = (tmp_path / "a_bodies.pvd").read_bytes()

    def half_written(stem: Path) -> dict[str, Path]:
        stem.with_name(stem.name + "_a_bodies.vtu").write_text("<trunc")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_extra_vtk(tmp_path, 1, 10.0, half_written)
    assert (tmp_path / "a_bodies.pvd").read_bytes() == before
    ElementTree.parse(tmp_path / "a_bodies.pvd")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "a_bodies.pvd",
        "a_bodies_0000.vtu",
        "a_links.pvd",
        "a_links_0000.vtu",
    ]


def test_a_file_not_named_from_the_stem_is_refused(tmp_path):
    def elsewhere(stem: Path) -> dict[str, Path]:
        path = stem.parent / "mine.vtu"
        path.write_text("x")
        return {"mine": path}

    with pytest.raises(ValueError, match="must be named from the stem"):
        write_extra_vtk(tmp_path, 0, 0.0, elsewhere)
