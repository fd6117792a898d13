"""Build a scenario from a config, run it through :class:`Simulation`, finish the run folder."""

from __future__ import annotations

import datetime as _dt
import logging
import time
from pathlib import Path
from typing import Any

from pfdem.config import Config, load_config
from pfdem.driver.result import RunResult
from pfdem.driver.simulation import Simulation
from pfdem.io.run_folder import CONFIG_FILE, RunFolder, base_meta, now_iso
from pfdem.scenarios import scenario_class
from pfdem.scenarios.base import Scenario

log = logging.getLogger(__name__)


def default_out_dir(config: Config) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{config.run.scenario}-{stamp}"


def build_scenario(config: Config) -> Scenario:
    return scenario_class(config.run.scenario)(config)


def _simulation(
    config: Config, scenario: Scenario, folder: RunFolder, progress: bool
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
        progress=progress,
    )


def _finish(config: Config, scenario: Scenario, sim: Simulation, folder: RunFolder) -> RunResult:
    summary: dict[str, Any] = {
        "status": "completed" if sim.stop_reason != "max_steps reached" else "max_steps_reached",
        "stop_reason": sim.stop_reason,
        "end_time_s": scenario.time_s,
        "steps": scenario.model.steps,
        "wall_time_s": sim.wall_time_s,
        "mass_balance_relative_error": sim.mass_balance_error(),
    }
    summary.update(scenario.summary(sim.rows))
    folder.write_summary(summary)
    folder.update_meta(status=summary["status"], finished=now_iso())
    if config.output.figures:
        from pfdem.plots.run_figures import redraw_run

        redraw_run(folder.path)
    return RunResult(folder.path, summary)


def _run(
    config: Config, scenario: Scenario, sim: Simulation, folder: RunFolder, fresh: bool
) -> RunResult:
    try:
        sim.run(fresh=fresh)
        return _finish(config, scenario, sim, folder)
    except BaseException as exc:
        folder.update_meta(
            status="failed", error=f"{type(exc).__name__}: {exc}", finished=now_iso()
        )
        raise


def run_scenario(
    config: Config,
    out: str | Path | None = None,
    *,
    command: str | None = None,
    progress: bool | None = None,
) -> RunResult:
    """Run ``config`` into the folder ``out`` (created; existing files are overwritten)."""
    folder = RunFolder(out if out is not None else default_out_dir(config))
    folder.create()
    folder.write_config(config.to_toml())
    folder.write_meta(base_meta(command, config.run.seed, config.run.scenario))
    t0 = time.perf_counter()
    scenario = build_scenario(config)
    log.info("built %s in %.2f s", config.run.scenario, time.perf_counter() - t0)
    show = config.output.progress if progress is None else progress
    sim = _simulation(config, scenario, folder, show)
    return _run(config, scenario, sim, folder, fresh=True)


def resume_run(out: Path, *, progress: bool | None = None) -> RunResult:
    """Continue the run in ``out`` from its last checkpoint (same result as uninterrupted)."""
    folder = RunFolder(out)
    if not (out / CONFIG_FILE).exists() or not folder.has_checkpoint():
        raise FileNotFoundError(f"{out} has no {CONFIG_FILE} and checkpoint to resume from")
    config = load_config(out / CONFIG_FILE)
    scenario = build_scenario(config)
    show = config.output.progress if progress is None else progress
    sim = _simulation(config, scenario, folder, show)
    sim.load_state_dict(folder.read_checkpoint())
    folder.update_meta(status="running", resumed=now_iso())
    log.info("resuming %s at t = %.6g s", out, scenario.time_s)
    return _run(config, scenario, sim, folder, fresh=False)
