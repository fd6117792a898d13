"""Contact geometry of a grain on a plate: the disc segment (plane) and the sphere in (r, z).

Plane: a disc of radius R pressed into a half-plane (:func:`penetration_for_overlap`,
:func:`overlap_width` of the DEM's overlap polygons).

Axisymmetric: the spherical cap and the axial DEM force balance.

The grain is a body of revolution about the axis r = 0; the plate's top is the plane
z = z_p. The DEM reduces to one equation, the axial force balance of the volume law
(REFERENCE §3) on the overlap volume of revolution,

    F = k_n V(u),   V(u) = 2π ∫₀^∞ r (z_p − z_b(r) − u)₊ dr,

for the axial translation u of the grain, with z_b(r) the lower surface of the grain (η = ½).
For an exact sphere of radius R pressed a depth d into the plate, V is the spherical cap
V = π d² (3R − d) / 3 and the contact radius a = √(2Rd − d²).

All lengths are in one unit (cells or m); the functions are pure.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq


def penetration_for_overlap(radius: float, fraction: float) -> float:
    """Depth d at which a disc of radius R overlaps a half-plane by ``fraction`` of πR².

    Segment area R² acos(1 - d/R) - (R - d) √(2Rd - d²) = fraction π R².
    """

    def excess(d: float) -> float:
        return (
            radius**2 * math.acos(1 - d / radius)
            - (radius - d) * math.sqrt(2 * radius * d - d * d)
            - fraction * math.pi * radius**2
        )

    return float(brentq(excess, 0.0, radius))


def depth_for_contact_width(radius: float, width: float) -> float:
    """Depth d of a disc (plane) or sphere (axisymmetric) of radius R whose contact with the
    plate is ``width`` across (the disc's chord, the cap's base diameter 2a):
    d = R − √(R² − w²/4), the inverse of w = 2√(2Rd − d²) for 0 ≤ d ≤ R.

    Raises
    ------
    ValueError
        When ``width`` is outside [0, 2R].
    """
    if not 0.0 <= width <= 2.0 * radius:
        raise ValueError(f"contact width {width:g} must be in [0, 2R = {2.0 * radius:g}]")
    return radius - math.sqrt(radius * radius - 0.25 * width * width)


def initial_contact_strain(radius: float, overlap_width: float) -> float:
    """ε₀ = d/2R of a run's own initial contact, for the finite-contact Spiers law
    ε̇ = k (ε + ε₀)^{-n} (:func:`pfdem.analysis.spiers.fit_spiers_offset`).

    d = :func:`depth_for_contact_width` of the DEM overlap's width at the first coupling: the
    law's ε₀ stands for the contact the creep starts from, w₀ = 2√(2R·2Rε₀ − (2Rε₀)²). The
    discretised grain's η = ½ polygon, seated by that first equilibrium, carries the configured
    overlap area but is flatter than the disc, so its contact is wider than the ideal disc's
    chord at d₀ (83.5 µm at R/40 and 84.1 µm at R/80 against 82.9 µm for R = 100 µm and 1.6 %
    overlap: ε₀ = 0.0457 and 0.0464 against d₀/2R = 0.0450; docs/grain_on_plate.md, "Fits").
    """
    return depth_for_contact_width(radius, overlap_width) / (2.0 * radius)


def overlap_width(polygons: list[NDArray[np.float64]]) -> float:
    """Extent along the plate (axis 0) of the DEM overlap polygons [their length unit]."""
    if not polygons:
        return 0.0
    x = np.concatenate([p[:, 0] for p in polygons])
    return float(x.max() - x.min())


def cap_volume(radius: float, depth: float) -> float:
    """Spherical cap of a sphere of radius R cut at depth d: V = π d² (3R − d) / 3."""
    return math.pi * depth**2 * (3.0 * radius - depth) / 3.0


def cap_radius(radius: float, depth: float) -> float:
    """Base radius of the spherical cap of depth d: a = √(2Rd − d²)."""
    return math.sqrt(max(2.0 * radius * depth - depth * depth, 0.0))


def cap_depth_for_fraction(radius: float, fraction: float) -> float:
    """Depth d of the cap whose volume is ``fraction`` × (4/3)πR³ (0 < fraction < ½)."""
    target = fraction * 4.0 / 3.0 * math.pi * radius**3
    return float(brentq(lambda d: cap_volume(radius, d) - target, 0.0, radius))


def lower_surface_heights(eta: NDArray[np.float64], spacing: float = 1.0) -> NDArray[np.float64]:
    """z_b(r_i): the lowest height where η crosses ½ in every radial column ``i``.

    ``eta`` has shape (n_r, n_z), cell centres at ((i + ½) h, (j + ½) h). The crossing is
    interpolated linearly between the two cells that bracket it; NaN in columns without
    η ≥ ½.
    """
    n_r, _ = eta.shape
    out = np.full(n_r, np.nan)
    inside = eta >= 0.5
    for i in np.nonzero(inside.any(axis=1))[0]:
        j = int(np.argmax(inside[i]))
        if j == 0:
            out[i] = 0.5
            continue
        below, above = eta[i, j - 1], eta[i, j]
        out[i] = j - 0.5 + (0.5 - below) / (above - below)
    return out * spacing


def _segment_integral(r1: float, r2: float, f1: float, f2: float) -> float:
    """∫ r f(r)₊ dr over [r1, r2] for f linear between f1 and f2 (Simpson: exact)."""
    if f1 <= 0.0 and f2 <= 0.0:
        return 0.0
    if f1 < 0.0 or f2 < 0.0:  # clip to the part where f > 0
        r0 = r1 + (r2 - r1) * f1 / (f1 - f2)
        r1, r2, f1, f2 = (r0, r2, 0.0, f2) if f1 < 0.0 else (r1, r0, f1, 0.0)
    rm, fm = 0.5 * (r1 + r2), 0.5 * (f1 + f2)
    return (r2 - r1) / 6.0 * (r1 * f1 + 4.0 * rm * fm + r2 * f2)


def overlap_volume(heights: NDArray[np.float64], plane: float, spacing: float = 1.0) -> float:
    """V = 2π ∫ r (z_p − z_b(r))₊ dr of the body of revolution of the profile z_b.

    The profile is piecewise linear through (r_i, z_b,i), r_i = (i + ½) h, flat on
    [0, r_0] (symmetry), and ends at the first column without a surface (NaN). The integral is
    exact for that profile. Units: ``heights``, ``plane`` and ``spacing`` in one length unit,
    V in its cube.
    """
    finite = np.isfinite(heights)
    if not finite[0]:
        return 0.0
    n = int(np.argmin(finite)) if not finite.all() else len(heights)
    r = (np.arange(n) + 0.5) * spacing
    f = plane - heights[:n]
    total = _segment_integral(0.0, r[0], f[0], f[0])
    for k in range(n - 1):
        total += _segment_integral(r[k], r[k + 1], f[k], f[k + 1])
    return 2.0 * math.pi * total


def axial_equilibrium(
    heights: NDArray[np.float64], plane: float, spacing: float, k_n: float, force: float
) -> tuple[float, float]:
    """Axial translation u (u < 0: towards the plate) with k_n V(u) = F, and V(u).

    V(u) = :func:`overlap_volume` of the profile translated by u; V is monotone in u, so the
    root is bracketed between u₀ = z_p − min z_b (no overlap) and u₀ − (largest radius + h).
    Units: ``k_n`` in force per volume of the length unit cubed.
    """
    finite = np.isfinite(heights)
    if not finite.any():
        raise ValueError("the grain has no lower surface (η < ½ everywhere)")
    u_touch = plane - float(np.nanmin(heights))
    reach = (float(np.count_nonzero(finite)) + 1.0) * spacing

    def residual(u: float) -> float:
        return k_n * overlap_volume(heights + u, plane, spacing) - force

    u = float(brentq(residual, u_touch - reach, u_touch, xtol=1e-12 * spacing, rtol=1e-13))
    return u, overlap_volume(heights + u, plane, spacing)


def overlap_radius(heights: NDArray[np.float64], plane: float, spacing: float) -> float:
    """a_V: the radius where the piecewise-linear profile z_b meets the plane z_p (0: none)."""
    inside = np.nonzero(heights < plane)[0]
    if not inside.size:
        return 0.0
    k = int(inside.max())
    edge = (k + 0.5) * spacing
    if k + 1 < len(heights) and np.isfinite(heights[k + 1]):
        f0, f1 = plane - heights[k], plane - heights[k + 1]
        edge += spacing * f0 / (f0 - f1)
    return edge


def mirrored(field: NDArray[Any]) -> NDArray[Any]:
    """A (r, z) field mirrored about the axis: the meridian section (−r … r, z)."""
    return np.concatenate([field[::-1], field], axis=0)
