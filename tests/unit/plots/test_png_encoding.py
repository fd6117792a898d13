"""The figures' PNGs are written at zlib level 1 (fast) with one row filter
(:mod:`pfdem.plots.png`), with the very pixels matplotlib's own file at the default level
gives: level and filter change the file size, never the image."""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from PIL import Image
from test_indentation_figures import _record  # the synthetic record of its tests

import pfdem.plots.indentation as figures
from pfdem.plots import style
from pfdem.plots.png import png_bytes


def _zlib_level_flag(png: bytes) -> int:
    """FLEVEL of the image data's zlib header (0: level 1, 1: 2-5, 2: 6, 3: 7-9)."""
    at = 8  # after the signature
    while at < len(png):
        (length,) = struct.unpack(">I", png[at : at + 4])
        kind = png[at + 4 : at + 8]
        if kind == b"IDAT":
            return png[at + 9] >> 6
        at += 12 + length
    raise AssertionError("no IDAT chunk")


@pytest.mark.parametrize("draw", [figures._displacement, figures._saturation, figures._fields])
def test_figures_are_fast_zlib_with_the_default_levels_pixels(monkeypatch, tmp_path, draw):
    kept = []
    real_save = style.save

    def save_and_keep(fig, path: Path) -> Path:  # type: ignore[no-untyped-def]
        kept.append(fig)
        return real_save(fig, path)

    monkeypatch.setattr(figures, "save", save_and_keep)
    written = draw(_record(), tmp_path)
    png = written.read_bytes()
    assert _zlib_level_flag(png) == 0  # zlib level 1
    default = io.BytesIO()
    with matplotlib.rc_context(style.STYLE):
        kept[0].savefig(default, format="png")  # Pillow's default level, 6
    assert _zlib_level_flag(default.getvalue()) == 2
    fast = np.asarray(Image.open(io.BytesIO(png)))
    assert fast.shape[0] > 100
    assert np.array_equal(fast, np.asarray(Image.open(default)))
    assert zlib.crc32(png) != zlib.crc32(default.getvalue())  # other bytes, same image


def test_png_bytes_round_trips_any_rgba_image_with_its_resolution_and_text():
    rng = np.random.default_rng(7)
    image = rng.integers(0, 256, size=(37, 53, 4), dtype=np.uint8)  # every byte value
    image[5:20] = (255, 255, 255, 255)  # and a flat band, as figures have
    png = png_bytes(image, 200.0, {"Software": "pfdem test"}, 1)
    decoded = Image.open(io.BytesIO(png))
    assert decoded.mode == "RGBA" and np.array_equal(np.asarray(decoded), image)
    assert decoded.info["Software"] == "pfdem test"
    assert decoded.info["dpi"] == pytest.approx((200.0, 200.0), abs=1e-3)
    assert _zlib_level_flag(png) == 0
    with pytest.raises(ValueError, match="8-bit RGBA image expected"):
        png_bytes(image[..., :3], 200.0, {}, 1)
