"""The figures' PNGs are written at zlib level 1 (fast), with the very pixels the default
level gives: the level changes the file size, never the image."""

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
