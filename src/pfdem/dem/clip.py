r"""Clipping kernels: convex polygon by convex polygon, and a segment by a convex polygon.

:func:`clip_convex` is Sutherland-Hodgman clipping that records, for every output edge, which of
the two polygons' boundaries it lies on (the overlap-geometry kernels integrate the normal of
body *j* over its part). :func:`segment_fraction_inside` is Cyrus-Beck clipping of a segment,
used to decide whether two overlap parts share a boundary segment.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["clip_buffers", "clip_convex", "segment_fraction_inside"]

FloatArray = NDArray[np.float64]


@nb.njit(cache=True, inline="always")
def _side(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    """Twice the signed area of (a, b, p): > 0 when p is left of a->b."""
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax)


@nb.njit(cache=True, inline="always")
def clip_convex(
    px: FloatArray,
    py: FloatArray,
    qx: FloatArray,
    qy: FloatArray,
    out_x: FloatArray,
    out_y: FloatArray,
    out_own: NDArray[np.int8],
    tmp_x: FloatArray,
    tmp_y: FloatArray,
    tmp_own: NDArray[np.int8],
) -> int:
    """Clip convex CCW polygon P by convex CCW polygon Q (Sutherland-Hodgman).

    Parameters
    ----------
    px, py : ndarray, shape (n_p,)
        Subject polygon P (m).
    qx, qy : ndarray, shape (n_q,)
        Clip polygon Q (m).
    out_x, out_y, out_own, tmp_x, tmp_y, tmp_own : ndarray, shape (capacity,)
        Work buffers, capacity >= 2 (n_p + n_q) + 8. On return the first ``n`` entries of
        ``out_*`` hold the overlap polygon (CCW); ``out_own[k]`` is 0 when the edge from vertex
        k to vertex k+1 lies on the boundary of P and 1 when it lies on the boundary of Q.

    Returns
    -------
    int
        Number of vertices n of the overlap (0 when empty, -1 when the buffers overflowed).
    """
    cap = out_x.shape[0]
    n = px.shape[0]
    if n > cap:
        return -1
    cur_x, cur_y, cur_o = out_x, out_y, out_own
    nxt_x, nxt_y, nxt_o = tmp_x, tmp_y, tmp_own
    for k in range(n):
        cur_x[k] = px[k]
        cur_y[k] = py[k]
        cur_o[k] = 0
    # bounding circle of the current polygon: a clip edge whose inner half-plane holds it
    # changes nothing and is skipped; start with the edge nearest to P (it cuts P down to a
    # small cap, so that the remaining clips are cheap)
    ccx = 0.0
    ccy = 0.0
    for k in range(n):
        ccx += px[k]
        ccy += py[k]
    ccx /= n
    ccy /= n
    rad2 = 0.0
    for k in range(n):
        rad2 = max(rad2, (px[k] - ccx) ** 2 + (py[k] - ccy) ** 2)
    nq = qx.shape[0]
    e0 = 0
    nearest = np.inf
    for e in range(nq):  # the edge whose midpoint is nearest to P's centre
        e1 = e + 1 if e + 1 < nq else 0
        d2 = (0.5 * (qx[e] + qx[e1]) - ccx) ** 2 + (0.5 * (qy[e] + qy[e1]) - ccy) ** 2
        if d2 < nearest:
            nearest = d2
            e0 = e
    for step in range(nq):
        e = e0 + step
        if e >= nq:
            e -= nq
        e1 = e + 1 if e + 1 < nq else 0
        ax, ay = qx[e], qy[e]
        bx, by = qx[e1], qy[e1]
        dc = _side(ax, ay, bx, by, ccx, ccy)
        if dc > 0.0 and dc * dc > rad2 * ((bx - ax) ** 2 + (by - ay) ** 2):
            continue
        m = 0
        sx, sy = cur_x[n - 1], cur_y[n - 1]
        so = cur_o[n - 1]
        ds = _side(ax, ay, bx, by, sx, sy)
        for k in range(n):
            ex, ey = cur_x[k], cur_y[k]
            eo = cur_o[k]
            de = _side(ax, ay, bx, by, ex, ey)
            if de >= 0.0:
                if ds < 0.0:
                    if m >= cap:
                        return -1
                    w = ds / (ds - de)
                    nxt_x[m] = sx + w * (ex - sx)
                    nxt_y[m] = sy + w * (ey - sy)
                    nxt_o[m] = so
                    m += 1
                if m >= cap:
                    return -1
                nxt_x[m] = ex
                nxt_y[m] = ey
                nxt_o[m] = eo
                m += 1
            elif ds >= 0.0:
                if m >= cap:
                    return -1
                w = ds / (ds - de)
                nxt_x[m] = sx + w * (ex - sx)
                nxt_y[m] = sy + w * (ey - sy)
                nxt_o[m] = 1
                m += 1
            sx, sy, so, ds = ex, ey, eo, de
        n = m
        if n < 3:
            return 0
        ccx = 0.0
        ccy = 0.0
        for k in range(n):
            ccx += nxt_x[k]
            ccy += nxt_y[k]
        ccx /= n
        ccy /= n
        rad2 = 0.0
        for k in range(n):
            rad2 = max(rad2, (nxt_x[k] - ccx) ** 2 + (nxt_y[k] - ccy) ** 2)
        cur_x, nxt_x = nxt_x, cur_x
        cur_y, nxt_y = nxt_y, cur_y
        cur_o, nxt_o = nxt_o, cur_o
    if cur_x is not out_x:
        for k in range(n):
            out_x[k] = cur_x[k]
            out_y[k] = cur_y[k]
            out_own[k] = cur_o[k]
    return n


def clip_buffers(max_piece_vertices: int) -> tuple[FloatArray, NDArray[np.int8]]:
    """Work buffers for :func:`clip_convex` (capacity 4 x max piece size + 8)."""
    cap = 4 * int(max_piece_vertices) + 8
    return np.empty((4, cap)), np.empty((2, cap), dtype=np.int8)


@nb.njit(cache=True)
def segment_fraction_inside(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    vx: FloatArray,
    vy: FloatArray,
    v0: int,
    v1: int,
) -> float:
    """Fraction of the segment a->b inside the closed convex CCW polygon ``v[v0:v1]`` (-).

    Cyrus-Beck: the points a + s (b - a), s in [0, 1], left of (or on) every edge.
    """
    s_in = 0.0
    s_out = 1.0
    for k in range(v0, v1):
        k1 = k + 1 if k + 1 < v1 else v0
        da = _side(vx[k], vy[k], vx[k1], vy[k1], ax, ay)
        db = _side(vx[k], vy[k], vx[k1], vy[k1], bx, by)
        if da >= 0.0 and db >= 0.0:
            continue
        if da < 0.0 and db < 0.0:
            return 0.0
        s = da / (da - db)
        if da < 0.0:
            s_in = max(s_in, s)
        else:
            s_out = min(s_out, s)
        if s_out <= s_in:
            return 0.0
    return s_out - s_in
