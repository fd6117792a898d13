"""Run a campaign's cases on an executor, losing nothing.

The campaign folder and its records are described in :mod:`pfdem.campaigns.records`.

Resume semantics: a case whose status file says ``completed`` with the SHA-256 of the same
resolved config (canonical JSON, sorted keys), and whose run folder is still there and not
empty, is skipped. Every other case -- never run, ``failed``, ``interrupted``, left
``running`` by a killed campaign, or whose run folder was deleted -- has its run folder
removed and runs again. A case whose function raises is recorded ``failed`` with the error
and its traceback; the others go on. A worker that dies is handled by
:mod:`pfdem.campaigns.schedule`. Re-running the campaign retries failed cases.

Interruption: a ``KeyboardInterrupt`` (Ctrl-C; the CLI turns SIGTERM into one) while cases
run marks the cases in flight ``interrupted``, stops the executor's workers at once
(:meth:`Executor.abort`), keeps every finished case and raises :class:`CampaignInterrupted`.

Only the parent process writes ``status/`` and ``campaign.csv``; workers write only their
case's run folder, so a killed worker cannot corrupt the campaign's records. Imports flow one
way: spec -> records -> analyze -> figures -> engine.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfdem.campaigns.case_run import CaseFn, CaseTask, run_pfdem_case
from pfdem.campaigns.executors import Executor, ProcessPoolExecutor
from pfdem.campaigns.records import (
    CASES_DIR,
    STATUS_DIR,
    now_iso,
    read_status,
    recorded_keys,
    recorded_parameters,
    status_path,
    write_campaign_csv,
    write_campaign_json,
)
from pfdem.campaigns.schedule import PendingCase, schedule_cases
from pfdem.campaigns.spec import (
    CampaignSpec,
    Resolver,
    base_config,
    build_cases,
    config_hash,
    resolve_config,
)
from pfdem.io.atomic import write_json

log = logging.getLogger(__name__)

__all__ = ["CampaignInterrupted", "CampaignResult", "CaseTask", "run_campaign", "run_pfdem_case"]


@dataclass
class CampaignResult:
    """Outcome of :func:`run_campaign`.

    Attributes
    ----------
    out_dir : the campaign folder
    records : one record per case, in plan order (as in ``status/<case>.json``)
    skipped : names of cases skipped because they had completed with the same config
    """

    out_dir: Path
    records: list[dict[str, Any]]
    skipped: list[str] = field(default_factory=list)

    def count(self, status: str) -> int:
        return sum(1 for r in self.records if r["status"] == status)

    @property
    def ok(self) -> bool:
        """True when every case completed."""
        return all(r["status"] == "completed" for r in self.records)

    def record(self, name: str) -> dict[str, Any]:
        for r in self.records:
            if r["name"] == name:
                return r
        raise KeyError(name)


class CampaignInterrupted(KeyboardInterrupt):
    """The campaign was interrupted (Ctrl-C, SIGTERM); finished cases are kept.

    Attributes
    ----------
    result : the records as they stood (cases in flight are ``interrupted``)
    """

    def __init__(self, result: CampaignResult) -> None:
        super().__init__(
            f"campaign interrupted: {result.count('completed')} of {len(result.records)} "
            "case(s) completed and kept; re-run the same command to run the rest"
        )
        self.result = result


def has_output(run_dir: Path) -> bool:
    """Whether a case's run folder exists and holds something (else a completed case re-runs)."""
    try:
        return any(run_dir.iterdir())
    except OSError:
        return False


class _Progress:
    """Progress bar over cases (tqdm), with the ETA from the cases that ran."""

    def __init__(self, total: int, done: int, name: str, enabled: bool) -> None:
        self._bar: Any = None
        self._args = (total, done, name, enabled)
        self.failed = 0

    def start(self) -> None:
        """Show the bar (once the executor is up: a cluster prints its own waiting line)."""
        total, done, name, enabled = self._args
        if enabled and self._bar is None:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=done, desc=name, unit="case", dynamic_ncols=True)

    def advance(self, record: Mapping[str, Any]) -> None:
        if record["status"] != "completed":
            self.failed += 1
        if self._bar is not None:
            self._bar.set_postfix_str(f"last={record['name']}, failed={self.failed}", refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_campaign(
    spec: CampaignSpec,
    out: str | Path | None = None,
    executor: Executor | None = None,
    *,
    start_executor: Callable[[], Executor] | None = None,
    case_fn: CaseFn = run_pfdem_case,
    resolve: Resolver = resolve_config,
    progress: bool = True,
    figures: bool = True,
) -> CampaignResult:
    """Run every case of ``spec`` that has not completed with its current config.

    Parameters
    ----------
    spec : the campaign (:func:`pfdem.campaigns.spec.load_campaign`)
    out : campaign folder; default ``runs/<spec.name>``
    executor : where cases run; default a :class:`ProcessPoolExecutor` over all cores (closed
        at the end; an executor passed in is left open)
    start_executor : instead of ``executor``: a factory called only when some case is to run
        (a batch cluster then submits no job for a campaign that is done); the executor it
        returns is closed at the end
    case_fn : picklable ``case_fn(task) -> summary``; default :func:`run_pfdem_case`
    resolve : validates a config mapping and fills its defaults (default: pfdem's config)
    progress : show a progress bar over cases
    figures : draw the campaign figures at the end

    Returns
    -------
    CampaignResult
        Failed cases do not raise; check :attr:`CampaignResult.ok`.
    """
    out_dir = Path(out) if out is not None else Path("runs") / spec.name
    out_dir = out_dir.resolve()
    (out_dir / STATUS_DIR).mkdir(parents=True, exist_ok=True)
    resolve(base_config(spec))  # an invalid base is the user's to fix before anything runs
    cases = build_cases(spec, resolve)
    keys = recorded_keys(spec)
    write_campaign_json(out_dir, spec, cases)

    records: dict[str, dict[str, Any]] = {}
    todo: list[PendingCase] = []
    skipped: list[str] = []
    for case in cases:
        record: dict[str, Any] = {
            "name": case.name,
            "folder": case.folder_name,
            "values": case.values,
            "axes": list(case.axes),
            "run_dir": f"{CASES_DIR}/{case.folder_name}",
        }
        try:
            resolved = resolve(case.config)
        except Exception as exc:
            record.update(
                status="failed",
                config_hash=None,
                parameters={k: case.values.get(k) for k in keys},
                summary={},
                error=f"invalid config: {type(exc).__name__}: {exc}",
                traceback=None,
                wall_time_s=0.0,
                attempts=0,
                finished=now_iso(),
            )
            records[case.name] = record
            write_json(status_path(out_dir, case), record)
            continue
        digest = config_hash(resolved)
        record.update(config_hash=digest, parameters=recorded_parameters(resolved, keys))
        previous = read_status(status_path(out_dir, case))
        if (
            previous is not None
            and previous.get("status") == "completed"
            and previous.get("config_hash") == digest
            and has_output(out_dir / CASES_DIR / case.folder_name)
        ):
            records[case.name] = {**previous, **record}
            skipped.append(case.name)
            continue
        record.update(
            status="pending", summary={}, attempts=int((previous or {}).get("attempts", 0))
        )
        records[case.name] = record
        task = CaseTask(
            name=case.name,
            config=resolved,
            run_dir=str(out_dir / CASES_DIR / case.folder_name),
            config_hash=digest,
        )
        todo.append(PendingCase(case=case, task=task, record=record))

    if executor is not None and start_executor is not None:
        raise ValueError("give executor or start_executor, not both")
    own_executor = executor is None and bool(todo)
    bar = _Progress(len(cases), len(cases) - len(todo), spec.name, progress)

    def save_csv() -> None:
        write_campaign_csv(out_dir / "campaign.csv", [records[c.name] for c in cases], keys)

    def finish(item: PendingCase, **changes: Any) -> None:
        item.record.update(changes, finished=now_iso())
        write_json(status_path(out_dir, item.case), item.record)
        save_csv()
        bar.advance(item.record)

    try:
        save_csv()
        if own_executor:
            executor = start_executor() if start_executor is not None else ProcessPoolExecutor()
        bar.start()
        if todo:
            assert executor is not None
            log.info(
                "campaign %s: %d case(s) to run on %s", spec.name, len(todo), executor.description
            )
            schedule_cases(
                todo, executor, case_fn, finish, lambda it: _started(out_dir, it, executor)
            )
    except KeyboardInterrupt:
        for item in todo:
            if item.record["status"] == "running":
                item.record.update(
                    status="interrupted",
                    error="interrupted while running (Ctrl-C or SIGTERM); it re-runs next time",
                    finished=now_iso(),
                )
                write_json(status_path(out_dir, item.case), item.record)
        if executor is not None:
            executor.abort()
        save_csv()
        bar.close()
        raise CampaignInterrupted(
            CampaignResult(out_dir, [records[c.name] for c in cases], skipped)
        ) from None
    finally:
        bar.close()
        save_csv()
        if own_executor and executor is not None:
            executor.close()

    result = CampaignResult(out_dir, [records[c.name] for c in cases], skipped)
    from pfdem.campaigns.analyze import write_fits

    write_fits(out_dir)
    if figures:
        from pfdem.campaigns.figures import draw_campaign_figures

        draw_campaign_figures(out_dir)
    return result


def _started(out_dir: Path, item: PendingCase, executor: Executor) -> None:
    run_dir = Path(item.task.run_dir)
    if run_dir.exists():  # a stale, partial run from an earlier attempt
        shutil.rmtree(run_dir)
    item.record.update(
        status="running",
        attempts=int(item.record.get("attempts", 0)) + 1,
        started=now_iso(),
        executor=executor.description,
        error=None,
        traceback=None,
    )
    write_json(status_path(out_dir, item.case), item.record)
