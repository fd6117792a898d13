"""Front tracking: where η crosses a level (0.5) along one axis, per column."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def _front_positions_2d(
    moved: NDArray[np.float64], spacing: float, level: float
) -> NDArray[np.float64]:
    """:func:`front_positions` of a 2D array along its last axis, one pass per column."""
    n0, n = moved.shape
    out = np.empty(n0)
    for i in range(n0):
        last = -1
        for k in range(n - 1, -1, -1):
            if moved[i, k] > level:
                last = k
                break
        if last < 0:
            out[i] = np.nan
        elif last + 1 < n:
            v0 = moved[i, last]
            frac = (v0 - level) / (v0 - moved[i, last + 1])
            out[i] = (last + 0.5 + frac) * spacing
        else:
            out[i] = (last + 0.5 + 0.5) * spacing
    return out


def front_positions(
    eta: NDArray[np.float64], axis: int, spacing: float = 1.0, level: float = 0.5
) -> NDArray[np.float64]:
    """Coordinate of the last crossing of ``level`` going up ``axis`` from the solid side.

    The solid (η > level) is assumed to start at index 0 of ``axis``; for each column the
    crossing between the last cell above ``level`` and the next one is interpolated linearly
    between cell centres. Columns with no solid give NaN, columns fully solid give the far
    boundary.

    Parameters
    ----------
    eta : one phase field, 2D or 3D
    axis : axis along which the front is sought
    spacing : cell size (coordinates are cell centres ``(i + 1/2) spacing``)

    Returns
    -------
    positions, shape of ``eta`` without ``axis``
    """
    # along the last axis already (the indenter's z): no moveaxis call (~5 µs per step)
    moved = eta if axis in (-1, eta.ndim - 1) else np.moveaxis(eta, axis, -1)
    if moved.ndim == 2 and moved.dtype == np.float64:
        return _front_positions_2d(moved, float(spacing), float(level))
    return front_positions_array(moved, spacing, level)


def front_positions_array(
    moved: NDArray[np.float64], spacing: float = 1.0, level: float = 0.5
) -> NDArray[np.float64]:
    """:func:`front_positions` along the last axis with array operations (any dimension;
    the reference of the compiled 2D pass)."""
    n = moved.shape[-1]
    above = moved > level
    # index of the last cell above the level along the axis
    reversed_first = np.argmax(above[..., ::-1], axis=-1)
    last = n - 1 - reversed_first
    any_solid = above.any(axis=-1)
    nxt = np.minimum(last + 1, n - 1)
    v0 = np.take_along_axis(moved, last[..., None], axis=-1)[..., 0]
    v1 = np.take_along_axis(moved, nxt[..., None], axis=-1)[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(nxt > last, (v0 - level) / (v0 - v1), 0.0)
    pos = (last + 0.5 + np.where(nxt > last, frac, 0.5)) * spacing
    return np.where(any_solid, pos, np.nan)
