"""DEM → phase field: rigid motion of a phase map and the contact zone (paper §3.2).

- :func:`move_phase_map`: η after a rigid displacement (translation ``u``, rotation ``θ``
  about the point ``c``): ``η_new(x) = η_old(c + R(−θ)(x − c − u))``, bilinear interpolation
  (``scipy.ndimage.map_coordinates``, order 1); outside the old map η = 0 (``outside =
  "zero"``, a grain in an empty box) or the nearest edge value (``"nearest"``, a closed domain
  whose wall the phase field reaches: the zero-flux continuation).
- :func:`contact_zone`: cells where the grain's η ≥ η_criterion inside the other body (η_j ≥
  η_criterion for a second grain, or the plate's mask), the paper's contact volume V_c.
- :func:`contact_width`: the largest extent of that zone orthogonal to the contact normal n
  (2D: a length; times the out-of-plane thickness it is the contact surface S_c), in whole
  cells; :func:`contact_width_interpolated` the same with sub-cell ends (normal along axis 1).
- :func:`contact_pressure`: P = F_n / S_c.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage


def move_phase_map(
    eta: NDArray[np.float64],
    translation: ArrayLike,
    rotation: float = 0.0,
    centre: ArrayLike | None = None,
    spacing: float = 1.0,
    outside: str = "zero",
) -> NDArray[np.float64]:
    """η moved rigidly by ``translation`` (length unit) and ``rotation`` (rad) about ``centre``.

    ``centre`` defaults to the map's η-weighted centroid. Cell centres sit at ``(i + ½) h``.
    Where the source point lies outside the old map, η is 0 (``outside="zero"``) or the value
    of the nearest edge cell (``"nearest"``: a phase field that reaches a wall of a closed
    domain keeps its wall value instead of being erased by a move away from it).
    """
    if outside not in ("zero", "nearest"):
        raise ValueError(f"outside must be 'zero' or 'nearest', got {outside!r}")
    u = np.asarray(translation, dtype=float) / spacing
    if centre is None:
        total = float(eta.sum())
        idx = np.indices(eta.shape, dtype=float)
        c = np.array([float((idx[a] * eta).sum()) / total for a in range(2)])
    else:
        c = np.asarray(centre, dtype=float) / spacing - 0.5
    cos, sin = np.cos(rotation), np.sin(rotation)
    idx = np.indices(eta.shape, dtype=float)
    dx = idx[0] - c[0] - u[0]
    dy = idx[1] - c[1] - u[1]
    src_x = c[0] + cos * dx + sin * dy
    src_y = c[1] - sin * dx + cos * dy
    return np.asarray(
        ndimage.map_coordinates(
            eta,
            [src_x, src_y],
            order=1,
            mode="constant" if outside == "zero" else "nearest",
            cval=0.0,
        )
    )


def contact_zone(
    eta_grain: NDArray[np.float64],
    other: NDArray[np.float64] | NDArray[np.bool_],
    criterion: float = 0.1,
) -> NDArray[np.bool_]:
    """Cells where ``eta_grain >= criterion`` and the other body is present there.

    ``other`` is a second grain's η (present where ≥ ``criterion``) or a boolean body mask.
    """
    present: NDArray[np.bool_] = other.astype(bool) if other.dtype == bool else other >= criterion
    return np.asarray((eta_grain >= criterion) & present, dtype=bool)


def contact_width(zone: NDArray[np.bool_], normal: ArrayLike, spacing: float = 1.0) -> float:
    """Largest extent of the zone along the tangent t ⊥ n (cell centres ± ½ cell)."""
    if not zone.any():
        return 0.0
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    tangent = np.array([-n[1], n[0]])
    i, j = np.nonzero(zone)
    s = (i + 0.5) * tangent[0] + (j + 0.5) * tangent[1]
    half_cell = 0.5 * (abs(tangent[0]) + abs(tangent[1]))
    return float((s.max() - s.min() + 2 * half_cell) * spacing)


def contact_width_interpolated(
    eta: NDArray[np.float64],
    zone: NDArray[np.bool_],
    criterion: float = 0.1,
    spacing: float = 1.0,
) -> float:
    """Sub-cell width of the zone along axis 0, for a contact normal along axis 1.

    In every row (fixed index along axis 1) of the zone, the two ends are placed where η
    crosses ``criterion``, linearly interpolated between the outermost zone cell and its
    outer neighbour; the width is the largest over the rows. Unlike :func:`contact_width`
    it varies continuously as the contact widens.
    """
    best = 0.0
    n0 = eta.shape[0]
    for j in np.nonzero(zone.any(axis=0))[0]:
        cols = np.nonzero(zone[:, j])[0]
        lo, hi = int(cols.min()), int(cols.max())
        left = lo + 0.5
        if lo > 0 and eta[lo, j] > eta[lo - 1, j]:
            left -= (eta[lo, j] - criterion) / (eta[lo, j] - eta[lo - 1, j])
        right = hi + 0.5
        if hi + 1 < n0 and eta[hi, j] > eta[hi + 1, j]:
            right += (eta[hi, j] - criterion) / (eta[hi, j] - eta[hi + 1, j])
        best = max(best, right - left)
    return best * spacing


def contact_pressure(normal_force: float, width: float, thickness: float) -> float:
    """P = F_n / S_c with S_c = width × thickness [Pa for N and m]."""
    if width <= 0 or thickness <= 0:
        raise ValueError(
            f"contact surface must be > 0, got width {width} and thickness {thickness}"
        )
    return normal_force / (width * thickness)
