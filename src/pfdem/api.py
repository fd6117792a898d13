"""Python API mirroring the CLI: ``pfdem.run(config)`` runs one scenario into a run folder.

Overrides are given either as ``section.key=value`` strings, as on the command line
(``["run.end_time_s=86400", "indentation.pressure_pa=2e8"]``, values parsed as TOML), or as a
mapping of ``section.key`` to the value itself (``{"run.end_time_s": 86400}``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pfdem.config import Config, load_config
from pfdem.driver.result import RunResult

__all__ = ["RunResult", "resume", "run"]

Overrides = Iterable[str] | Mapping[str, Any]


def run(
    config: str | Path | Mapping[str, Any] | Config,
    out: str | Path | None = None,
    overrides: Overrides = (),
    *,
    force: bool = False,
    command: str | None = None,
    progress: bool | None = None,
    figures_in_child: bool = False,
) -> RunResult:
    """Run a scenario and write its run folder.

    Parameters
    ----------
    config : TOML path, nested mapping or :class:`Config`
    out : run folder; default ``runs/<scenario>-<timestamp>``
    overrides : ``["section.key=value", ...]`` or ``{"section.key": value, ...}``, applied
        before validation
    force : replace a run already in ``out`` (its files are removed only once the new run
        is set up); without it an occupied folder raises :class:`~pfdem.io.lock.RunFolderError`
    command : command line recorded in ``meta.json``
    progress : force the progress bar on/off (default: ``output.progress``)
    figures_in_child : where a second core is free, draw the figures in a child
        interpreter started with the run, so that its matplotlib import overlaps the
        stepping (what ``pfdem run`` does; the figures are the same,
        :mod:`pfdem.plots.figure_process`)

    Examples
    --------
    >>> pfdem.run("examples/planar_front.toml", "runs/pf", {"run.end_time_s": 86400})
    ... # doctest: +SKIP
    """
    from pfdem.driver.runner import run_scenario

    cfg = load_config(config, overrides)
    return run_scenario(
        cfg,
        out,
        force=force,
        command=command,
        progress=progress,
        figures_in_child=figures_in_child,
    )


def resume(
    out: str | Path,
    overrides: Overrides = (),
    *,
    progress: bool | None = None,
    figures_in_child: bool = False,
) -> RunResult:
    """Continue an interrupted run from its last checkpoint.

    ``overrides`` may change only keys declared safe mid-run (the end time, output
    intervals; see docs/config.md); each change is recorded in ``meta.json``.
    ``figures_in_child`` as in :func:`run`.
    """
    from pfdem.driver.runner import resume_run

    return resume_run(Path(out), overrides, progress=progress, figures_in_child=figures_in_child)
