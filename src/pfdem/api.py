"""Python API mirroring the CLI: ``pfdem.run(config)`` runs one scenario into a run folder."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pfdem.config import Config, load_config
from pfdem.driver.result import RunResult

__all__ = ["RunResult", "resume", "run"]


def run(
    config: str | Path | Mapping[str, Any] | Config,
    out: str | Path | None = None,
    overrides: Iterable[str] = (),
    *,
    command: str | None = None,
    progress: bool | None = None,
) -> RunResult:
    """Run a scenario and write its run folder.

    Parameters
    ----------
    config : TOML path, nested mapping or :class:`Config`
    out : run folder; default ``runs/<scenario>-<timestamp>``
    overrides : ``section.key=value`` strings applied before validation
    command : command line recorded in ``meta.json``
    progress : force the progress bar on/off (default: ``output.progress``)
    """
    from pfdem.driver.runner import run_scenario

    cfg = load_config(config, overrides)
    return run_scenario(cfg, out, command=command, progress=progress)


def resume(out: str | Path, *, progress: bool | None = None) -> RunResult:
    """Continue an interrupted run from its last checkpoint."""
    from pfdem.driver.runner import resume_run

    return resume_run(Path(out), progress=progress)
