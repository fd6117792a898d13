"""Finite-volume operators on a :class:`~pfdem.grid.Grid` (numerics only, no physics).

- :func:`laplacian` — ``(1/V) sum_faces A (u_nb - u) / h`` with zero flux at every boundary,
  compiled with numba (parallel over the first axis).
- :func:`diffusion_matrix` — the sparse matrix ``K`` of ``div(D grad u)`` integrated over the
  cells, ``(K u)_i = sum_faces T_f (u_nb - u_i)`` with transmissibility
  ``T_f = A_f D_f / h`` and ``D_f`` the face mean of the two cells: harmonic by default (zero
  when either is zero, so no flux enters a cell of zero diffusivity) or arithmetic
  (``face_mean="arithmetic"``: a cell of zero diffusivity still exchanges with a diffusive
  neighbour at half its value, like the node coupling of finite elements). ``K`` is symmetric
  with zero row and column sums, which is what makes the implicit solute step conserve mass
  exactly.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pfdem.grid import Grid
from pfdem.jit_variants import parallel_and_serial
from pfdem.thread_policy import PARALLEL_MIN_CELLS, kernel_threads, parallel_threads

__all__ = [
    "FACE_MEANS",
    "PARALLEL_MIN_CELLS",
    "Laplacian",
    "arithmetic_mean",
    "checked_diffusivity",
    "diffusion_matrix",
    "harmonic_mean",
    "kernel_threads",
    "laplacian_at_2d",
    "parallel_threads",
]


@numba.njit(cache=True)
def laplacian_at_2d(
    u: NDArray[np.float64],
    i: int,
    j: int,
    n0: int,
    n1: int,
    w_plus: NDArray[np.float64],
    w_minus: NDArray[np.float64],
    w_other: float,
) -> float:
    """The zero-flux 5-point Laplacian of ``u`` (shape ``(n0, n1)``) at cell ``(i, j)``."""
    c = u[i, j]
    acc = 0.0
    if i + 1 < n0:
        acc += w_plus[i] * (u[i + 1, j] - c)
    if i > 0:
        acc += w_minus[i] * (u[i - 1, j] - c)
    if j + 1 < n1:
        acc += w_other * (u[i, j + 1] - c)
    if j > 0:
        acc += w_other * (u[i, j - 1] - c)
    return acc


def _laplacian_2d_py(
    u: NDArray[np.float64],
    w_plus: NDArray[np.float64],
    w_minus: NDArray[np.float64],
    w_other: float,
    out: NDArray[np.float64],
) -> None:
    n0, n1 = u.shape
    for i in numba.prange(n0):
        for j in range(n1):
            out[i, j] = laplacian_at_2d(u, i, j, n0, n1, w_plus, w_minus, w_other)


def _laplacian_3d_py(
    u: NDArray[np.float64],
    w_plus: NDArray[np.float64],
    w_minus: NDArray[np.float64],
    w_other: float,
    out: NDArray[np.float64],
) -> None:
    n0, n1, n2 = u.shape
    for i in numba.prange(n0):
        for j in range(n1):
            for k in range(n2):
                c = u[i, j, k]
                acc = 0.0
                if i + 1 < n0:
                    acc += w_plus[i] * (u[i + 1, j, k] - c)
                if i > 0:
                    acc += w_minus[i] * (u[i - 1, j, k] - c)
                if j + 1 < n1:
                    acc += w_other * (u[i, j + 1, k] - c)
                if j > 0:
                    acc += w_other * (u[i, j - 1, k] - c)
                if k + 1 < n2:
                    acc += w_other * (u[i, j, k + 1] - c)
                if k > 0:
                    acc += w_other * (u[i, j, k - 1] - c)
                out[i, j, k] = acc


_laplacian_2d, _laplacian_2d_serial = parallel_and_serial(_laplacian_2d_py)
_laplacian_3d, _laplacian_3d_serial = parallel_and_serial(_laplacian_3d_py)


class Laplacian:
    """Zero-flux Laplacian of a grid, with its weights precomputed.

    ``lap(u)`` returns ``(1/V) sum_f A_f (u_nb - u)/h`` (shape of ``u``), i.e. ``∇²u`` in
    Cartesian grids and ``(1/r) ∂_r(r ∂_r u) + ∂_z² u`` in axisymmetric ones.
    """

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self.w_plus, self.w_minus, self.w_other = grid.laplacian_weights()
        parallel = grid.size >= PARALLEL_MIN_CELLS
        if grid.ndim == 2:
            self._kernel = _laplacian_2d if parallel else _laplacian_2d_serial
        else:
            self._kernel = _laplacian_3d if parallel else _laplacian_3d_serial

    def __call__(
        self, u: NDArray[np.float64], out: NDArray[np.float64] | None = None
    ) -> NDArray[np.float64]:
        if out is None:
            out = np.empty_like(u)
        self._kernel(u, self.w_plus, self.w_minus, self.w_other, out)
        return out

    @property
    def spectral_radius_bound(self) -> float:
        """Gershgorin bound on the largest eigenvalue magnitude of the operator."""
        axis0 = float(np.max(self.w_plus + self.w_minus))
        return 2.0 * (axis0 + 2.0 * (self.grid.ndim - 1) * self.w_other)


def harmonic_mean(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Face value ``2ab/(a+b)``, zero where either side is zero."""
    total = a + b
    out = np.zeros_like(total)
    np.divide(2.0 * a * b, total, out=out, where=total > 0)
    return out


def arithmetic_mean(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Face value ``(a+b)/2`` (non-zero when either side is)."""
    return np.asarray(0.5 * (a + b))


FACE_MEANS = {"harmonic": harmonic_mean, "arithmetic": arithmetic_mean}
"""Face-averaging rules of :func:`diffusion_matrix`, by name."""


def checked_diffusivity(
    grid: Grid, diffusivity: NDArray[np.float64], face_mean: str
) -> NDArray[np.float64]:
    """``diffusivity`` if it can define ``K`` on ``grid`` (the grid's shape, finite, >= 0)
    with the rule ``face_mean`` (:data:`FACE_MEANS`); raises ``ValueError`` naming the fault."""
    if face_mean not in FACE_MEANS:
        raise ValueError(f"face_mean {face_mean!r} unknown; valid: {', '.join(FACE_MEANS)}")
    if diffusivity.shape != grid.shape:
        raise ValueError(f"diffusivity shape {diffusivity.shape} != grid shape {grid.shape}")
    if np.any(diffusivity < 0) or not np.all(np.isfinite(diffusivity)):
        raise ValueError("diffusivity must be finite and >= 0 everywhere")
    return diffusivity


def diffusion_matrix(
    grid: Grid, diffusivity: NDArray[np.float64], face_mean: str = "harmonic"
) -> sp.csr_matrix:
    """Sparse ``K`` with ``(K u)_i = sum_f T_f (u_nb - u_i)``, ``T_f = A_f D_f / h``.

    ``diffusivity`` has the grid's shape and must be >= 0. ``face_mean`` names the rule for
    ``D_f`` (:data:`FACE_MEANS`: ``"harmonic"`` ``2ab/(a+b)``, ``"arithmetic"`` ``(a+b)/2``).
    ``K`` is symmetric, negative semi-definite, with zero row and column sums (conservative,
    zero flux at the boundary) for either rule.
    """
    diffusivity = checked_diffusivity(grid, diffusivity, face_mean)
    mean = FACE_MEANS[face_mean]
    index = np.arange(grid.size).reshape(grid.shape)
    rows: list[NDArray[np.int64]] = []
    cols: list[NDArray[np.int64]] = []
    vals: list[NDArray[np.float64]] = []
    for axis in range(grid.ndim):
        n = grid.shape[axis]
        if n < 2:
            continue
        lo = [slice(None)] * grid.ndim
        hi = [slice(None)] * grid.ndim
        lo[axis] = slice(0, n - 1)
        hi[axis] = slice(1, n)
        d_face = mean(diffusivity[tuple(lo)], diffusivity[tuple(hi)])
        t_face = (grid.face_areas(axis) * d_face / grid.spacing).ravel()
        a = index[tuple(lo)].ravel()
        b = index[tuple(hi)].ravel()
        keep = t_face > 0
        a, b, t_face = a[keep], b[keep], t_face[keep]
        rows += [a, b, a, b]
        cols += [b, a, a, b]
        vals += [t_face, t_face, -t_face, -t_face]
    if not rows:
        return sp.csr_matrix((grid.size, grid.size))
    matrix = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(grid.size, grid.size),
    )
    return matrix.tocsr()
