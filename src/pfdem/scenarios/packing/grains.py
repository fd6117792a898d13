"""Grains of a packing: generated from a seed or read from a file, and checked before compute.

File formats (coordinates in metres, in the box frame: the floor's top at y = 0, the left
wall's face at x = 0):

* CSV with a header ``grain,x_m,y_m`` and one vertex per row; the rows of one grain are
  consecutive, in order around the grain (either direction), not closed.
* GeoJSON: a ``FeatureCollection`` of ``Polygon`` features (the outer ring is used; the closing
  vertex may repeat the first), or a bare ``Polygon``/``MultiPolygon`` geometry.

Checks (each a :class:`~pfdem.config.ConfigError` naming the grain or key): the file parses,
every polygon is valid (≥ 3 vertices, finite, simple: no self-intersection), every grain lies in
the box (0 ≤ x ≤ W, y ≥ 0), no two grains overlap by more than ``max_initial_overlap_fraction``
of the smaller one's area, and there is at least one grain.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from pfdem.config import ConfigError
from pfdem.dem import ContactLaw, DEMInputError, Polygon
from pfdem.scenarios.packing.config import PackingSection

__all__ = [
    "contact_law",
    "load_grains",
    "mean_equivalent_radius_m",
    "read_grains_file",
    "validate_grains",
]


def mean_equivalent_radius_m(grains: list[Polygon]) -> float:
    """R̄ (m): the mean of the grains' equivalent radii √(A/π)."""
    return float(np.mean([math.sqrt(g.area / math.pi) for g in grains]))


def contact_law(s: PackingSection, mean_radius_m: float) -> ContactLaw:
    """k_n = 2σ / (f π R̄) (N/m³), k_n_wall = ratio × k_n, k_t = k_n t R̄ (N/m), μ."""
    k_n = 2.0 * s.stress_pa / (s.dem_overlap_fraction * math.pi * mean_radius_m)
    return ContactLaw(
        k_n=k_n,
        k_n_wall=k_n * s.wall_stiffness_ratio,
        friction_coefficient=s.friction_coefficient,
        k_t=k_n * s.thickness_m * mean_radius_m,
    )


def _polygon(vertices: Any, label: str) -> Polygon:
    try:
        return Polygon(np.asarray(vertices, dtype=float))
    except (DEMInputError, ValueError, TypeError) as exc:
        raise ConfigError(f"packing.grains_file: {label}: {exc}") from exc


def _read_csv(path: Path) -> list[Polygon]:
    rows: dict[str, list[tuple[float, float]]] = {}
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or not {"grain", "x_m", "y_m"} <= set(reader.fieldnames):
            raise ConfigError(
                f"packing.grains_file {str(path)!r}: the CSV header must hold grain,x_m,y_m, "
                f"got {reader.fieldnames}"
            )
        for line, row in enumerate(reader, start=2):
            try:
                xy = (float(row["x_m"]), float(row["y_m"]))
            except (TypeError, ValueError) as exc:
                raise ConfigError(
                    f"packing.grains_file {str(path)!r} line {line}: x_m, y_m must be numbers, "
                    f"got {row['x_m']!r}, {row['y_m']!r}"
                ) from exc
            rows.setdefault(str(row["grain"]), []).append(xy)
    return [_polygon(v, f"grain {name!r}") for name, v in rows.items()]


def _read_geojson(path: Path) -> list[Polygon]:
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(f"packing.grains_file {str(path)!r} does not parse: {exc}") from exc
    geometries: list[Any] = []
    if isinstance(data, dict) and data.get("type") == "FeatureCollection":
        geometries = [f.get("geometry") for f in data.get("features", [])]
    elif isinstance(data, dict):
        geometries = [data]
    rings = []
    for k, g in enumerate(geometries):
        if not isinstance(g, dict) or g.get("type") not in ("Polygon", "MultiPolygon"):
            raise ConfigError(
                f"packing.grains_file {str(path)!r}: feature {k} is not a Polygon geometry"
            )
        polys = [g["coordinates"]] if g["type"] == "Polygon" else g["coordinates"]
        for p in polys:
            ring = np.asarray(p[0], dtype=float)
            rings.append(ring[:-1] if len(ring) > 3 and np.array_equal(ring[0], ring[-1]) else ring)
    return [_polygon(r, f"grain {k}") for k, r in enumerate(rings)]


def read_grains_file(path: str | Path) -> list[Polygon]:
    """Polygons (m) of a CSV or GeoJSON grains file (module doc)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"packing.grains_file {str(p)!r} is not a file")
    if p.suffix.lower() in (".json", ".geojson"):
        return _read_geojson(p)
    try:
        return _read_csv(p)
    except (csv.Error, UnicodeDecodeError, KeyError) as exc:
        raise ConfigError(f"packing.grains_file {str(p)!r} does not parse: {exc}") from exc


def validate_grains(grains: list[Polygon], width_m: float, max_overlap_fraction: float) -> None:
    """The checks of the module doc; raises ConfigError naming the first offending grain."""
    if not grains:
        raise ConfigError("packing: there are no grains (0 grains in the input)")
    tol = 1e-12 * width_m
    for k, g in enumerate(grains):
        v = g.vertices
        if v[:, 0].min() < -tol or v[:, 0].max() > width_m + tol or v[:, 1].min() < -tol:
            raise ConfigError(
                f"packing: grain {k} lies outside the box 0 <= x <= {width_m:g} m, y >= 0 "
                f"(its vertices span x [{v[:, 0].min():g}, {v[:, 0].max():g}] m, "
                f"y from {v[:, 1].min():g} m)"
            )
    shapes = [g.to_shapely() for g in grains]
    tree = shapely.STRtree(shapes)
    for a, b in zip(*tree.query(shapes, predicate="intersects"), strict=True):
        if a >= b:
            continue
        overlap = shapes[a].intersection(shapes[b]).area
        limit = max_overlap_fraction * min(shapes[a].area, shapes[b].area)
        if overlap > limit:
            raise ConfigError(
                f"packing: grains {a} and {b} overlap by {overlap:.3g} m², more than "
                f"max_initial_overlap_fraction = {max_overlap_fraction:g} of the smaller grain "
                f"({limit:.3g} m²)"
            )


def load_grains(s: PackingSection) -> tuple[list[Polygon], float]:
    """The grains (m, box frame) and the inner box width W (m), checked (module doc).

    ``source = "generate"``: :func:`pfdem.dem.generate_packing` packed by the piston stress.
    """
    if s.source == "file":
        grains = read_grains_file(s.grains_file)
        width = s.box_width_m
    else:
        from pfdem.dem import PackingSpec, generate_packing

        spec = PackingSpec(
            n_grains=s.n_grains,
            mean_radius_m=s.mean_radius_m,
            radius_cv=s.radius_cv,
            irregularity=s.irregularity,
            n_vertices=s.n_vertices,
            seed=s.seed,
        )
        packed = generate_packing(
            spec,
            contact_law(s, s.mean_radius_m),
            thickness_m=s.thickness_m,
            density_kg_per_m3=s.grain_density_kg_per_m3,
            stress_pa=s.stress_pa,
            max_iterations=20 * s.dem_max_iterations,
        )
        if not packed.result.converged:
            raise ConfigError(
                f"packing: the generated grains did not pack: {packed.result.message}"
            )
        # packed grains touch the walls and each other by the DEM's elastic overlaps, which the
        # first coupling's equilibrium restores: no further checks
        return packed.grain_polygons(), packed.width_m
    validate_grains(grains, width, s.max_initial_overlap_fraction)
    return grains, width
