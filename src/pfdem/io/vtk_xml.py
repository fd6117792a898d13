"""VTK XML files with appended raw binary data: ImageData (.vti) and UnstructuredGrid (.vtu).

Why not pyevtk: pyevtk 1.7.0 writes each array with ``struct.pack(fmt, *np.ravel(a))``, which
unpacks every value into a Python argument: ~1 ms of CPU per 215 x 53 array with the GIL held,
in the output thread that the stepping shares the GIL with (3.3 ms per main-job snapshot of
5 fields). Here each array is one ``ndarray.tobytes(order="F")``, a copy of its memory
(``benchmarks/snapshot_writes.py`` prints both; ``docs/performance.md``, "Snapshot writes").

The format (VTK XML, "appended" data, ``encoding="raw"``): an XML header naming each
``DataArray`` (name, type, number of components, ``offset`` in bytes into the appended block),
then ``<AppendedData encoding="raw">``, a newline and ``_``, and for each array in header
order its byte count as a UInt64 (``header_type="UInt64"``) followed by its values in this
machine's byte order (``byte_order``), arrays of several dimensions in Fortran order (the
first index fastest, as VTK numbers the cells), points as interleaved x, y, z. The files are
byte for byte those of pyevtk 1.7.0's ``imageToVTK`` and ``unstructuredGridToVTK`` for the
same inputs (``tests/unit/io/test_vtk_xml.py``), so whatever read the earlier files reads
these. The one difference: an array name holding ``&``, ``<``, ``>`` or ``"`` is escaped
here, where pyevtk writes invalid XML.

Supported value types: int8 to int64, uint8 to uint64, float32, float64 (VTK's names).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

VTK_LINE = 3
"""VTK cell type of a two-point line."""
VTK_POLY_LINE = 4
"""VTK cell type of a polyline (its points in order)."""
VTK_POLYGON = 7
"""VTK cell type of a polygon (its vertices in order)."""

_VTK_TYPES = {
    "int8": "Int8",
    "uint8": "UInt8",
    "int16": "Int16",
    "uint16": "UInt16",
    "int32": "Int32",
    "uint32": "UInt32",
    "int64": "Int64",
    "uint64": "UInt64",
    "float32": "Float32",
    "float64": "Float64",
}
_BYTE_ORDER = "LittleEndian" if sys.byteorder == "little" else "BigEndian"
_DECLARATION = '<?xml version="1.0"?>'
_APPENDED = '\n<AppendedData encoding="raw">\n_'
_END = b"\n</AppendedData>\n</VTKFile>"


def quote_attr(value: str) -> str:
    """``value`` escaped and quoted as an XML attribute value, as the standard library's
    ``xml.sax.saxutils.quoteattr`` does (whose import pulls in urllib, http and ssl: ~19 ms
    of the run's imports): ``&``, ``<``, ``>``, newline, carriage return and tab become
    entities; quoted with ``"``, or ``'`` if the value holds ``"`` but no ``'``, else ``"``
    with ``"`` as ``&quot;``."""
    for raw, entity in (
        ("&", "&amp;"), (">", "&gt;"), ("<", "&lt;"),
        ("\n", "&#10;"), ("\r", "&#13;"), ("\t", "&#9;"),
    ):  # fmt: skip
        value = value.replace(raw, entity)
    if '"' not in value:
        return f'"{value}"'
    if "'" not in value:
        return f"'{value}'"
    return '"' + value.replace('"', "&quot;") + '"'


def _name(name: str) -> str:
    """An array name inside ``Name="..."``: as pyevtk writes it where that is valid XML."""
    for raw, entity in (("&", "&amp;"), ("<", "&lt;"), (">", "&gt;"), ('"', "&quot;")):
        name = name.replace(raw, entity)
    return name


class _Appended:
    """The ``DataArray`` lines of a header and the appended block they point into."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.blocks: list[bytes] = []
        self._offset = 0

    def add(self, name: str, values: NDArray[np.generic], components: int = 1) -> None:
        kind = _VTK_TYPES.get(values.dtype.name)
        if kind is None:
            raise ValueError(
                f"VTK array {name!r}: dtype {values.dtype} is not supported; use one of "
                f"{', '.join(_VTK_TYPES)}"
            )
        data = values.astype(values.dtype.newbyteorder("="), copy=False).tobytes(order="F")
        self.lines.append(
            f'\n<DataArray Name="{_name(name)}" NumberOfComponents="{components}" '
            f'type="{kind}" format="appended" offset="{self._offset}"/>'
        )
        self.blocks += [np.uint64(len(data)).tobytes(), data]
        self._offset += 8 + len(data)

    def add_cell_data(self, cell_data: Mapping[str, NDArray[np.generic]]) -> None:
        """A ``CellData`` section (the first array named its ``Scalars``); none if empty."""
        if not cell_data:
            return
        self.lines.append(f'\n<CellData Scalars="{_name(next(iter(cell_data)))}">')
        for name, values in cell_data.items():
            self.add(name, values)
        self.lines.append("\n</CellData>")

    def write(self, path: str | Path, head: str, tail: str) -> None:
        """Write ``head``, the ``DataArray`` lines, ``tail`` and the appended block."""
        with open(path, "wb") as fh:
            fh.write((head + "".join(self.lines) + tail + _APPENDED).encode())
            fh.writelines(self.blocks)
            fh.write(_END)


def _vtk_file(kind: str) -> str:
    return (
        f'{_DECLARATION}\n<VTKFile type="{kind}" version="1.0" byte_order="{_BYTE_ORDER}" '
        'header_type="UInt64">'
    )


def _three_floats(name: str, values: Sequence[float]) -> str:
    if len(values) != 3:
        raise ValueError(f"{name}: 3 values (x, y, z) expected, got {len(values)}")
    return "".join(f"{float(v)!r} " for v in values)


def write_image_data(
    path: str | Path,
    origin: Sequence[float],
    spacing: Sequence[float],
    cell_data: Mapping[str, ArrayLike],
) -> None:
    """Write ``path`` (.vti): cell data on a uniform grid of ``shape`` cells (the arrays'
    common 3-D shape; a 2-D grid is one layer, shape (nx, ny, 1)) whose first corner is at
    ``origin`` and whose cells are ``spacing`` wide (m, or any length unit), each array in
    Fortran order (x fastest). As pyevtk's ``imageToVTK(path, origin, spacing, cellData)``.
    """
    arrays = {name: np.asarray(values) for name, values in cell_data.items()}
    if not arrays:
        raise ValueError("cell_data: at least one array is needed to size the image")
    shape = next(iter(arrays.values())).shape
    for name, values in arrays.items():
        if values.ndim != 3 or values.shape != shape:
            raise ValueError(
                f"cell_data[{name!r}]: shape {values.shape}, expected the 3-D shape {shape} "
                "of the first array (a 2-D grid as one layer: (nx, ny, 1))"
            )
    for k, step in enumerate(spacing):
        if not np.isfinite(step) or float(step) == 0.0:
            raise ValueError(f"spacing[{k}] = {step}: a cell needs a finite nonzero width")
    extent = " ".join(f"0 {n:d}" for n in shape)
    appended = _Appended()
    appended.add_cell_data(arrays)
    head = (
        f'{_vtk_file("ImageData")}\n<ImageData WholeExtent="{extent}" '
        f'Origin="{_three_floats("origin", origin)}" '
        f'Spacing="{_three_floats("spacing", spacing)}">\n<Piece Extent="{extent}">'
    )
    appended.write(path, head, "\n</Piece>\n</ImageData>")


def write_unstructured_grid(
    path: str | Path,
    points: ArrayLike,
    connectivity: ArrayLike,
    offsets: ArrayLike,
    cell_types: ArrayLike,
    cell_data: Mapping[str, ArrayLike],
) -> None:
    """Write ``path`` (.vtu): cells of ``points`` (shape (n, 3), x y z) with cell data.

    Cell ``k`` is the points ``connectivity[offsets[k-1]:offsets[k]]`` (``offsets``: the end
    of each cell in ``connectivity``) of VTK type ``cell_types[k]`` (:data:`VTK_POLYGON` ...);
    each ``cell_data`` array has one value per cell. As pyevtk's
    ``unstructuredGridToVTK(path, x, y, z, connectivity, offsets, cell_types, cellData)``
    with ``x, y, z`` the columns of ``points``.
    """
    xyz = np.ascontiguousarray(points)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or xyz.shape[0] == 0:
        raise ValueError(f"points: shape {xyz.shape}, expected (n >= 1, 3)")
    cells = {
        "connectivity": np.asarray(connectivity),
        "offsets": np.asarray(offsets),
        "types": np.asarray(cell_types),
    }
    n_cells = cells["types"].size
    for name, values in cells.items():
        if values.ndim != 1:
            raise ValueError(f"{name}: shape {values.shape}, expected a 1-D array")
    if n_cells == 0 or cells["offsets"].size != n_cells:
        raise ValueError(
            f"offsets: {cells['offsets'].size} entries for {n_cells} cell types; "
            "one per cell, at least one cell"
        )
    arrays = {name: np.asarray(values) for name, values in cell_data.items()}
    for name, values in arrays.items():
        if values.shape != (n_cells,):
            raise ValueError(
                f"cell_data[{name!r}]: shape {values.shape}, expected ({n_cells},): one "
                "value per cell"
            )
    appended = _Appended()
    appended.lines.append("\n<Points>")
    appended.add("points", xyz.T, components=3)  # xyz.T in Fortran order: x y z per point
    appended.lines.append("\n</Points>\n<Cells>")
    for name, values in cells.items():
        appended.add(name, values)
    appended.lines.append("\n</Cells>")
    appended.add_cell_data(arrays)
    head = (
        f"{_vtk_file('UnstructuredGrid')}\n<UnstructuredGrid>\n"
        f'<Piece NumberOfPoints="{xyz.shape[0]}" NumberOfCells="{n_cells}">'
    )
    appended.write(path, head, "\n</Piece>\n</UnstructuredGrid>")
