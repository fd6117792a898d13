"""Atomic file writes: write beside the target, fsync, then rename over it.

A crash at any point leaves either the old file or the new one, never a truncated file. The
temporary file is a hidden ``.<name>.<token>.tmp`` beside the target (:data:`TMP_MARK`); one
left by a killed process is removed by :func:`remove_orphan_tmp_files` at the next start.
Files are created with the umask's default permissions (as ``open`` would), not 0600.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _new_tmp_file(target)
    try:
        yield tmp
        with tmp.open("rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


TMP_MARK = ".tmp"
"""Every temporary file is hidden and carries this mark in its name."""


def _new_tmp_file(target: Path) -> Path:
    """Create an empty, uniquely named temporary file beside ``target`` (mode 0666 & ~umask)."""
    while True:
        tmp = target.with_name(f".{target.name}.{secrets.token_hex(4)}{TMP_MARK}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp


def remove_orphan_tmp_files(folder: str | Path) -> list[Path]:
    """Remove temporary files a killed writer left in ``folder`` (not recursive); return them.

    Only call this while no other process writes the folder (e.g. holding its run lock).
    """
    removed = []
    for path in Path(folder).glob(f".*{TMP_MARK}*"):
        if path.is_file():
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def write_text(target: str | Path, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(target: str | Path, data: Any) -> None:
    write_text(target, json.dumps(data, indent=2, sort_keys=True, default=json_default) + "\n")


def write_with(target: str | Path, writer: Callable[[IO[str]], None]) -> None:
    """Write text through ``writer(fh)`` atomically."""
    with atomic_path(target) as tmp, tmp.open("w", encoding="utf-8", newline="") as fh:
        writer(fh)


def json_default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
