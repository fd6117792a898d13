"""Ticks that cost less to draw: fixed where they do not move, only those in view, plain-text
powers of ten.

matplotlib makes a tick object (two lines, two labels) for every location a locator returns,
updates them all at each draw and draws those in view; a log axis labels its decades in
mathtext, whose parser costs 45 ms to build at its first label. These wrappers give the same
ticks for less (docs/performance.md, "Sixth pass").
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.ticker import FixedLocator, Formatter, Locator


def fixed_ticks(ax: Axes) -> None:
    """Fix ``ax``'s major ticks where its locators put them for its current limits, for axes
    whose limits no later change moves: each draw then skips the locators (a tenth of a
    redraw of the indentation fields map; the same ticks, so the same pixels)."""
    for axis in (ax.xaxis, ax.yaxis):
        low, high = axis.get_view_interval()
        axis.set_major_locator(FixedLocator(axis.get_major_locator().tick_values(low, high)))


class InView(Locator):
    """The ticks of ``locator`` that fall in (or next to) the axis' view interval: matplotlib
    draws no other, but it makes a tick object, with its lines and labels, for each location a
    locator returns. A log colour bar's minor locator returns 48 locations over six decades for
    a bar of two (the indentation fields map's κ_c): 1.3 ms of CPU each when first drawn, and
    updated at every draw. The ticks drawn are the same, so are the pixels (tested)."""

    MARGIN = 0.05
    """Kept beyond each end of the view interval, as a fraction of its length in the axis'
    scale (matplotlib itself draws a tick within a rounding tolerance of an end)."""

    def __init__(self, locator: Locator) -> None:
        self.locator = locator

    def set_axis(self, axis: Any) -> None:
        super().set_axis(axis)
        self.locator.set_axis(axis)

    def __call__(self) -> Any:
        assert self.axis is not None
        low, high = self.axis.get_view_interval()
        return self._in_view(self.locator(), low, high)

    def tick_values(self, vmin: float, vmax: float) -> Any:
        return self._in_view(self.locator.tick_values(vmin, vmax), vmin, vmax)

    def _in_view(self, locs: Any, low: float, high: float) -> Any:
        locs = np.asarray(locs)
        transform = getattr(self.axis, "get_transform", None)  # None: not on an Axis
        if transform is None or locs.size == 0:
            return locs
        forward = transform().transform
        with np.errstate(all="ignore"):  # a log scale's transform of locations <= 0
            t_low, t_high = sorted(np.ravel(forward(np.array([low, high], dtype=float))))
            margin = self.MARGIN * (t_high - t_low)
            t_locs = np.ravel(forward(locs.astype(float)))
        keep = (t_locs >= t_low - margin) & (t_locs <= t_high + margin)
        return locs[keep]


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
_POWER_OF_TEN = re.compile(r"^\$\\mathdefault\{10\^\{(-?\d+)\}\}\$$")


class PlainPowers(Formatter):
    """The labels of ``formatter`` with its mathtext powers of ten, ``$\\mathdefault{10^{-12}}$``
    (matplotlib's log-axis labels), written as plain text, "10⁻¹²": the figure process then
    never builds matplotlib's mathtext parser (45 ms of CPU at its first label). Other labels
    are the formatter's own."""

    def __init__(self, formatter: Formatter) -> None:
        self.formatter = formatter

    def set_axis(self, axis: Any) -> None:
        super().set_axis(axis)
        self.formatter.set_axis(axis)

    def set_locs(self, locs: Any) -> None:
        super().set_locs(locs)
        self.formatter.set_locs(locs)

    def __call__(self, x: float, pos: int | None = None) -> str:
        return plain_power(self.formatter(x, pos))


def plain_power(label: str) -> str:
    """``label`` as plain text where it is a mathtext power of ten (see :class:`PlainPowers`)."""
    match = _POWER_OF_TEN.match(label)
    return label if match is None else "10" + match.group(1).translate(_SUPERSCRIPT)
