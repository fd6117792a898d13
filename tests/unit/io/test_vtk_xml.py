"""pfdem's VTK XML writer gives the bytes pyevtk 1.7.0 gave for the same inputs (ImageData,
UnstructuredGrid, the DEM bodies and contacts), and the .pvd the bytes of the former
``xml.sax.saxutils.quoteattr`` quoting; the golden files under ``data/`` were written once by
pyevtk 1.7.0 and need no pyevtk."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pfdem.dem.vtk_output import DEMFrame, write_dem_frame_vtk
from pfdem.io.vtk_series import pvd_text, write_image_vtk
from pfdem.io.vtk_xml import (
    VTK_LINE,
    VTK_POLYGON,
    quote_attr,
    write_image_data,
    write_unstructured_grid,
)

DATA = Path(__file__).parent / "data"
little_endian = pytest.mark.skipif(
    sys.byteorder != "little", reason="the golden files were written on a little-endian machine"
)


def _pyevtk_hl():
    pytest.importorskip("pyevtk", reason="pyevtk (the dev extra) is the reference")
    from pyevtk import hl

    return hl


def _grid_arrays(shape, dtypes, order, seed=0):
    rng = np.random.default_rng(seed)
    arrays = {}
    for k, dtype in enumerate(dtypes):
        if np.dtype(dtype).kind == "f":
            values = rng.standard_normal(shape).astype(dtype)
            values.flat[0] = np.nan
        else:
            info = np.iinfo(dtype)
            values = rng.integers(info.min, info.max, size=shape, dtype=dtype, endpoint=True)
        arrays[f"field {k}"] = np.asarray(values, order=order)
    return arrays


@pytest.mark.parametrize(
    ("shape", "dtypes", "order"),
    [
        ((7, 5, 1), ["float64"], "F"),  # a 2-D grid as one layer, one array
        ((7, 5, 1), ["float64", "float64", "float64", "float64", "float64"], "F"),
        ((4, 3, 2), ["float64", "float32"], "C"),  # 3-D, C order (written in F order)
        ((4, 3, 2), ["int8", "uint8", "int16", "uint16", "int32", "uint32"], "F"),
        ((2, 6, 3), ["int64", "uint64", "float64"], "C"),
        ((1, 1, 1), ["float64"], "C"),
    ],
)
def test_image_data_bytes_are_pyevtk_s(tmp_path, shape, dtypes, order):
    hl = _pyevtk_hl()
    arrays = _grid_arrays(shape, dtypes, order)
    origin, spacing = (-1.5e-6, 0.0, 2.0), (1e-7, 3.25e-7, 1.0)
    theirs = hl.imageToVTK(str(tmp_path / "theirs"), origin=origin, spacing=spacing,
                           cellData=dict(arrays))  # fmt: skip
    ours = tmp_path / "ours.vti"
    write_image_data(ours, origin, spacing, arrays)
    assert ours.read_bytes() == Path(theirs).read_bytes()


def test_image_data_of_another_byte_order_is_written_in_this_machine_s(tmp_path):
    hl = _pyevtk_hl()
    native = _grid_arrays((3, 4, 1), ["float64", "int32"], "F")
    swapped = {k: v.astype(v.dtype.newbyteorder("S")) for k, v in native.items()}
    theirs = hl.imageToVTK(str(tmp_path / "theirs"), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0),
                           cellData=native)  # fmt: skip
    write_image_data(tmp_path / "ours.vti", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), swapped)
    assert (tmp_path / "ours.vti").read_bytes() == Path(theirs).read_bytes()


def _tiny_grid():
    points = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0.5, 2, 0]])
    return points, np.array([0, 1, 2, 2, 3]), np.array([3, 5]), np.array([7, 3], np.uint8)


@pytest.mark.parametrize("n_arrays", [0, 1, 3])
def test_unstructured_grid_bytes_are_pyevtk_s(tmp_path, n_arrays):
    hl = _pyevtk_hl()
    points, connectivity, offsets, types = _tiny_grid()
    data = {f"a{k}": np.array([1.5, -2.0]) * (k + 1) for k in range(n_arrays)}
    data = data | ({"n": np.array([4, 5], np.int32)} if n_arrays > 1 else {})
    x, y, z = (np.ascontiguousarray(points[:, k]) for k in range(3))
    theirs = hl.unstructuredGridToVTK(str(tmp_path / "theirs"), x, y, z, connectivity,
                                      offsets, types, cellData=dict(data) or None)  # fmt: skip
    ours = tmp_path / "ours.vtu"
    write_unstructured_grid(ours, points, connectivity, offsets, types, data)
    assert ours.read_bytes() == Path(theirs).read_bytes()


def _frame(n_contacts: int) -> DEMFrame:
    rng = np.random.default_rng(1)
    counts = np.array([4, 5, 3])
    contacts = np.array([(0, 1), (1, 2), (0, 2)])[:n_contacts]
    return DEMFrame(
        vertex_counts=counts,
        vertices_m=rng.random((counts.sum(), 2)) * 1e-4,
        centroids_m=rng.random((3, 2)) * 1e-4,
        wall=np.array([False, True, False]),
        velocity_m_per_s=rng.standard_normal((3, 2)),
        rotation_rad=rng.standard_normal(3),
        contact_bodies=contacts.reshape(-1, 2),
        contact_points_m=rng.random((n_contacts, 2)) * 1e-4,
        normal_force_n=rng.random(n_contacts),
        tangential_force_n=rng.standard_normal(n_contacts),
        overlap_area_m2=rng.random(n_contacts) * 1e-12,
    )


def _pyevtk_dem_files(frame: DEMFrame, stem: Path) -> tuple[Path, Path]:
    """The DEM files as ``pfdem.dem.vtk_output`` wrote them with pyevtk (its former code)."""
    hl = _pyevtk_hl()

    def write(name, xy, cells, tid, data):
        x = np.ascontiguousarray(xy[:, 0], dtype=np.float64)
        y = np.ascontiguousarray(xy[:, 1], dtype=np.float64)
        return Path(hl.unstructuredGridToVTK(
            str(stem.with_name(stem.name + name)), x, y, np.zeros_like(x),
            np.asarray([k for c in cells for k in c], dtype=np.int64),
            np.cumsum([len(c) for c in cells]).astype(np.int64),
            np.full(len(cells), tid, dtype=np.uint8),
            cellData={k: np.ascontiguousarray(v, dtype=np.float64) for k, v in data.items()},
        ))  # fmt: skip

    starts = np.concatenate([[0], np.cumsum(frame.vertex_counts)])
    cells = [list(range(starts[b], starts[b + 1])) for b in range(frame.n_bodies)]
    bodies = write("_bodies", frame.vertices_m, cells, VTK_POLYGON, {
        "body": np.arange(frame.n_bodies), "wall": frame.wall.astype(float),
        "velocity_x_m_per_s": frame.velocity_m_per_s[:, 0],
        "velocity_y_m_per_s": frame.velocity_m_per_s[:, 1],
        "rotation_rad": frame.rotation_rad,
    })  # fmt: skip
    n = frame.n_contacts
    xy = np.zeros((max(3 * n, 2), 2))
    for k, (i, j) in enumerate(frame.contact_bodies):
        xy[3 * k : 3 * k + 3] = (
            frame.centroids_m[i],
            frame.contact_points_m[k],
            frame.centroids_m[j],
        )
    names = ("normal_force_n", "tangential_force_n", "overlap_area_m2")
    if n:
        lines = [[3 * k, 3 * k + 1, 3 * k + 2] for k in range(n)]
        data = {name: getattr(frame, name) for name in names}
        contacts = write("_contacts", xy, lines, 4, data)
    else:
        contacts = write("_contacts", xy, [[0, 1]], VTK_LINE, {k: np.zeros(1) for k in names})
    return bodies, contacts


@pytest.mark.parametrize("n_contacts", [0, 1, 3])
def test_dem_bodies_and_contacts_bytes_are_pyevtk_s(tmp_path, n_contacts):
    frame = _frame(n_contacts)
    theirs = _pyevtk_dem_files(frame, tmp_path / "theirs")
    ours = write_dem_frame_vtk(frame, tmp_path / "ours")
    assert [p.name for p in ours] == ["ours_bodies.vtu", "ours_contacts.vtu"]
    assert all(p.is_absolute() for p in ours)
    for mine, reference in zip(ours, theirs, strict=True):
        assert mine.read_bytes() == reference.read_bytes()


@little_endian
def test_golden_image_data():
    a = np.arange(6.0).reshape(3, 2, 1) / 4
    k = np.arange(6, dtype=np.int32).reshape(3, 2, 1) - 2
    written = _write_to_bytes(
        lambda p: write_image_data(p, (-0.5, 0.25, 0.0), (1.0, 0.5, 1.0), {"a": a, "k": k})
    )
    assert written == (DATA / "tiny_image.vti").read_bytes()


@little_endian
def test_golden_unstructured_grid():
    points, connectivity, offsets, types = _tiny_grid()
    written = _write_to_bytes(
        lambda p: write_unstructured_grid(
            p, points, connectivity, offsets, types, {"f": np.array([1.5, -2.0])}
        )
    )
    assert written == (DATA / "tiny_grid.vtu").read_bytes()


def _write_to_bytes(write) -> bytes:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "file"
        write(path)
        return path.read_bytes()


def test_write_image_vtk_places_the_snapshot_and_its_index(tmp_path):
    coords = {"phase": np.arange(1.0), "x_m": np.array([0.5, 1.5, 2.5]), "y_m": np.array([1.0])}
    field = np.asfortranarray(np.arange(3.0).reshape(3, 1, 1))
    path = write_image_vtk(tmp_path, 4, 2.5, coords, {"c": field})
    assert path == tmp_path / "snapshot_0004.vti"
    expected = _write_to_bytes(lambda p: write_image_data(p, (0.0, 0.5, 0.0), (1.0, 1.0, 1.0),
                                                          {"c": field}))  # fmt: skip
    assert path.read_bytes() == expected
    assert (tmp_path / "snapshots.pvd").read_text() == pvd_text([(2.5, "snapshot_0004.vti")])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["snapshot_0004.vti", "snapshots.pvd"]


ATTRIBUTE_VALUES = [
    "snapshot_0003.vti",
    "a&b<c>d",
    'say "hi"',
    "it's",
    "both ' and \"",
    "tab\tnew\nline\rret",
    "&amp; already",
    "",
]


@pytest.mark.parametrize("value", ATTRIBUTE_VALUES)
def test_quote_attr_is_saxutils_quoteattr(value):
    from xml.sax.saxutils import quoteattr

    assert quote_attr(value) == quoteattr(value)


def test_pvd_bytes_are_the_former_ones():
    entries = [(0.0, "snapshot_0000.vti"), (26231.597157439362, "snapshot_0001.vti"),
               (1e-300, "dem_bodies_0002.vtu")]  # fmt: skip
    assert pvd_text(entries) == (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
        "  <Collection>\n"
        '    <DataSet timestep="0.0" part="0" file="snapshot_0000.vti"/>\n'
        '    <DataSet timestep="26231.597157439362" part="0" file="snapshot_0001.vti"/>\n'
        '    <DataSet timestep="1e-300" part="0" file="dem_bodies_0002.vtu"/>\n'
        "  </Collection>\n"
        "</VTKFile>\n"
    )


def test_the_vtk_writers_do_not_import_xml_sax():
    """``xml.sax.saxutils`` pulled urllib, http.client, ssl and email into the run (~19 ms)."""
    code = (
        "import sys, pfdem.io.run_folder, pfdem.io.vtk_series, pfdem.dem.vtk_output\n"
        "print(sorted(m for m in ('xml.sax', 'urllib.request', 'ssl', 'pyevtk') "
        "if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env)  # fmt: skip
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda p: write_image_data(p, (0, 0, 0), (1, 1, 1), {}), "at least one array"),
        (lambda p: write_image_data(p, (0, 0), (1, 1, 1), {"a": np.zeros((2, 2, 1))}),
         r"origin: 3 values"),
        (lambda p: write_image_data(p, (0, 0, 0), (1, 0, 1), {"a": np.zeros((2, 2, 1))}),
         r"spacing\[1\] = 0"),
        (lambda p: write_image_data(p, (0, 0, 0), (1, 1, 1), {"a": np.zeros((2, 2))}),
         r"cell_data\['a'\]: shape \(2, 2\)"),
        (lambda p: write_image_data(
            p, (0, 0, 0), (1, 1, 1), {"a": np.zeros((2, 2, 1)), "b": np.zeros((2, 3, 1))}),
         r"cell_data\['b'\]: shape \(2, 3, 1\), expected the 3-D shape \(2, 2, 1\)"),
        (lambda p: write_image_data(p, (0, 0, 0), (1, 1, 1), {"a": np.zeros((2, 2, 1), bool)}),
         "dtype bool is not supported"),
        (lambda p: write_unstructured_grid(p, np.zeros((3, 2)), [0], [1], [1], {}),
         r"points: shape \(3, 2\)"),
        (lambda p: write_unstructured_grid(p, np.zeros((3, 3)), [0, 1], [1, 2], [1], {}),
         "offsets: 2 entries for 1 cell types"),
        (lambda p: write_unstructured_grid(p, np.zeros((3, 3)), [0], [1], [1], {"f": [1, 2]}),
         r"cell_data\['f'\]: shape \(2,\), expected \(1,\)"),
    ],
)  # fmt: skip
def test_bad_input_is_refused_by_name(tmp_path, call, message):
    with pytest.raises(ValueError, match=message):
        call(tmp_path / "f")


def test_a_name_with_markup_characters_is_escaped(tmp_path):
    """pyevtk wrote such names raw (invalid XML); here they read back as given."""
    from xml.etree import ElementTree

    name = 'c<1> & "d"'
    write_image_data(tmp_path / "f.vti", (0, 0, 0), (1, 1, 1), {name: np.zeros((2, 1, 1))})
    lines = (tmp_path / "f.vti").read_bytes().split(b"\n")
    arrays = [ElementTree.fromstring(line) for line in lines if line.startswith(b"<DataArray")]
    cell_data = next(line for line in lines if line.startswith(b"<CellData"))
    assert [a.get("Name") for a in arrays] == [name]
    assert ElementTree.fromstring(cell_data + b"</CellData>").get("Scalars") == name
