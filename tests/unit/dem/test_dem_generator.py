"""Generated packings: reproducible from the seed, in the box, carrying the piston stress."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.dem import ContactLaw, DEMInputError, packing_fabric
from pfdem.dem.generator import PackingSpec, generate_packing, irregular_grains

LAW = ContactLaw(k_n=1e13, friction_coefficient=0.3, k_t=1e4)
T = 1e-4


def test_grains_follow_the_seed_and_the_size_distribution() -> None:
    spec = PackingSpec(n_grains=200, mean_radius_m=1e-4, radius_cv=0.3, irregularity=0.3, seed=4)
    a, width, top = irregular_grains(spec)
    b, _, _ = irregular_grains(spec)
    c, _, _ = irregular_grains(PackingSpec(200, 1e-4, 0.3, 0.3, seed=5))
    assert all(np.array_equal(p.vertices, q.vertices) for p, q in zip(a, b, strict=True))
    assert not np.array_equal(a[0].vertices, c[0].vertices)
    # equivalent radii: log-normal with mean 1e-4 m and cv 0.3 (star noise adds a little)
    r_eq = np.sqrt([p.area / np.pi for p in a])
    assert r_eq.mean() == pytest.approx(1e-4, rel=0.08)
    assert r_eq.std() / r_eq.mean() == pytest.approx(0.3, abs=0.06)
    assert all(p.vertices[:, 0].min() > 0 and p.vertices[:, 0].max() < width for p in a)
    assert max(p.vertices[:, 1].max() for p in a) < top


def test_piston_packing_is_reproducible_and_carries_the_stress() -> None:
    spec = PackingSpec(n_grains=12, mean_radius_m=1e-4, seed=2)
    sigma = 1e5
    p = generate_packing(spec, LAW, thickness_m=T, stress_pa=sigma)
    assert p.result.converged, p.result.message
    q = generate_packing(spec, LAW, thickness_m=T, stress_pa=sigma)
    np.testing.assert_array_equal(p.system.position, q.system.position)
    s = p.system
    assert p.piston is not None
    force = s.transmitted_force(p.piston, (0.0, 1.0))
    assert force == pytest.approx(sigma * p.width_m * T, rel=0.02)
    volume = p.width_m * p.piston_height_m() * T
    assert -packing_fabric(s, volume).stress[1, 1] == pytest.approx(sigma, rel=0.05)
    for poly in p.grain_polygons():
        v = poly.vertices
        assert v[:, 0].min() > -0.05e-4 and v[:, 0].max() < p.width_m + 0.05e-4
        assert v[:, 1].min() > -0.05e-4 and v[:, 1].max() < p.piston_height_m() + 0.05e-4


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_grains": 0, "mean_radius_m": 1e-4}, "n_grains"),
        ({"n_grains": 5, "mean_radius_m": -1.0}, "mean_radius_m"),
        ({"n_grains": 5, "mean_radius_m": 1e-4, "irregularity": 0.95}, "irregularity"),
        ({"n_grains": 5, "mean_radius_m": 1e-4, "radius_cv": -0.1}, "radius_cv"),
    ],
)
def test_bad_specs_are_rejected(kwargs: dict, match: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(DEMInputError, match=match):
        PackingSpec(**kwargs)


def test_packing_needs_a_stress_or_gravity() -> None:
    spec = PackingSpec(n_grains=3, mean_radius_m=1e-4)
    with pytest.raises(DEMInputError, match="stress_pa"):
        generate_packing(spec, LAW, thickness_m=T)
    with pytest.raises(DEMInputError, match="stress_pa"):
        generate_packing(spec, LAW, thickness_m=T, stress_pa=0.0)
