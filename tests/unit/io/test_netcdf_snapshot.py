"""Snapshots written with netCDF4 directly read back as the Dataset xarray would have written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from pfdem.io.run_folder import TIME_COORD, FieldSpec, RunFolder


def _reference(time_s: float, coords, fields, attrs) -> xr.Dataset:
    """The same snapshot built and written by xarray (the former writer)."""
    data = {
        name: xr.Variable(s.dims, s.values, attrs={"units": s.units, "long_name": s.long_name})
        for name, s in fields.items()
    }
    coord_vars = {
        name: xr.Variable((name,), v, attrs={"units": "m" if name.endswith("_m") else "1"})
        for name, v in coords.items()
    }
    coord_vars[TIME_COORD] = xr.Variable(
        (TIME_COORD,),
        np.array([time_s]),
        attrs={
            "units": "s",
            "standard_name": "time",
            "axis": "T",
            "long_name": "simulated time since the start of the run",
        },
    )
    ds = xr.Dataset(data, coords=coord_vars)
    ds.attrs.update({"Conventions": "CF-1.8", "time_s": time_s, "snapshot": 3, **attrs})
    return ds


def test_snapshot_reads_back_as_xarray_wrote_it(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    coords = {"x_m": np.linspace(0.0, 1e-5, 7), "y_m": np.linspace(0.0, 2e-5, 5)}
    c = rng.random((7, 5))
    c[2, 3] = np.nan
    fields = {
        "eta": FieldSpec(rng.random((2, 7, 5)), ("phase", "x_m", "y_m"), "1", "phase field"),
        "c": FieldSpec(c, ("x_m", "y_m"), "mol/m^3", "solute concentration"),
    }
    attrs = {"scenario": "planar_front", "c_eq_mol_per_m3": 730.0}
    folder = RunFolder(tmp_path / "run")
    folder.create()
    folder.write_snapshot(3, 12.5, coords, fields, attrs, vtk=False)
    reference = tmp_path / "reference.nc"
    _reference(12.5, coords, fields, attrs).to_netcdf(reference, engine="netcdf4")
    with (
        xr.open_dataset(folder.snapshot_path(3)) as ours,
        xr.open_dataset(reference) as theirs,
    ):
        xr.testing.assert_identical(ours, theirs)
        assert ours["c"].encoding["_FillValue"] is not None
        assert np.isnan(ours["c"].values[2, 3])
        np.testing.assert_array_equal(ours["eta"].values, fields["eta"].values)
