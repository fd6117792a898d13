"""One contact per connected overlap region, checked against closed forms and shapely."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from pfdem.dem import Body, ContactLaw, DEMSystem, Polygon, overlap_regions, regular_polygon

U_SLOT = Polygon([[0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]])


def peg(x0: float, x1: float, y0: float = 1.3, y1: float = 1.9) -> Polygon:
    return Polygon([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def two_body_system(fixed: Polygon, free: Polygon, k_n: float, thickness: float) -> DEMSystem:
    bodies = [Body(fixed, blocked_dofs=("x", "y", "rotation")), Body(free, density=1.0)]
    return DEMSystem(bodies, ContactLaw(k_n=k_n), thickness=thickness, time_step=1.0)


def test_peg_wedged_symmetrically_in_a_u_slot_feels_no_net_force() -> None:
    k_n, t = 1e12, 1e-2
    system = two_body_system(U_SLOT, peg(0.9, 2.1), k_n, t)
    contacts = system.contacts()
    assert len(contacts) == 2  # one per arm, each arm possibly cut by a decomposition diagonal
    one_arm = k_n * t * 0.6 * 0.1  # F = k_n t A with A = h w per arm
    for c in contacts:
        assert c.normal_force == pytest.approx(one_arm, rel=1e-12)
        assert abs(abs(c.normal[0]) - 1.0) < 1e-12  # horizontal, away from each arm
        assert sum(shapely.Polygon(p).area for p in c.overlap_polygons) == pytest.approx(0.06)
    assert abs(system.contact_force[1]).max() <= 1e-9 * one_arm
    assert abs(system.contact_torque[1]) <= 1e-9 * one_arm


def test_peg_wedged_off_centre_is_pushed_by_the_overlap_difference() -> None:
    k_n, t, h = 1e12, 1e-2, 0.6
    w_left, w_right = 0.1, 0.15
    system = two_body_system(U_SLOT, peg(1.0 - w_left, 2.0 + w_right), k_n, t)
    expected_fx = -k_n * t * h * (w_right - w_left)  # towards the arm it overlaps less
    assert system.contact_force[1, 0] == pytest.approx(expected_fx, rel=1e-10)
    assert abs(system.contact_force[1, 1]) <= 1e-9 * abs(expected_fx)


def v_groove(half_width: float) -> Polygon:
    """Solid below y = |x| (a 90° V-groove with its apex at the origin)."""
    w = half_width
    return Polygon([[-w, -w], [w, -w], [w, w], [0.0, 0.0], [-w, w]])


def circular_segment_area(radius: float, distance: float) -> float:
    """Area (m²) of the part of a disc of radius R beyond a chord at distance d from its centre."""
    return radius**2 * math.acos(distance / radius) - distance * math.sqrt(radius**2 - distance**2)


def test_disc_in_a_90_degree_v_groove_gets_two_contacts_along_the_face_normals() -> None:
    radius, depth, t = 1e-4, 0.1e-4, 1e-4
    d = radius - depth  # distance from the disc centre to each face
    centre = (0.0, d * math.sqrt(2.0))  # on the groove axis
    disc = regular_polygon(720, radius, center=centre)
    k_n = 5e6 / (t * circular_segment_area(radius, d))  # 5 MN per face for the circle
    system = two_body_system(v_groove(3 * radius), disc, k_n, t)
    contacts = system.contacts()
    assert len(contacts) == 2
    for c in contacts:
        # exact clip of the polygonal disc by each face's half-plane
        x_sign = -np.sign(c.overlap_centroid[0])
        face = shapely.Polygon([[0, 0], [-x_sign * 1.0, 1.0], [-x_sign * 1.0, -1.0]])
        exact = disc.to_shapely().intersection(face).area
        assert c.overlap_area == pytest.approx(exact, rel=1e-9)
        np.testing.assert_allclose(c.normal, [x_sign / math.sqrt(2), 1 / math.sqrt(2)], atol=1e-9)
        assert c.normal_force == pytest.approx(5e6, rel=2e-4)  # polygon vs circle
    # exact net: two faces at 45°, F = 2 k_n t A cos 45° = √2 k_n t A (the old single-contact
    # law gave 2 k_n t A = 1.0003e7 N)
    net_exact = sum(c.normal_force * c.normal for c in contacts)
    np.testing.assert_allclose(system.contact_force[1], net_exact, rtol=1e-12, atol=1e-9)
    assert system.contact_force[1, 1] == pytest.approx(math.sqrt(2.0) * 5e6, rel=2e-4)
    assert abs(system.contact_force[1, 0]) <= 1e-6 * system.contact_force[1, 1]


def random_star(rng: np.random.Generator, centre: np.ndarray) -> Polygon:
    n = int(rng.integers(6, 25))
    ang = 2 * np.pi * (np.arange(n) + rng.uniform(0.0, 0.9, n)) / n
    r = rng.uniform(0.3, 1.0, n)
    return Polygon(np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)]))


def test_regions_are_the_connected_components_of_the_shapely_intersection() -> None:
    rng = np.random.default_rng(3)
    multi = 0
    for _ in range(300):
        a = random_star(rng, np.zeros(2))
        b = random_star(rng, rng.uniform(-0.9, 0.9, 2))
        ref = a.to_shapely().intersection(b.to_shapely())
        parts = [g for g in getattr(ref, "geoms", [ref]) if g.geom_type == "Polygon"]
        areas = sorted(p.area for p in parts if p.area > 1e-9)
        if any(1e-14 < p.area <= 1e-9 for p in parts):
            continue  # slivers: GEOS and the clip may disagree on whether they touch
        regions = overlap_regions(a, b)
        assert sorted(g.area for g in regions) == pytest.approx(areas, abs=1e-10)
        multi += len(areas) > 1
    assert multi > 20


def test_wall_contacts_use_the_wall_stiffness_and_grain_contacts_the_grain_one() -> None:
    from pfdem.dem import DEMInputError, plate, relax_to_equilibrium

    law = ContactLaw(k_n=1e12, k_n_wall=4e12)
    # a grain pressed by 1 N on a plate settles at V = F / k_n_wall
    grain = Body(regular_polygon(30, 1e-4, center=(0.0, 0.99e-4)), density=2650.0,
                 applied_force=(0.0, -1.0), blocked_dofs=("x", "rotation"))  # fmt: skip
    system = DEMSystem([plate(-2e-4, 2e-4, -1e-4, 0.0), grain], law, thickness=1e-4,
                       local_damping=0.5)  # fmt: skip
    relax_to_equilibrium(system, 1.0, monitor_body=1, max_iterations=20000,
                         unbalanced_tolerance=1e-4).raise_if_not_converged()  # fmt: skip
    assert system.contacts()[0].overlap_volume == pytest.approx(1.0 / 4e12, rel=1e-3)
    # two grains: F = k_n V
    a = Body(regular_polygon(6, 1.0), density=1.0)
    b = Body(regular_polygon(6, 1.0, center=(1.9, 0.0)), density=1.0)
    (c,) = DEMSystem([a, b], law, thickness=0.1, time_step=1.0).contacts()
    assert c.normal_force == pytest.approx(1e12 * c.overlap_volume, rel=1e-12)
    with pytest.raises(DEMInputError, match="k_n_wall"):
        ContactLaw(k_n=1.0, k_n_wall=0.0)
