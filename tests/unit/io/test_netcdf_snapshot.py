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


def _variables(rng: np.random.Generator) -> dict:
    c = rng.random((9, 4))
    c[0, 1] = np.nan
    return {
        "eta": (("phase", "x_m", "y_m"), rng.random((2, 9, 4)), {"units": "1"}),
        "c": (("x_m", "y_m"), c, {"units": "mol/m^3", "long_name": "solute"}),
        "zone": (("x_m", "y_m"), rng.integers(0, 5, (9, 4)).astype(np.int32), {"units": "1"}),
        "packed": (("x_m", "y_m"), rng.random((9, 4)), {"scale_factor": 2.0}),
        "fortran": (("x_m", "y_m"), np.asfortranarray(rng.random((9, 4))), {"units": "1"}),
        "x_m": (("x_m",), np.linspace(0.0, 1e-5, 9), {"units": "m"}),
        "y_m": (("y_m",), np.linspace(0.0, 1e-5, 4), {"units": "m"}),
        "time": (("time",), np.array([3.5]), {"units": "s"}),
    }


def test_direct_put_writes_the_file_the_public_assignment_writes(tmp_path, monkeypatch):
    """Same bytes with ``Variable._put`` as with ``var[...] =`` (packing attrs, int, NaN,
    Fortran order, one-element variables), and the installed netCDF4 takes the direct path."""
    import netCDF4

    from pfdem.io import run_folder

    assert hasattr(netCDF4.Variable, "_put")  # else the direct path is silently unused
    variables = _variables(np.random.default_rng(2))
    attrs = {"Conventions": "CF-1.8", "snapshot": 4, "time_s": 3.5, "scenario": "x"}
    run_folder.write_netcdf(tmp_path / "direct.nc", variables, attrs)
    monkeypatch.setattr(run_folder, "PUT_DIRECTLY", False)
    run_folder.write_netcdf(tmp_path / "public.nc", variables, attrs)
    assert (tmp_path / "direct.nc").read_bytes() == (tmp_path / "public.nc").read_bytes()
    with xr.open_dataset(tmp_path / "direct.nc") as ds:
        np.testing.assert_array_equal(ds["c"].values, variables["c"][1])
        np.testing.assert_array_equal(ds["zone"].values, variables["zone"][1])
        assert ds["zone"].dtype == np.int32


def test_direct_put_is_used(tmp_path, monkeypatch):
    import netCDF4

    from pfdem.io import run_folder

    calls = []
    put = netCDF4.Variable._put

    def counted(var, *args):  # type: ignore[no-untyped-def]
        calls.append(var.name)
        return put(var, *args)

    class Counting:
        def __init__(self, var) -> None:  # type: ignore[no-untyped-def]
            self.var = var

        def _put(self, *args):  # type: ignore[no-untyped-def]
            return counted(self.var, *args)

        def __setitem__(self, key, value):  # type: ignore[no-untyped-def]
            calls.append(f"setitem {self.var.name}")
            self.var[key] = value

    original = run_folder._put_values
    monkeypatch.setattr(
        run_folder, "_put_values", lambda var, a, at: original(Counting(var), a, at)
    )
    run_folder.write_netcdf(tmp_path / "f.nc", _variables(np.random.default_rng(3)), {})
    assert calls == [
        "eta", "c", "zone", "setitem packed", "fortran", "x_m", "y_m", "time",
    ]  # fmt: skip
