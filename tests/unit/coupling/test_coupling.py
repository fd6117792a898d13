"""PF-DEM exchanges: grain detection, rigid motion of phase maps, contact zone and width."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.coupling.dem_to_pf import (
    contact_pressure,
    contact_width,
    contact_width_interpolated,
    contact_zone,
    move_phase_map,
)
from pfdem.coupling.pf_to_dem import GrainDetectionError, grain_centroid, grain_polygon
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient

KAPPA = gradient_coefficient(1.0, 6.0)


def disc(shape, centre, radius):
    i, j = np.indices(shape, dtype=float) + 0.5
    r = np.hypot(i - centre[0], j - centre[1])
    return equilibrium_profile(r - radius, KAPPA, 1.0)


def shoelace(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_polygon_of_a_disc():
    eta = disc((80, 80), (40.3, 39.6), 20.0)
    poly = grain_polygon(eta, n_sectors=30)
    assert len(poly) == 30
    assert shoelace(poly) == pytest.approx(np.pi * 20.0**2, rel=0.015)
    r = np.hypot(poly[:, 0] - 40.3, poly[:, 1] - 39.6)
    np.testing.assert_allclose(r, 20.0, atol=0.15)
    np.testing.assert_allclose(grain_centroid(eta), [40.3, 39.6], atol=1e-6)


def test_polygon_spacing_is_applied():
    eta = disc((60, 60), (30.0, 30.0), 15.0)
    a1 = shoelace(grain_polygon(eta, 24))
    a2 = shoelace(grain_polygon(eta, 24, spacing=2e-6))
    assert a2 == pytest.approx(a1 * 4e-12, rel=1e-12)


def test_grain_cut_by_the_boundary_is_a_clear_error():
    eta = disc((40, 40), (2.0, 20.0), 10.0)
    with pytest.raises(GrainDetectionError, match="no closed"):
        grain_polygon(eta)


def test_integer_translation_is_exact():
    eta = disc((64, 64), (30.0, 30.0), 10.0)
    moved = move_phase_map(eta, translation=(3.0, -2.0))
    np.testing.assert_allclose(
        moved[10:50, 10:50], np.roll(eta, (3, -2), axis=(0, 1))[10:50, 10:50], atol=1e-12
    )


def test_fractional_motion_keeps_the_grain():
    eta = disc((96, 96), (48.0, 48.0), 18.0)
    moved = move_phase_map(eta, translation=(2.37, -1.61), rotation=0.3)
    assert moved.sum() == pytest.approx(eta.sum(), rel=5e-3)
    np.testing.assert_allclose(grain_centroid(moved), [50.37, 46.39], atol=0.02)
    back = move_phase_map(moved, translation=(-2.37, 1.61), rotation=-0.3)
    assert np.max(np.abs(back - eta)) < 0.05


def test_move_away_from_a_wall_keeps_the_wall_value_with_nearest():
    # a phase that reaches the wall at j = 0 (a grain phase through the plate's bottom)
    eta = np.zeros((10, 12))
    eta[:, :4] = 0.09
    eta[:, 4:] = 1.0
    up = (0.0, 1e-3)  # a small move away from the wall
    assert np.all(move_phase_map(eta, up)[:, 0] == 0.0)  # zero fill: the wall row is erased
    kept = move_phase_map(eta, up, outside="nearest")
    np.testing.assert_allclose(kept[:, 0], 0.09, rtol=1e-12)
    np.testing.assert_allclose(kept[:, 1:], move_phase_map(eta, up)[:, 1:], rtol=1e-12)
    with pytest.raises(ValueError, match="outside"):
        move_phase_map(eta, up, outside="wrap")


def test_rotation_of_a_square_about_its_centre():
    eta = np.zeros((60, 60))
    eta[20:40, 25:35] = 1.0
    turned = move_phase_map(eta, (0.0, 0.0), rotation=np.pi / 2, centre=(30.0, 30.0))
    np.testing.assert_allclose(turned[25:35, 20:40], 1.0, atol=1e-9)
    assert turned.sum() == pytest.approx(eta.sum(), rel=1e-9)


def test_contact_zone_width_and_pressure():
    shape, radius, centre = (120, 80), 30.0, (60.0, 30.0 + 10.0)
    eta = disc(shape, centre, radius)
    plate = np.zeros(shape, dtype=bool)
    plate[:, :20] = True  # the plate is y < 20: the disc penetrates it by 20 - 10 = 10 cells
    zone = contact_zone(eta, plate, criterion=0.5)
    width = contact_width(zone, normal=(0.0, 1.0))
    chord = 2 * np.sqrt(radius**2 - (centre[1] - 20.0) ** 2)
    assert width == pytest.approx(chord, abs=2.0)
    assert contact_width(contact_zone(eta, plate, criterion=0.1), (0.0, 1.0)) > width
    assert contact_pressure(1e-3, width * 2.5e-6, 1e-4) == pytest.approx(1e-3 / (width * 2.5e-10))
    with pytest.raises(ValueError, match="contact surface"):
        contact_pressure(1.0, 0.0, 1.0)


def test_interpolated_width_follows_the_disc_continuously():
    shape, radius = (120, 80), 30.0
    plate = np.zeros(shape, dtype=bool)
    plate[:, :20] = True
    widths = []
    for centre_y in np.linspace(40.0, 41.0, 6):  # the disc rises by one cell in 5 steps
        eta = disc(shape, (60.0, centre_y), radius)
        zone = contact_zone(eta, plate, criterion=0.5)
        widths.append(contact_width_interpolated(eta, zone, 0.5))
        depth = 20.0 - (centre_y - radius)
        # η = ½ is the disc's edge: the chord of the lowest plate row's upper face region
        assert widths[-1] == pytest.approx(
            2 * np.sqrt(radius**2 - (radius - depth + 0.5) ** 2), abs=0.6
        )
    assert np.all(np.diff(widths) < 0)  # strictly shrinking, not in whole-cell steps
