"""grain_shape.png: the grain outlined above the plate only, its overlap with the plate hatched."""

from __future__ import annotations

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from pfdem.plots.grain_on_plate import draw_shape, meridian_section


def _snapshot(path, depth_um: float = 6.0) -> float:
    """A disc of radius 40 um pressed ``depth_um`` into a plate 20 um thick; the plate top."""
    x = np.arange(0.5, 120.0, 1.0)
    y = np.arange(0.5, 120.0, 1.0)
    plate_top, radius = 20.0, 40.0
    centre = (60.0, plate_top + radius - depth_um)
    distance = np.hypot(x[:, None] - centre[0], y[None, :] - centre[1])
    eta = 0.5 * (1.0 - np.tanh((distance - radius) / 1.5))
    plate = np.broadcast_to(y[None, :] < plate_top, eta.shape).astype(np.int8)
    xr.Dataset(
        {"eta": (("phase", "x_m", "y_m"), eta[None]), "plate": (("x_m", "y_m"), plate)},
        coords={"x_m": x * 1e-6, "y_m": y * 1e-6},
        attrs={"time_s": 0.0},
    ).to_netcdf(path)
    return plate_top


def test_outline_stays_above_the_plate_and_the_overlap_is_hatched(tmp_path):
    path = tmp_path / "snapshot.nc"
    plate_top = _snapshot(path)
    ax = Figure().add_subplot()
    with xr.open_dataset(path) as ds:
        section = meridian_section(ds)
    _, _, top, y0 = draw_shape(ax, section, "-", "k", "t = 0", hatch=True)
    assert top == plate_top and y0 == 0.5
    outline, overlap = ax.collections[0], ax.collections[1]
    vertices = np.concatenate([p.vertices for p in outline.get_paths() if len(p.vertices)])
    assert vertices[:, 1].min() >= plate_top - 1.0  # no outline inside the plate
    hatched = np.concatenate([p.vertices for p in overlap.get_paths() if len(p.vertices)])
    assert list(overlap.hatches) == ["////"]
    assert hatched[:, 1].max() <= plate_top and hatched[:, 1].min() >= plate_top - 6.5
