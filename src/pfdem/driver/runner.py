"""Build a scenario from a config, run it through :class:`Simulation`, finish the run folder.

A run holds its folder's lock (:class:`~pfdem.io.lock.RunFolderLock`) from the first check
to the last write. A fresh run refuses a folder that holds another run unless ``force``;
even then the old files are removed only once the new scenario has been built (config
validated, arrays allocated). A resume checks config.toml against the checkpoint
(:mod:`pfdem.driver.resume_checks`).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import datetime as _dt
import gc
import logging
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pfdem.config import Config, ConfigError, load_config
from pfdem.driver.figure_step import FigureStep, send_preview
from pfdem.driver.preflight import check_config, check_steps
from pfdem.driver.result import RunResult
from pfdem.driver.resume_checks import (
    apply_resume_overrides,
    check_against_checkpoint,
    run_config_record,
)
from pfdem.driver.simulation import Simulation
from pfdem.io.lock import RunFolderError, RunFolderLock
from pfdem.io.run_folder import (
    CONFIG_FILE,
    SUMMARY_FILE,
    RunFolder,
    base_meta,
    git_hash,
    now_iso,
)
from pfdem.scenarios import scenario_class
from pfdem.scenarios.base import Scenario
from pfdem.thread_policy import allowed_cores

if TYPE_CHECKING:
    from pfdem.plots.figure_process import FigureProcess

log = logging.getLogger(__name__)


class RunFolderOccupiedError(RunFolderError):
    """The folder holds another run and replacing it was not asked for."""


def default_out_dir(config: Config) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{config.run.scenario}-{stamp}"


def build_scenario(config: Config) -> Scenario:
    """The scenario of ``config``, its arrays allocated and its solver factorised.

    A config that passed validation but cannot be set up numerically (extreme magnitudes that
    make the internal diffusivity overflow or the solute matrix singular) is a
    :class:`ConfigError` (bad input), not a crash.
    """
    try:
        return scenario_class(config.run.scenario)(config)
    except (ValueError, ArithmeticError, RuntimeError) as exc:
        if isinstance(exc, ConfigError):
            raise
        name = config.scenario.section_name
        raise ConfigError(
            f"{name}: the configuration cannot be set up numerically ({type(exc).__name__}: "
            f"{exc}); check the magnitudes of {name}.cell_size_m, phase_field.mobility_per_s "
            "and the diffusivities: in internal units κ_c/(L Δx²) must stay finite and "
            "moderate (the values in config.toml are SI)"
        ) from exc


CHECKPOINT_MIN_WALL_S = 1.0
"""With the default checkpoint schedule (``output.checkpoint_interval_s`` unset: every
end_time/20), a checkpoint due less than this after the last one [s of wall time] is skipped:
a checkpoint saves work that would take long to redo, and the main job's 21 in 0.4 s of
stepping cost ~30 ms of the state's copies and its writer's time, and its files waited for
them at the end (docs/performance.md, "Sixth pass"). The first and last are always written; a
run longer than 20 s keeps its every one. A chosen ``checkpoint_interval_s`` is kept exactly."""


def _simulation(
    config: Config, scenario: Scenario, folder: RunFolder, progress: bool | None
) -> Simulation:
    out, end = config.output, config.run.end_time_s
    to_internal = scenario.scaling.time_to_internal
    return Simulation(
        scenario,
        folder,
        end_time=to_internal(end),
        max_steps=config.run.max_steps,
        series_interval=to_internal(out.series_interval_s or end / 200),
        snapshot_interval=to_internal(out.snapshot_interval_s or end / 10),
        checkpoint_interval=to_internal(out.checkpoint_interval_s or end / 20),
        vtk=out.vtk,
        progress=config.output.progress if progress is None else progress,
        run_config=run_config_record(config),
        # the default schedule is thinned where the run is fast; a chosen one is kept
        checkpoint_min_wall_s=CHECKPOINT_MIN_WALL_S if out.checkpoint_interval_s is None else 0,
    )


def _figure_process(config: Config, figures_in_child: bool) -> FigureProcess | None:
    """The child that will draw the figures, started now (or taken from ``pfdem run``'s
    :func:`~pfdem.plots.figure_process.start_early`) so that its imports overlap the run
    (:mod:`pfdem.plots.figure_process`); None to draw them in this process: when asked so,
    or when this process may run on one core only (:func:`~pfdem.thread_policy.allowed_cores`:
    there the child would only add its own start-up; on a busy machine with two cores or more
    it still gets its share and the figures come sooner).
    """
    from pfdem.plots.figure_process import FigureProcess, take_early

    early = take_early()
    if not (figures_in_child and config.output.figures) or allowed_cores() < 2:
        if early is not None:
            early.close()
        return None
    try:
        if early is not None:
            early.prepare(config.run.scenario)
            return early
        return FigureProcess(config.run.scenario)
    except OSError as exc:  # no interpreter to start: the run draws them itself
        log.warning("figures drawn in the run's process: no figure process (%s)", exc)
        return None


def _summary(scenario: Scenario, sim: Simulation) -> dict[str, Any]:
    """The results of a run that reached its end (what ``summary.json`` gets)."""
    summary: dict[str, Any] = {
        "status": "completed" if sim.stop_reason != "max_steps reached" else "max_steps_reached",
        "stop_reason": sim.stop_reason,
        "end_time_s": scenario.time_s,
        "steps": scenario.model.steps,
        "wall_time_s": sim.wall_time_s,
        "mass_balance_relative_error": sim.mass_balance_error(),
    }
    summary.update(scenario.summary(sim.rows))
    return summary


def _record_failure(
    scenario: Scenario, sim: Simulation, folder: RunFolder, exc: BaseException
) -> None:
    """meta.json and summary.json say how and where the run stopped."""
    interrupted = isinstance(exc, KeyboardInterrupt)
    status = "interrupted" if interrupted else "failed"
    cause = f"{type(exc).__name__}: {exc}"
    folder.update_meta(status=status, error=cause, finished=now_iso())
    if interrupted:
        return  # resumable as it is; a summary would claim a result
    folder.write_summary(
        {
            "status": status,
            "error": cause,
            "failed_at_time_s": scenario.time_s,
            "steps": scenario.model.steps,
            "last_checkpoint_time_s": sim.last_checkpoint_time_s,
            "series_rows": len(sim.rows),
        }
    )


@contextlib.contextmanager
def _existing_objects_frozen() -> Iterator[None]:
    """Inside the block the cyclic garbage collector skips the objects that existed when it
    began (``gc.freeze``): the modules, the config, the scenario. Its full passes over them
    found nothing to free and cost ~0.1 s of the main job's stepping and figures. Unfrozen
    at the end (garbage from before the block is collectable again: a campaign worker
    running many cases keeps no leak), unless objects were frozen already (``pfdem run``
    freezes its imports, and a caller's freeze is not undone)."""
    frozen_before = gc.get_freeze_count() > 0
    gc.freeze()
    try:
        yield
    finally:
        if not frozen_before:
            gc.unfreeze()


def _run(
    config: Config,
    scenario: Scenario,
    sim: Simulation,
    folder: RunFolder,
    fresh: bool,
    figures: FigureProcess | None,
) -> RunResult:
    """Step (a fresh run's figures prepared meanwhile from its initial state, in the figure
    process), then start the figures while the last files are written
    (:mod:`pfdem.driver.figure_step`); ``summary.json`` once every file is on disk."""
    with _existing_objects_frozen():
        try:
            if figures is not None and fresh and config.output.figures:
                send_preview(figures, scenario)  # the figures are built while the run steps
            sim.run(fresh=fresh, wait_for_files=False)
            try:
                summary = _summary(scenario, sim)
                drawing = FigureStep(folder, figures) if config.output.figures else None
                if drawing is not None:
                    drawing.start(sim.run_record(summary))
            except BaseException:
                sim.abandon_files()
                raise
            t0 = time.perf_counter()
            sim.wait_for_files()
            files_wait = time.perf_counter() - t0
        except BaseException as exc:
            try:
                _record_failure(scenario, sim, folder, exc)
            except OSError:
                log.exception("could not record the failure in %s", folder.path)
            raise
        folder.write_summary(summary)
        folder.update_meta(status=summary["status"], finished=now_iso(), files_wait_s=files_wait)
        if drawing is not None:
            drawing.finish()
    return RunResult(folder.path, summary)


def _start_fresh(
    config: Config,
    folder: RunFolder,
    scenario: Scenario,
    meta: dict[str, Any],
    progress: bool | None,
    figures: FigureProcess | None,
) -> RunResult:
    folder.remove_run()
    folder.create()
    folder.write_config(config.to_toml())
    folder.write_meta(meta)
    sim = _simulation(config, scenario, folder, progress)
    return _run(config, scenario, sim, folder, fresh=True, figures=figures)


def run_scenario(
    config: Config,
    out: str | Path | None = None,
    *,
    force: bool = False,
    command: str | None = None,
    progress: bool | None = None,
    figures_in_child: bool = False,
) -> RunResult:
    """Run ``config`` into the folder ``out``.

    A folder holding another run is refused (:class:`RunFolderOccupiedError`) unless
    ``force``; with ``force`` its run files are replaced once the new scenario is built.
    Files in it that are not part of a run are left alone. ``figures_in_child``: where this
    process may run on two cores, draw the figures in a child interpreter started before the
    scenario is built (:mod:`pfdem.plots.figure_process`; what ``pfdem run`` does), so that
    its imports overlap the run; the figures are the same.
    """
    path = Path(out) if out is not None else default_out_dir(config)
    created = not path.exists()
    folder = RunFolder(path)
    lock = RunFolderLock(path)
    lock.acquire()
    figures: FigureProcess | None = None
    try:
        try:
            existing = folder.run_entries()
            if existing and not force:
                raise RunFolderOccupiedError(
                    f"{path} holds another run ({', '.join(existing)}); choose another --out, "
                    "or pass --force (force=True) to replace it: the old files are removed "
                    "only once the new run has been set up"
                )
            folder.remove_orphan_tmp_files()
            warnings = check_config(config)
            figures = _figure_process(config, figures_in_child)
            git = _in_background(git_hash)  # two git commands (~50 ms) beside the build
            t0 = time.perf_counter()
            scenario = build_scenario(config)
            log.info("built %s in %.2f s", config.run.scenario, time.perf_counter() - t0)
            check_steps(config, scenario)
        except BaseException:
            if created:
                lock.release()
                _remove_empty(path)
            raise
        meta = base_meta(command, config.run.seed, config.run.scenario, git.result())
        meta["config_digest"] = config.digest()
        if warnings:
            meta["warnings"] = warnings
        return _start_fresh(config, folder, scenario, meta, progress, figures)
    finally:
        if figures is not None:
            figures.close()
        lock.release()


def _in_background(fn: Callable[[], str]) -> cf.Future[str]:
    """``fn()`` in a thread of its own (the thread ends with it)."""
    pool = cf.ThreadPoolExecutor(1, thread_name_prefix="pfdem-meta")
    try:
        return pool.submit(fn)
    finally:
        pool.shutdown(wait=False)


def _remove_empty(path: Path) -> None:
    """Remove the folders a refused run created (only the empty ones)."""
    for folder in (path, *path.parents):
        try:
            folder.rmdir()
        except OSError:
            return


def resume_run(
    out: str | Path,
    overrides: Iterable[str] | Mapping[str, Any] = (),
    *,
    progress: bool | None = None,
    figures_in_child: bool = False,
) -> RunResult:
    """Continue the run in ``out`` from its last checkpoint (same result as uninterrupted).

    config.toml must match the checkpoint's configuration except in resume-safe keys;
    ``overrides`` may change resume-safe keys only; meta.json records every change. A run
    killed before its first checkpoint restarts from config.toml. ``figures_in_child`` as
    in :func:`run_scenario`.
    """
    path = Path(out)
    if not path.is_dir():
        raise RunFolderError(f"{path} does not exist or is not a folder: nothing to resume")
    folder = RunFolder(path)
    with RunFolderLock(path), contextlib.ExitStack() as stack:
        if not (path / CONFIG_FILE).is_file():
            raise RunFolderError(f"{path} has no {CONFIG_FILE}: not a run folder to resume")
        folder.remove_orphan_tmp_files()
        stored = load_config(path / CONFIG_FILE)
        if not folder.has_checkpoint():
            config, changes = apply_resume_overrides(stored, overrides)
            log.warning("%s has no checkpoint yet: restarting it from %s", path, CONFIG_FILE)
            check_config(config)
            figures = _figure_process(config, figures_in_child)
            if figures is not None:
                stack.enter_context(figures)
            scenario = build_scenario(config)
            check_steps(config, scenario)
            meta = _previous_meta(folder)
            meta.update(status="running", restarted=now_iso(), config_digest=config.digest())
            meta.pop("finished", None)
            meta.pop("error", None)
            _log_changes(meta, changes, 0.0, "--resume --set")
            return _start_fresh(config, folder, scenario, meta, progress, figures)
        try:
            state = folder.read_checkpoint()
        except (OSError, ValueError, KeyError) as exc:
            raise RunFolderError(
                f"{path}/checkpoint.npz cannot be read ({type(exc).__name__}: {exc}); remove "
                f"it to restart the run from {CONFIG_FILE}"
            ) from None
        finished = folder.is_finished()
        record = state.get("run_config")
        if record is None:
            log.warning("the checkpoint in %s predates config records: unchecked", path)
        edited = check_against_checkpoint(stored, record)
        config, changes = apply_resume_overrides(stored, overrides)
        check_config(config)
        figures = _figure_process(config, figures_in_child)
        if figures is not None:
            stack.enter_context(figures)
        scenario = build_scenario(config)
        sim = _simulation(config, scenario, folder, progress)
        sim.load_state_dict(state)
        if config.run.end_time_s < scenario.time_s:
            raise RunFolderError(
                f"run.end_time_s = {config.run.end_time_s!r} is before the checkpoint's time "
                f"{scenario.time_s:.6g} s: the end time may only be moved later"
            )
        extended = {"run.end_time_s", "run.max_steps"} & (set(changes) | set(edited))
        if finished and not extended:
            raise RunFolderError(
                f"{path} holds a finished run (t = {scenario.time_s:.6g} s); to continue it "
                "give a later end: --resume DIR --set run.end_time_s=LATER (or a larger "
                "run.max_steps)"
            )
        check_steps(config, scenario, done_steps=scenario.model.steps)
        meta = _previous_meta(folder)
        _log_changes(meta, edited, scenario.time_s, f"{CONFIG_FILE} edited")
        _log_changes(meta, changes, scenario.time_s, "--resume --set")
        if changes:
            folder.write_config(config.to_toml())
        (path / SUMMARY_FILE).unlink(missing_ok=True)
        meta.update(status="running", resumed=now_iso(), config_digest=config.digest())
        meta.pop("finished", None)
        meta.pop("error", None)
        folder.write_meta(meta)
        log.info("resuming %s at t = %.6g s", path, scenario.time_s)
        return _run(config, scenario, sim, folder, fresh=False, figures=figures)


def _previous_meta(folder: RunFolder) -> dict[str, Any]:
    try:
        return folder.read_meta()
    except (OSError, ValueError):
        return {}


def _log_changes(
    meta: dict[str, Any], changes: Mapping[str, Any], time_s: float, source: str
) -> None:
    if changes:
        meta.setdefault("resume_changes", []).append(
            {"at": now_iso(), "at_time_s": time_s, "source": source, "changes": dict(changes)}
        )
