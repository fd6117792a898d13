"""Stress and fabric against a closed form; checkpoint round trip; VTK output."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.bench.dem import lattice_packing
from pfdem.dem import Body, ContactLaw, DEMSystem, Polygon, packing_fabric, plate, write_dem_vtk


def squeezed_square(h: float, delta: float, k_n: float, t: float) -> DEMSystem:
    grain = Body(Polygon([[0, 0], [h, 0], [h, h], [0, h]]), density=1.0)
    bottom = plate(-h, 2 * h, -h, delta)
    top = plate(-h, 2 * h, h - delta, 2 * h)
    return DEMSystem([bottom, grain, top], ContactLaw(k_n=k_n), thickness=t, time_step=1.0)


def test_love_weber_stress_of_a_squeezed_grain() -> None:
    h, delta, k_n, t = 1e-3, 1e-5, 1e15, 1e-4
    system = squeezed_square(h, delta, k_n, t)
    volume = h * h * t
    f = k_n * t * h * delta  # each face: F = k_n t A
    fabric = packing_fabric(system, volume)
    # contact points at the overlap centroids, (h - δ)/2 above and below the grain centroid
    sigma_yy = -f * (h - delta) / volume
    assert fabric.stress[1, 1] == pytest.approx(sigma_yy, rel=1e-12)
    assert abs(fabric.stress[0, 0]) <= 1e-12 * abs(sigma_yy)
    assert abs(fabric.stress[0, 1]) <= 1e-12 * abs(sigma_yy)
    assert fabric.mean_stress == pytest.approx(-sigma_yy / 2, rel=1e-12)
    assert fabric.coordination_number == 2.0  # two wall contacts, no grain contact
    assert fabric.n_grains == 1 and fabric.n_grain_contacts == 0


def test_fabric_of_a_lattice_packing() -> None:
    system = lattice_packing(36)
    fabric = packing_fabric(system, 1.0, n_bins=6)
    assert fabric.n_grains == 36
    assert fabric.n_grain_contacts > 36  # a square lattice overlaps its neighbours
    assert np.trace(fabric.fabric) == pytest.approx(1.0)
    assert fabric.normal_histogram.sum() == pytest.approx(1.0)
    # lattice directions: mostly along x (θ≈0 or π) and y (θ≈π/2)
    assert fabric.normal_histogram[[0, 5]].sum() + fabric.normal_histogram[[2, 3]].sum() > 0.9
    expected_z = (2 * fabric.n_grain_contacts + fabric.n_wall_contacts) / 36
    assert fabric.coordination_number == pytest.approx(expected_z)


def test_state_dict_round_trip_continues_bit_for_bit() -> None:
    a = lattice_packing(30)
    a.run(40)
    state = a.state_dict()
    a.run(60)
    b = lattice_packing(30)
    b.load_state_dict(state)
    b.run(60)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.rotation, b.rotation)
    np.testing.assert_array_equal(a.velocity, b.velocity)
    assert [c.tangential_force for c in a.contacts(False)] == [
        c.tangential_force for c in b.contacts(False)
    ]
    assert any(c.tangential_force != 0.0 for c in a.contacts(False))


def test_vtk_files_hold_every_body_and_contact(tmp_path) -> None:  # type: ignore[no-untyped-def]
    system = squeezed_square(1e-3, 1e-5, 1e15, 1e-4)
    bodies, contacts = write_dem_vtk(system, tmp_path / "dem_0000")
    text = bodies.read_text(errors="replace")
    assert 'NumberOfCells="3"' in text and "normal" not in text
    assert 'NumberOfCells="2"' in contacts.read_text(errors="replace")


def test_dem_frame_round_trips_through_flat_arrays() -> None:
    from pfdem.dem import DEMFrame

    system = squeezed_square(1e-3, 1e-5, 1e15, 1e-4)
    system.update_contacts()
    frame = DEMFrame.from_system(system)
    assert frame.n_bodies == 3 and frame.n_contacts == 2
    assert np.allclose(frame.body_vertices(1), system.polygon(1).vertices)
    back = DEMFrame.from_arrays(frame.to_arrays())
    for name in ("vertex_counts", "vertices_m", "centroids_m", "wall", "contact_bodies",
                 "contact_points_m", "normal_force_n", "tangential_force_n"):  # fmt: skip
        assert np.array_equal(getattr(back, name), getattr(frame, name)), name
    none = {
        k: v for k, v in frame.to_arrays().items() if not k.startswith(("contact", "n", "t", "o"))
    }
    assert DEMFrame.from_arrays(none).n_contacts == 0  # missing contact arrays: no contacts
