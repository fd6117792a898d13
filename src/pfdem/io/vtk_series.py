"""VTK time series of a run, written at each snapshot while it runs (ParaView plays them).

A series ``NAME`` is the files of its snapshots in ``fields/`` and their index ``NAME.pvd``
(a ParaView collection: one ``DataSet`` per file with its simulated time in s). The field
snapshots are the series ``snapshots`` (``snapshot_NNNN.vti``, VTK image data of every field,
:func:`write_image_vtk`); a scenario adds its own series through
:meth:`pfdem.scenarios.base.Scenario.extra_vtk_writer` (the packing: ``dem_bodies`` and
``dem_contacts``, ``dem_bodies_NNNN.vtu`` ...), written by :func:`write_extra_vtk` at the same
snapshots.

Every file, the index included, is written beside its target and renamed onto it
(:mod:`pfdem.io.atomic`): a run killed at any point leaves each series as it was after its
last complete snapshot, every .pvd valid XML. The index keeps the entries of the snapshots
before the one written and drops the later ones, so a resumed run, which rewrites the
snapshots after its checkpoint, continues each series without duplicates.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
from numpy.typing import NDArray

from pfdem.io.atomic import TMP_MARK, atomic_path, write_text

FIELD_SERIES = "snapshots"
"""The series of the field snapshots: ``snapshot_NNNN.vti`` indexed by ``snapshots.pvd``."""

ExtraVtkWriter = Callable[[Path], Mapping[str, Path]]
"""``writer(stem)`` writes VTK files whose names start with ``stem.name`` and returns them by
series name (see :meth:`pfdem.scenarios.base.Scenario.extra_vtk_writer`)."""


def series_file_name(series: str, index: int, suffix: str) -> str:
    """The file of snapshot ``index`` in ``series`` (``dem_bodies_0003.vtu``); the field
    series keeps its names ``snapshot_NNNN.vti``."""
    stem = "snapshot" if series == FIELD_SERIES else series
    return f"{stem}_{index:04d}{suffix}"


def pvd_entries(pvd: Path) -> list[tuple[float, str]]:
    """(time in s, file) of every DataSet of the collection ``pvd``; [] if there is none."""
    if not pvd.is_file():
        return []
    root = ElementTree.parse(pvd).getroot()
    return [(float(e.get("timestep", "nan")), e.get("file", "")) for e in root.iter("DataSet")]


def update_pvd(folder: Path, series: str, time_s: float, file_name: str) -> Path:
    """Index ``file_name`` at ``time_s`` in ``folder/<series>.pvd``, after the entries of
    earlier snapshots (later ones, left by a run that is being resumed, are dropped)."""
    pvd = folder / f"{series}.pvd"
    try:
        kept = [(t, f) for t, f in pvd_entries(pvd) if f < file_name]
    except (ElementTree.ParseError, ValueError):
        kept = []  # not written by pfdem (its writes are atomic): rebuilt from here on
    kept.append((float(time_s), file_name))
    write_text(pvd, pvd_text(kept))
    return pvd


def pvd_text(entries: Iterable[tuple[float, str]]) -> str:
    """A ParaView collection (.pvd) of (time in s, file relative to the .pvd) entries."""
    from pfdem.io.vtk_xml import quote_attr  # here, not on the run's import path

    rows = (f'    <DataSet timestep="{t!r}" part="0" file={quote_attr(f)}/>' for t, f in entries)
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
        *rows,
        "  </Collection>",
        "</VTKFile>",
    ]
    return "\n".join(lines) + "\n"


def _publish(written: Path, target: Path) -> None:
    with written.open("rb") as fh:
        os.fsync(fh.fileno())
    os.replace(written, target)


@contextlib.contextmanager
def _tmp_stem(folder: Path, name: str) -> Iterator[Path]:
    """A hidden temporary stem in ``folder``; files starting with it are removed on exit."""
    stem = folder / f".{name}.{secrets.token_hex(4)}{TMP_MARK}"
    try:
        yield stem
    finally:
        for left in folder.glob(f"{stem.name}*"):
            left.unlink(missing_ok=True)


def write_image_vtk(
    folder: Path,
    index: int,
    time_s: float,
    coords: Mapping[str, NDArray[np.float64]],
    cell_data: Mapping[str, NDArray[np.float64]],
) -> Path:
    """Write ``snapshot_NNNN.vti`` (cell data on the snapshot's uniform grid, 2-D grids as one
    layer of cells: :func:`pfdem.io.vtk_xml.write_image_data`) and index it in
    ``snapshots.pvd``; return the file."""
    from pfdem.io.vtk_xml import write_image_data

    spatial = [v for k, v in coords.items() if k != "phase"]
    spacing = [float(v[1] - v[0]) if v.size > 1 else 1.0 for v in spatial]
    origin = [float(v[0] - s / 2) for v, s in zip(spatial, spacing, strict=True)]
    while len(spacing) < 3:
        spacing.append(spacing[0])
        origin.append(0.0)
    target = folder / series_file_name(FIELD_SERIES, index, ".vti")
    with atomic_path(target) as tmp:
        write_image_data(tmp, origin, spacing, cell_data)
    update_pvd(folder, FIELD_SERIES, time_s, target.name)
    return target


def write_extra_vtk(
    folder: Path, index: int, time_s: float, writer: ExtraVtkWriter
) -> dict[str, Path]:
    """Run a scenario's ``writer`` for snapshot ``index``, move each file it wrote onto
    ``<series>_NNNN<suffix>`` and index it in ``<series>.pvd``; return the files by series."""
    placed: dict[str, Path] = {}
    with _tmp_stem(folder, series_file_name(FIELD_SERIES, index, "")) as stem:
        written = dict(writer(stem))
        for series, path in written.items():
            if series == FIELD_SERIES or not path.name.startswith(stem.name):
                raise ValueError(
                    f"extra VTK series {series!r}: its file must be named from the stem "
                    f"{stem.name!r} (got {path.name!r}) and the series must not be "
                    f"{FIELD_SERIES!r}"
                )
        for series, path in written.items():
            target = folder / series_file_name(series, index, path.suffix)
            _publish(path, target)
            placed[series] = target
    for series, target in placed.items():
        update_pvd(folder, series, time_s, target.name)
    return placed
