"""The run folder: the self-describing output of one run (see README, "Run folder").

    config.toml      resolved configuration (every default filled in)
    meta.json        version, git hash, command, seed, host, start/end, status
    summary.json     scalar results in SI, keys carry units (``rate_m_per_s``)
    series.csv       time series, one row per output time, SI column names with units
    fields/          netCDF snapshots (``snapshot_0000.nc`` ..., CF time coordinate ``time``),
                     VTK image data (.vti) and their ParaView index ``snapshots.pvd``, and
                     the scenario's own VTK series (:mod:`pfdem.io.vtk_series`)
    checkpoint.npz   last checkpoint (state of the model and of the driver)
    figures/         the scenario's figures (:mod:`pfdem.io.run_data`: drawn from memory at the
                     end of a run, redrawn from the files above by ``pfdem plot``)

Every file is written atomically (:mod:`pfdem.io.atomic`); while a run writes the folder it
holds the folder's lock (:mod:`pfdem.io.lock`).
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import math
import platform
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from pfdem import __version__
from pfdem.io.atomic import (
    atomic_path,
    remove_orphan_tmp_files,
    write_json,
    write_text,
    write_with,
)
from pfdem.io.vtk_series import FIELD_SERIES, ExtraVtkWriter, write_extra_vtk, write_image_vtk

CONFIG_FILE = "config.toml"
META_FILE = "meta.json"
SUMMARY_FILE = "summary.json"
SERIES_FILE = "series.csv"
CHECKPOINT_FILE = "checkpoint.npz"
FIELDS_DIR = "fields"
FIGURES_DIR = "figures"
PVD_FILE = f"{FIELD_SERIES}.pvd"
"""ParaView collection of the VTK snapshots with their simulated times (in ``fields/``)."""
TIME_COORD = "time"
"""The snapshots' CF time coordinate (length 1, seconds): ``xr.open_mfdataset(paths,
data_vars="all")`` concatenates a run's snapshots along it."""
FINISHED = ("completed", "max_steps_reached")
"""Statuses of a run that reached its end; any other status means partial results."""
RUN_FILES = (CONFIG_FILE, META_FILE, SUMMARY_FILE, SERIES_FILE, CHECKPOINT_FILE)
"""Files of a run, beside the ``fields/`` and ``figures/`` folders."""


def git_hash() -> str:
    """Commit of the pfdem source tree, ``+dirty`` if modified; ``unknown`` outside git."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def now_iso() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


@dataclass(frozen=True)
class FieldSpec:
    """One field of a snapshot: SI values, dims (without the phase axis if 'phase' absent)."""

    values: NDArray[np.float64]
    dims: tuple[str, ...]
    units: str
    long_name: str


def series_columns(rows: Sequence[Mapping[str, float]]) -> list[str]:
    """The columns of ``series.csv``: every key of any row, in order of appearance (a row
    without one, recorded by an earlier version before a resume, gets NaN there)."""
    return list(dict.fromkeys(k for row in rows for k in row))


class SeriesText:
    """The CSV text of a growing series (``series.csv``), keeping the lines of the rows it
    has formatted: :meth:`text` formats only rows after the last one it saw, as long as the
    columns are the same and the rows it saw are still the first ones (same objects)."""

    def __init__(self) -> None:
        self._columns: list[str] = []
        self._chunks: list[str] = []
        self._count = 0
        self._last: Mapping[str, float] | None = None

    def text(self, rows: Sequence[Mapping[str, float]]) -> str:
        columns = series_columns(rows)
        done = self._count
        seen = done <= len(rows) and (done == 0 or rows[done - 1] is self._last)
        if columns != self._columns or not seen:
            self._columns, self._chunks, done = columns, [], 0
        out = io.StringIO()
        writer = csv.writer(out)
        for row in rows[done:]:
            writer.writerow([repr(float(row.get(k, math.nan))) for k in columns])
        self._chunks.append(out.getvalue())
        self._count, self._last = len(rows), rows[-1]
        header = io.StringIO()
        csv.writer(header).writerow(columns)
        return header.getvalue() + "".join(self._chunks)


class RunFolder:
    """Reads and writes the files of one run folder."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._series_text = SeriesText()

    def run_entries(self) -> list[str]:
        """What of a run the folder holds (file names, ``fields/ (n files)`` ...); [] if none."""
        found = [name for name in RUN_FILES if (self.path / name).exists()]
        for sub in (FIELDS_DIR, FIGURES_DIR):
            folder = self.path / sub
            count = sum(1 for f in folder.iterdir() if f.is_file()) if folder.is_dir() else 0
            if count:
                found.append(f"{sub}/ ({count} files)")
        return found

    def remove_run(self, keep: tuple[str, ...] = ()) -> None:
        """Remove a previous run's files (not other files), except the names in ``keep``."""
        for name in RUN_FILES:
            if name not in keep:
                (self.path / name).unlink(missing_ok=True)
        for sub in (FIELDS_DIR, FIGURES_DIR):
            for old in (self.path / sub).glob("*") if (self.path / sub).is_dir() else ():
                if old.is_file():
                    old.unlink()

    def create(self) -> None:
        """Make the folder and its ``fields/`` and ``figures/`` (the caller cleared it)."""
        (self.path / FIELDS_DIR).mkdir(parents=True, exist_ok=True)
        (self.path / FIGURES_DIR).mkdir(parents=True, exist_ok=True)

    def remove_orphan_tmp_files(self) -> list[Path]:
        """Remove temporary files left by a killed write (hold the folder's lock)."""
        removed = []
        for folder in (self.path, self.path / FIELDS_DIR, self.path / FIGURES_DIR):
            if folder.is_dir():
                removed += remove_orphan_tmp_files(folder)
        return removed

    # -- config / meta / summary ------------------------------------------------------------
    def write_config(self, toml_text: str) -> None:
        write_text(self.path / CONFIG_FILE, toml_text)

    def write_meta(self, meta: Mapping[str, Any]) -> None:
        write_json(self.path / META_FILE, dict(meta))

    def read_meta(self) -> dict[str, Any]:
        return json.loads((self.path / META_FILE).read_text())

    def update_meta(self, **changes: Any) -> None:
        meta = self.read_meta() if (self.path / META_FILE).exists() else {}
        meta.update(changes)
        self.write_meta(meta)

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        write_json(self.path / SUMMARY_FILE, dict(summary))

    def read_summary(self) -> dict[str, Any]:
        """summary.json; for a run that has none yet (running, interrupted, killed) a stand-in
        ``{"status": <meta.json's status>}`` without results."""
        if not (self.path / SUMMARY_FILE).exists() and (self.path / META_FILE).exists():
            return {"status": self.read_meta().get("status", "unknown")}
        return json.loads((self.path / SUMMARY_FILE).read_text())

    def is_finished(self) -> bool:
        """The run reached its end (``completed`` or ``max_steps_reached``)."""
        return self.read_summary().get("status") in FINISHED

    # -- series -----------------------------------------------------------------------------
    def write_series(self, rows: Sequence[Mapping[str, float]]) -> None:
        """``series.csv`` of ``rows`` (atomically, the whole file each time). Rows already
        written by this folder object with the same columns are not formatted again: a run
        writes its growing series at every checkpoint, and formatting every float of every
        row (``repr``) each time grew with the square of the row count."""
        if not rows:
            return
        text = self._series_text.text(rows)

        def writer(fh: IO[str]) -> None:  # newline="": the csv module's \r\n kept as they are
            fh.write(text)

        write_with(self.path / SERIES_FILE, writer)

    def read_series(self) -> dict[str, NDArray[np.float64]]:
        with (self.path / SERIES_FILE).open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        if not rows:
            return {}
        return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}

    # -- fields -----------------------------------------------------------------------------
    def snapshot_path(self, index: int, suffix: str = ".nc") -> Path:
        return self.path / FIELDS_DIR / f"snapshot_{index:04d}{suffix}"

    def snapshot_paths(self) -> list[Path]:
        return sorted((self.path / FIELDS_DIR).glob("snapshot_*.nc"))

    def write_snapshot(
        self,
        index: int,
        time_s: float,
        coords: Mapping[str, NDArray[np.float64]],
        fields: Mapping[str, FieldSpec],
        attrs: Mapping[str, Any],
        vtk: bool,
        extra_vtk: ExtraVtkWriter | None = None,
    ) -> None:
        """Write ``fields/snapshot_NNNN.nc``; with ``vtk`` also its VTK image data and the
        scenario's ``extra_vtk`` series, each indexed in its .pvd (:mod:`pfdem.io.vtk_series`)."""
        time_attrs = {
            "units": "s",
            "standard_name": "time",
            "axis": "T",
            "long_name": "simulated time since the start of the run",
        }
        variables: dict[str, tuple[tuple[str, ...], NDArray[Any], Mapping[str, str]]] = {
            name: (spec.dims, spec.values, {"units": spec.units, "long_name": spec.long_name})
            for name, spec in fields.items()
        }
        for name, values in coords.items():
            variables[name] = ((name,), values, {"units": "m" if name.endswith("_m") else "1"})
        variables[TIME_COORD] = ((TIME_COORD,), np.array([float(time_s)]), time_attrs)
        with atomic_path(self.snapshot_path(index)) as tmp:
            write_netcdf(tmp, variables, snapshot_global_attrs(index, time_s, attrs))
        if vtk:
            self._write_vtk(index, time_s, coords, fields, extra_vtk)

    def _write_vtk(
        self,
        index: int,
        time_s: float,
        coords: Mapping[str, NDArray[np.float64]],
        fields: Mapping[str, FieldSpec],
        extra_vtk: ExtraVtkWriter | None,
    ) -> None:
        cell_data: dict[str, NDArray[np.float64]] = {}
        for name, spec in fields.items():
            if spec.dims[0] == "phase":
                for j in range(spec.values.shape[0]):
                    cell_data[f"{name}_{j}"] = _as_3d(spec.values[j])
            else:
                cell_data[name] = _as_3d(spec.values)
        folder = self.path / FIELDS_DIR
        write_image_vtk(folder, index, time_s, coords, cell_data)
        if extra_vtk is not None:
            write_extra_vtk(folder, index, time_s, extra_vtk)

    # -- checkpoints ------------------------------------------------------------------------
    def write_checkpoint(self, state: Mapping[str, Any]) -> None:
        arrays = {
            k: np.asarray(v) for k, v in state.items() if not isinstance(v, str | dict | list)
        }
        extras = {k: v for k, v in state.items() if isinstance(v, str | dict | list)}
        arrays["_json"] = np.array(json.dumps(extras))
        with atomic_path(self.path / CHECKPOINT_FILE) as tmp, tmp.open("wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]

    def read_checkpoint(self) -> dict[str, Any]:
        with np.load(self.path / CHECKPOINT_FILE, allow_pickle=False) as data:
            state: dict[str, Any] = {k: data[k] for k in data.files if k != "_json"}
            state.update(json.loads(str(data["_json"])))
        for key, value in list(state.items()):
            if isinstance(value, np.ndarray) and value.ndim == 0:
                state[key] = value.item()
        return state

    def has_checkpoint(self) -> bool:
        return (self.path / CHECKPOINT_FILE).exists()


def snapshot_global_attrs(index: int, time_s: float, attrs: Mapping[str, Any]) -> dict[str, Any]:
    """The global attributes of snapshot ``index``: CF convention, time, index, ``attrs``."""
    return {"Conventions": "CF-1.8", "time_s": float(time_s), "snapshot": int(index), **attrs}


def write_netcdf(
    path: Path,
    variables: Mapping[str, tuple[tuple[str, ...], NDArray[Any], Mapping[str, str]]],
    attrs: Mapping[str, Any],
) -> None:
    """Write ``{name: (dims, values, attrs)}`` as a netCDF-4 file, as xarray would write it.

    Written with netCDF4 directly: importing xarray (with pandas and the dask it probes for
    when writing) took 2 s of a 4 s run. Float variables get ``_FillValue = NaN`` like
    xarray's; a variable named as its only dimension is that dimension's coordinate, so
    ``xr.open_dataset`` reads the file back as the same Dataset.
    """
    import netCDF4

    sizes: dict[str, int] = {}
    for name, (dims, values, _) in variables.items():
        for dim, size in zip(dims, np.shape(values), strict=True):
            if sizes.setdefault(dim, size) != size:
                raise ValueError(f"{name}: dimension {dim} has size {size}, not {sizes[dim]}")
    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        for dim, size in sizes.items():
            nc.createDimension(dim, size)
        for name, (dims, values, var_attrs) in variables.items():
            array = np.asarray(values)
            fill = np.nan if np.issubdtype(array.dtype, np.floating) else None
            var = nc.createVariable(name, array.dtype, dims, fill_value=fill)
            var.setncatts(dict(var_attrs))
            var[...] = array
        nc.setncatts(dict(attrs))


def _as_3d(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """``values`` as float, a 2-D grid as one layer of cells (a view where it is float
    already; :func:`pfdem.io.vtk_xml.write_image_data` writes each array in Fortran order
    itself)."""
    values = np.asarray(values, dtype=float)
    return values[:, :, None] if values.ndim == 2 else values


def base_meta(
    command: str | None, seed: int, scenario: str, git: str | None = None
) -> dict[str, Any]:
    """meta.json of a new run; ``git``: its :func:`git_hash` if already known."""
    return {
        "pfdem_version": __version__,
        "git_hash": git_hash() if git is None else git,
        "command": command or "pfdem.run(...)",
        "seed": seed,
        "scenario": scenario,
        "python": platform.python_version(),
        "host": platform.node(),
        "started": now_iso(),
        "status": "running",
    }
