"""Submit a campaign's cases to an executor and collect them, isolating worker deaths.

A worker process that dies (killed, out of memory) takes with it the cases in flight on it
(with the process pool: every case in flight). If that was one case, it is recorded
``failed`` ("worker process died"). If several were in flight, none can be blamed yet: they
are re-run one at a time, and a case that kills its worker when alone is recorded ``failed``;
the others complete normally. So a crashing case costs at most one extra run of each case
that shared the pool with it, and no case is re-run endlessly.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import logging
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

from pfdem.campaigns.case_run import CaseFn, CaseOutcome, CaseTask, execute_case
from pfdem.campaigns.executors import Executor, WorkerLostError
from pfdem.campaigns.spec import Case

log = logging.getLogger(__name__)

Finish = Callable[..., None]


@dataclass
class PendingCase:
    """A case to run: its plan entry, its task and its (mutable) record."""

    case: Case
    task: CaseTask
    record: dict[str, Any]
    isolated: bool = False
    submitted: float = 0.0


def schedule_cases(
    todo: list[PendingCase],
    executor: Executor,
    case_fn: CaseFn,
    finish: Finish,
    started: Callable[[PendingCase], None],
) -> None:
    """Run every case of ``todo`` on ``executor``; ``finish(item, **record changes)`` each.

    ``started(item)`` is called just before a case is submitted; ``finish`` once per case
    with its final status (completed or failed).
    """
    queue = collections.deque(todo)
    suspects: collections.deque[PendingCase] = collections.deque()
    inflight: dict[cf.Future[Any], PendingCase] = {}
    lost: list[PendingCase] = []
    limit = executor.max_in_flight or len(todo)
    lost_together = executor.lost_together
    fn = partial(execute_case, case_fn)

    def submit(item: PendingCase, isolated: bool = False) -> None:
        started(item)
        item.isolated = isolated
        item.submitted = time.perf_counter()
        inflight[executor.submit(fn, item.task, key=item.case.folder_name)] = item

    while queue or suspects or inflight or lost:
        if not lost:  # after a worker death, drain what is in flight before blaming anyone
            if suspects:
                if not inflight:
                    submit(suspects.popleft(), isolated=True)
            else:
                while queue and len(inflight) < limit:
                    submit(queue.popleft())
        if inflight:
            done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
        else:
            done = set()
        for future in done:
            item = inflight.pop(future)
            try:
                outcome: CaseOutcome = future.result()
            except WorkerLostError as exc:
                if lost_together:
                    lost.append(item)
                else:
                    _finish_lost(item, exc, finish)
                continue
            except Exception as exc:  # the executor could not run it (e.g. not picklable)
                finish(
                    item,
                    status="failed",
                    error=f"{type(exc).__name__}: {exc}",
                    traceback="".join(traceback.format_exception(exc)),
                    wall_time_s=time.perf_counter() - item.submitted,
                )
                continue
            finish(
                item,
                status=outcome.status,
                summary=outcome.summary,
                error=outcome.error,
                traceback=outcome.traceback,
                wall_time_s=outcome.wall_time_s,
                host=outcome.host,
                pid=outcome.pid,
                batch_job=outcome.batch_job,
            )
        if lost and not inflight:
            if len(lost) == 1:
                _finish_lost(lost[0], None, finish)
            else:
                log.warning(
                    "a worker died with %d cases in flight (%s); re-running them one at a time",
                    len(lost),
                    ", ".join(it.case.name for it in lost),
                )
                suspects.extend(lost)
            lost = []


def _finish_lost(item: PendingCase, exc: WorkerLostError | None, finish: Finish) -> None:
    message = str(exc) if exc is not None else "the worker process died while running this case"
    alone = " (it was the only case in flight)" if exc is None else ""
    finish(
        item,
        status="failed",
        error=f"WorkerLostError: {message}{alone}",
        traceback=None,
        wall_time_s=time.perf_counter() - item.submitted,
    )
