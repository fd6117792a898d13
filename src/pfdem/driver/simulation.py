"""The one driver of every scenario: clock, stop criteria, scheduled outputs and checkpoints.

``Simulation(scenario, folder, ...)`` owns the loop. Each step it asks the model for a step
(shortened only to land on the end time), runs the scenario's hooks, checks the state is
finite and bounded (the NaN/blow-up check), then fires the schedules: series rows, netCDF
snapshots (with the VTK series of the fields and the scenario's own,
:meth:`Scenario.extra_vtk_writer`) and checkpoints, each on a :class:`TimeSchedule` in
simulated time. Outputs are taken at the first step at or after each scheduled time, which
keeps the step (and so the implicit solver's factorisation) unchanged.

A checkpoint holds the scenario's state and the driver's (time, steps, schedules, series rows
so far, initial mass), so a resumed run takes exactly the steps the uninterrupted one would.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.driver.progress import Progress
from pfdem.io.background import BackgroundWrites
from pfdem.io.run_data import RunRecord, Snapshot, record_from_memory, snapshot_in_memory
from pfdem.io.run_folder import FieldSpec, RunFolder, series_columns
from pfdem.scenarios.base import Scenario

log = logging.getLogger(__name__)

ETA_BOUNDS = (-0.5, 1.5)
"""η outside this range means the explicit step has blown up."""


def _copied(value: Any) -> Any:
    """A copy of a checkpoint state: containers and arrays copied, scalars shared."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, dict):
        return {k: _copied(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_copied(v) for v in value)
    return value


SERIES_KEY = "driver.series"
"""Checkpoint entry of the series rows recorded so far: a float table, one row per series
row, its columns named in ``driver["series_columns"]``."""


def series_table(rows: list[dict[str, float]]) -> tuple[list[str], NDArray[np.float64]]:
    """The column names (:func:`~pfdem.io.run_folder.series_columns`, as series.csv has
    them) and the rows as a float table, NaN where a row lacks a column, which series.csv
    writes as it writes a missing entry."""
    columns = series_columns(rows)
    table = np.array(
        [[float(row.get(k, math.nan)) for k in columns] for row in rows], dtype=float
    ).reshape(len(rows), len(columns))
    return columns, table


class SimulationDivergedError(RuntimeError):
    """The state became non-finite or unbounded; the last good checkpoint is kept."""


@dataclass
class TimeSchedule:
    """Fires at ``interval``, ``2 interval`` ... (internal time), at the first step past each."""

    interval: float
    next_time: float

    @property
    def due_from(self) -> float:
        """The earliest time at which :meth:`due` is true (``next_time`` less round-off)."""
        return self.next_time * (1.0 - 1e-12)

    def due(self, t: float) -> bool:
        return t >= self.due_from

    def advance(self, t: float) -> None:
        while self.next_time <= t * (1.0 + 1e-12):
            self.next_time += self.interval


class Simulation:
    """Run a scenario to its end time, writing the run folder as it goes."""

    def __init__(
        self,
        scenario: Scenario,
        folder: RunFolder,
        end_time: float,
        max_steps: int,
        series_interval: float,
        snapshot_interval: float,
        checkpoint_interval: float,
        vtk: bool = True,
        progress: bool = True,
        run_config: dict[str, Any] | None = None,
        checkpoint_min_wall_s: float = 0.0,
    ) -> None:
        self.scenario = scenario
        self.folder = folder
        self.end_time = end_time
        self.max_steps = max_steps
        self.series = TimeSchedule(series_interval, series_interval)
        self.snapshots = TimeSchedule(snapshot_interval, snapshot_interval)
        self.checkpoints = TimeSchedule(checkpoint_interval, checkpoint_interval)
        self.checkpoint_min_wall_s = checkpoint_min_wall_s
        """A scheduled checkpoint less than this after the last one written [s of wall
        time] is skipped (its schedule moves on); the first and the last of a run, and those
        before a stop, are always written. 0: every scheduled one."""
        self._last_checkpoint_wall = -math.inf
        self.vtk = vtk
        self.progress = progress
        self.rows: list[dict[str, float]] = []
        self.snapshot_index = 0
        self.first_snapshot: Snapshot | None = None
        self.last_snapshot: Snapshot | None = None
        self.frames: list[Snapshot] | None = None
        """The scenario's ``figure_frame`` of every snapshot since the first (None when this
        process did not write the first one: a resumed run)."""
        self.initial_mass = scenario.mass()
        self.wall_time_before = 0.0
        self.stop_reason = ""
        self.run_config = run_config
        """Stored in each checkpoint (``run_config``) so that a resume can check config.toml."""
        self.last_checkpoint_time_s: float | None = None
        self.last_snapshot_time_s: float | None = None
        self._t_start = time.perf_counter()
        self._writes = BackgroundWrites()
        """Snapshot, series and checkpoint files are written by one background thread
        (copies of the state, in order); :meth:`run` waits for them before it returns."""

    # -- outputs ----------------------------------------------------------------------------
    def mass_balance_error(self) -> float:
        """|M - M0 + removed| / |M0| of ∫(c + β Σ η)."""
        m = self.scenario.mass() + self.scenario.mass_sources()
        return abs(m - self.initial_mass) / max(abs(self.initial_mass), 1e-300)

    def record_row(self) -> None:
        row = self.scenario.measure()
        row["mass_balance_error"] = self.mass_balance_error()
        self.rows.append(row)

    def write_snapshot(self) -> None:
        coords, fields = self.scenario.snapshot()
        attrs = self.scenario.snapshot_attrs()
        index, time_s = self.snapshot_index, self.scenario.time_s
        # A copy: kept for the figures at the end (drawn from memory, not re-read from
        # fields/) and written from, in the background, while the model steps on; the
        # scenario's extra VTK writer is bound to the state now for the same reason.
        self.last_snapshot = snapshot_in_memory(index, time_s, coords, fields, attrs)
        copied = {
            name: FieldSpec(self.last_snapshot.fields[name], spec.dims, spec.units, spec.long_name)
            for name, spec in fields.items()
        }
        self._writes.submit(
            self.folder.write_snapshot,
            index,
            time_s,
            self.last_snapshot.coords,
            copied,
            _copied(dict(attrs)),
            self.vtk,
            self.scenario.extra_vtk_writer() if self.vtk else None,
        )
        if index == 0:
            self.first_snapshot = self.last_snapshot
            self.frames = []
        frame = self.scenario.figure_frame(self.last_snapshot)
        if frame is not None and self.frames is not None:
            self.frames.append(frame)
        self.snapshot_index += 1
        self.last_snapshot_time_s = self.scenario.time_s

    def run_record(self, summary: Mapping[str, Any]) -> RunRecord | None:
        """What the figures need, from memory; None when this process did not write the
        run's first snapshot (a resumed run: its figures are drawn from the folder)."""
        if self.first_snapshot is None or self.last_snapshot is None or self.frames is None:
            return None
        first, last = self.first_snapshot, self.last_snapshot
        name = self.scenario.name
        return record_from_memory(name, summary, self.rows, first, last, tuple(self.frames))

    def state_dict(self) -> dict[str, Any]:
        """The scenario's state and the driver's; the series rows as one float table
        (``driver.series``, columns in ``driver["series_columns"]``): a checkpoint stores it
        as an array, not as JSON (≈ 0.85 ms per checkpoint at 100 rows, in the writer)."""
        state = self.scenario.state_dict()
        columns, table = series_table(self.rows)
        state[SERIES_KEY] = table
        state["driver"] = {
            "series_columns": columns,
            "snapshot_index": self.snapshot_index,
            "series_next": self.series.next_time,
            "snapshots_next": self.snapshots.next_time,
            "checkpoints_next": self.checkpoints.next_time,
            "initial_mass": self.initial_mass,
            "last_snapshot_time_s": self.last_snapshot_time_s,
            "wall_time_s": self.wall_time_before + (time.perf_counter() - self._t_start),
        }
        if self.run_config is not None:
            state["run_config"] = self.run_config
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        driver = state.pop("driver")
        table = state.pop(SERIES_KEY, None)
        state.pop("run_config", None)
        self.scenario.load_state_dict(state)
        if "rows" in driver:  # a checkpoint of an earlier version: the rows as JSON
            self.rows = [dict(r) for r in driver["rows"]]
        else:
            columns = list(driver["series_columns"])
            values = np.asarray(table, dtype=float).reshape(-1, len(columns))
            self.rows = [dict(zip(columns, map(float, row), strict=True)) for row in values]
        self.snapshot_index = int(driver["snapshot_index"])
        self.series.next_time = float(driver["series_next"])
        self.snapshots.next_time = float(driver["snapshots_next"])
        self.checkpoints.next_time = float(driver["checkpoints_next"])
        self.initial_mass = float(driver["initial_mass"])
        self.wall_time_before = float(driver["wall_time_s"])
        self.last_checkpoint_time_s = self.scenario.time_s
        self.last_snapshot_time_s = driver.get("last_snapshot_time_s")

    def write_checkpoint(self) -> None:
        """Queue the checkpoint and series.csv (copies: the state moves on)."""
        state = self.state_dict()
        table = state.pop(SERIES_KEY)
        state = _copied(state)
        state[SERIES_KEY] = table  # built for this checkpoint: no other holder
        # each replaces its whole file: one still queued when the next comes is dropped
        self._writes.submit(self.folder.write_checkpoint, state, key="checkpoint")
        self._writes.submit(self.folder.write_series, list(self.rows), key="series")
        self.last_checkpoint_time_s = self.scenario.time_s
        self._last_checkpoint_wall = time.perf_counter()

    # -- checks -----------------------------------------------------------------------------
    def check_state(self) -> float | None:
        """Raise :class:`SimulationDivergedError` with advice that fits the cause; return the
        state's max |e_d| where the check had it at hand (for the next step's size), else
        None.

        One compiled pass over η, a_s and c in the usual case
        (:meth:`~pfdem.phasefield.model.PhaseFieldModel.state_check`, with the tilt's
        maximum in the same call; 2-3 µs against 17-30 µs for four NumPy reductions on
        Table 2's grid); otherwise one reduction per array: a sum is finite only if every
        entry is (an overflowing sum of finite entries is re-checked entry by entry), and
        min/max of η propagate NaN and ±inf.
        """
        model = self.scenario.model
        if not model.eta.size:
            self._diagnose_state()
            return None
        sound, tilt = model.state_check(ETA_BOUNDS[0], ETA_BOUNDS[1])
        if sound:
            return tilt
        if sound is None:
            lo, hi = float(model.eta.min()), float(model.eta.max())
            if (
                math.isfinite(float(np.sum(model.solid_activity)))
                and math.isfinite(float(np.sum(model.c)))
                and ETA_BOUNDS[0] <= lo
                and hi <= ETA_BOUNDS[1]
            ):
                return None
        self._diagnose_state()
        return None

    def _diagnose_state(self) -> None:
        model = self.scenario.model
        where = (
            f"at t = {self.scenario.time_s:.6g} s (step {model.steps}); the last good "
            f"checkpoint is kept in {self.folder.path}"
            if model.steps
            else "in the initial state, before the first step"
        )
        a_s = model.solid_activity
        if not np.isfinite(a_s).all():
            raise SimulationDivergedError(
                f"the solid activity a_s = exp(P V_m/(R T)) overflowed {where}: the contact "
                "pressure P is too high for the model (lower the load, or check "
                "chemistry.molar_volume_m3_per_mol and temperature_k)"
            )
        eta_ok = bool(np.isfinite(model.eta).all())
        if not eta_ok:
            raise SimulationDivergedError(
                f"non-finite eta {where}: the explicit step is unstable; lower "
                "numerics.stability_safety or set numerics.dt_max_s"
            )
        if not np.isfinite(model.c).all():
            raise SimulationDivergedError(
                f"non-finite c {where}: the solute solve failed; check the diffusivities "
                "or try numerics.diffusion_solver = 'lu'"
            )
        lo, hi = float(model.eta.min()), float(model.eta.max())
        if lo < ETA_BOUNDS[0] or hi > ETA_BOUNDS[1]:
            raise SimulationDivergedError(
                f"eta left [{ETA_BOUNDS[0]}, {ETA_BOUNDS[1]}] (min {lo:.3g}, max {hi:.3g}) "
                f"{where}: the step is unstable; lower numerics.stability_safety or "
                "numerics.dt_max_s"
            )

    # -- loop -------------------------------------------------------------------------------
    def _soonest_output(self) -> float:
        """The earliest time at which one of the schedules is due (:meth:`TimeSchedule.due`):
        no schedule is due before it."""
        return min(s.due_from for s in (self.series, self.snapshots, self.checkpoints))

    def run(self, fresh: bool = True, wait_for_files: bool = True) -> str:
        """Step to the end time; returns the stop reason once every file is written, or with
        ``wait_for_files=False`` right after the last step, the last files still being
        written (the caller then calls :meth:`wait_for_files`, or :meth:`abandon_files` on
        an error of its own).

        On any exception (a diverged state, Ctrl-C) the writes already queued are finished
        first, so the last good checkpoint is on disk when the error reaches the caller.
        """
        try:
            reason = self._step_to_end(fresh)
        except BaseException:
            self.abandon_files()
            raise
        if wait_for_files:
            self.wait_for_files()
        return reason

    def wait_for_files(self) -> None:
        """Block until every queued file is on disk; re-raise a failed write."""
        self._writes.close()

    def abandon_files(self) -> None:
        """Finish the queued writes, logging a failure (the caller is handling another)."""
        self._writes.wait_quietly()
        self._writes.close()

    def _step_to_end(self, fresh: bool) -> str:
        self._t_start = time.perf_counter()
        model = self.scenario.model
        if fresh:
            self.record_row()
            self.write_snapshot()
            self.write_checkpoint()
        tilt = self.check_state()
        bar = Progress(
            self.scenario.scaling.time_to_si(self.end_time),
            self.scenario.time_s,
            enabled=self.progress,
        )
        # the loop's lookups once (0.1-0.5 µs each, ~15 per step)
        scenario = self.scenario
        should_stop, step_bound = scenario.should_stop, scenario.step_bound
        before_step, after_step = scenario.before_step, scenario.after_step
        suggest_dt, step = model.suggest_dt, model.step
        end, done = self.end_time, self.end_time * 1e-12
        outputs = self._soonest_output()
        reason = ""
        try:
            while True:
                remaining = end - model.time
                if remaining <= done:
                    reason = "end_time reached"
                    break
                if model.steps >= self.max_steps:
                    reason = "max_steps reached"
                    break
                early = should_stop()
                if early:
                    reason = early
                    break
                try:
                    # the state check's max |e_d| of this very state: no second pass
                    bound = step_bound()
                    dt = suggest_dt(bound) if tilt is None else suggest_dt(bound, max_abs_tilt=tilt)
                    if dt >= remaining * (1.0 - 1e-9):
                        dt = remaining
                    before_step(dt)
                    step(dt)
                    after_step()
                except ArithmeticError as exc:  # inf/NaN reached the step control
                    self.check_state()
                    raise SimulationDivergedError(
                        f"{type(exc).__name__} in step {model.steps + 1} at t = "
                        f"{self.scenario.time_s:.6g} s: {exc}; the last good checkpoint is "
                        f"kept in {self.folder.path}"
                    ) from exc
                tilt = self.check_state()
                t = model.time
                if t >= outputs:  # some schedule is due (each tested as before)
                    if self.series.due(t):
                        self.record_row()
                        self.series.advance(t)
                    if self.snapshots.due(t):
                        self.write_snapshot()
                        self.snapshots.advance(t)
                    if self.checkpoints.due(t):
                        self.checkpoints.advance(t)
                        wall = time.perf_counter() - self._last_checkpoint_wall
                        if wall >= self.checkpoint_min_wall_s:
                            self.write_checkpoint()
                    outputs = self._soonest_output()
                if self.progress:
                    bar.update(scenario.time_s)
        finally:
            bar.close()
        if not self.rows or not math.isclose(self.rows[-1]["time_s"], self.scenario.time_s):
            self.record_row()
        last = self.last_snapshot_time_s
        if last is None or not math.isclose(last, self.scenario.time_s):
            self.write_snapshot()  # the final state, unless the schedule just wrote it
        self.write_checkpoint()
        self.stop_reason = reason
        log.info(
            "stopped: %s at t = %.6g s after %d steps", reason, self.scenario.time_s, model.steps
        )
        return reason

    @property
    def wall_time_s(self) -> float:
        return self.wall_time_before + (time.perf_counter() - self._t_start)
