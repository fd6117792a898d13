"""Shared matplotlib set-up: headless backend, readable publication style, atomic saving."""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from pfdem.io.atomic import atomic_path

STYLE = {
    "figure.dpi": 120,
    "savefig.dpi": 200,
    "font.size": 10,
    "axes.labelsize": 11,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "legend.frameon": False,
    "figure.constrained_layout.use": True,
}


_NOTE: contextvars.ContextVar[str | None] = contextvars.ContextVar("figure_note", default=None)


@contextlib.contextmanager
def figure_note(text: str | None) -> Iterator[None]:
    """Every figure saved inside the block carries ``text`` as a red banner on top (e.g. that
    it shows a partial run)."""
    token = _NOTE.set(text)
    try:
        yield
    finally:
        _NOTE.reset(token)


def new_figure(
    ncols: int = 1, nrows: int = 1, width: float = 5.0, height: float = 3.6
) -> tuple[Figure, Any]:
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(
            nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False
        )
    return fig, axes


def save(fig: Figure, path: Path) -> Path:
    note = _NOTE.get()
    if note:
        title = fig.get_suptitle()
        fig.suptitle(f"{note}\n{title}" if title else note, color="tab:red", fontsize=9)
    with plt.rc_context(STYLE), atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."))
    plt.close(fig)
    return path
