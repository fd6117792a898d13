"""PNG files of rendered figures: one filter for every row, then zlib.

matplotlib saves a PNG through Pillow, which chooses a filter for each row by trying the five
of the PNG standard (the sum of the filtered bytes, after libpng): 55-66 ms of the main job's
fields map (2000 × 1040 RGBA) at zlib level 1, against 16 ms for zlib itself. Figures are
large flat areas and horizontal lines, for which the "Up" filter (each byte minus the one
above it) does about as well: :func:`png_bytes` writes every row with it, vectorised, then
zlib at :data:`pfdem.plots.style.PNG_COMPRESS_LEVEL`: 17 ms and 147 kB for that map (Pillow:
141 kB). The image is the same, pixel for pixel (PNG is lossless whatever the filter), and
the file carries what matplotlib's has: the resolution (``pHYs``) and the ``Software`` text.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

SIGNATURE = b"\x89PNG\r\n\x1a\n"
UP = 2
"""The PNG filter type "Up": ``Filt(x) = Orig(x) - Orig(b)``, b the byte above (0 on the
first row), modulo 256."""
INCH_M = 0.0254


def _chunk(kind: bytes, data: bytes) -> bytes:
    """Length, type, data and CRC-32 of type + data (PNG chunk layout)."""
    crc = zlib.crc32(data, zlib.crc32(kind))
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def png_bytes(rgba: NDArray[np.uint8], dpi: float, text: Mapping[str, str], level: int) -> bytes:
    """The PNG file of the 8-bit RGBA image ``rgba`` (rows × columns × 4, top row first):
    ``dpi`` as the physical pixel size (pixels per metre, rounded as Pillow does), ``text``
    as Latin-1 ``tEXt`` chunks, every row filtered with "Up", zlib ``level``."""
    if rgba.ndim != 3 or rgba.shape[2] != 4 or rgba.dtype != np.uint8:
        raise ValueError(f"rgba: an 8-bit RGBA image expected, got {rgba.dtype} {rgba.shape}")
    height, width = rgba.shape[:2]
    rows = np.ascontiguousarray(rgba).reshape(height, 4 * width)
    filtered = np.empty((height, 4 * width + 1), dtype=np.uint8)
    filtered[:, 0] = UP
    filtered[0, 1:] = rows[0]
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # uint8: modulo 256
    per_metre = int(dpi / INCH_M + 0.5)
    # width, height, bit depth 8, colour type 6 (RGBA), compression, filter, no interlace
    header = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    chunks = [_chunk(b"IHDR", header)]
    chunks += [_chunk(b"tEXt", f"{k}\0{v}".encode("latin-1")) for k, v in text.items()]
    chunks.append(_chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)))
    chunks.append(_chunk(b"IDAT", zlib.compress(filtered.data, level)))  # its buffer, no copy
    chunks.append(_chunk(b"IEND", b""))
    return SIGNATURE + b"".join(chunks)
