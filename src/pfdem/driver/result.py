"""What a finished run hands back to its caller (the API, the CLI, campaigns)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class RunResult:
    """Where a run wrote its folder and its scalar results (SI, as in ``summary.json``)."""

    out_dir: Path
    summary: dict[str, Any]
