"""One executor shared by several studies that run at the same time, in priority order.

:class:`PriorityExecutor` keeps exactly ``slots`` calls in flight on the executor it wraps
(one per worker of a process pool) and, whenever one returns, starts the waiting call of the
highest priority (lowest number; first come first served within a priority). Each study gets
a :meth:`PriorityExecutor.lane`: an :class:`~pfdem.campaigns.executors.Executor` that submits
at the lane's priority and takes all of a campaign's cases at once (``max_in_flight = None``,
as on Dask: the cases are recorded running while they wait). Several campaigns and an
iterative calibration can then run side by side from threads of one process and keep every
worker busy: the calibration, whose runs wait on one another, goes first, the long campaigns
next and the short ones fill the end.

Worker deaths behave as on the wrapped executor: a call that was in flight when its worker
died fails with :class:`~pfdem.campaigns.executors.WorkerLostError` (the campaign engine
re-runs and isolates it); calls still waiting are started on the executor's next pool.
"""

from __future__ import annotations

import concurrent.futures as cf
import functools
import heapq
import itertools
import threading
from collections.abc import Callable
from typing import Any

from pfdem.campaigns.executors import Executor


class ExecutorStoppedError(RuntimeError):
    """The shared executor was closed or aborted before this call started."""


class PriorityExecutor:
    """Feeds ``inner`` at most ``slots`` calls at a time, the most urgent first.

    Parameters
    ----------
    inner : the executor that runs the calls (left open: its owner closes it)
    slots : calls kept in flight on ``inner`` (its number of workers)
    paused : start no call until :meth:`resume` (let every study queue its first calls, so
        that the first free slots also go by priority)
    """

    def __init__(self, inner: Executor, slots: int, *, paused: bool = False) -> None:
        if slots < 1:
            raise ValueError(f"slots must be >= 1, got {slots}")
        self.inner = inner
        self.slots = slots
        self._waiting: list[tuple[int, int, Callable[[Any], Any], Any, str, cf.Future[Any]]] = []
        self._order = itertools.count()
        self._running = 0
        self._stopped = False
        self._paused = paused
        self._condition = threading.Condition()
        self._dispatcher = threading.Thread(
            target=self._dispatch, name="priority-executor", daemon=True
        )
        self._dispatcher.start()

    def resume(self) -> None:
        """Start calls (after ``paused=True``)."""
        with self._condition:
            self._paused = False
            self._condition.notify_all()

    @property
    def waiting(self) -> int:
        """Calls queued and not started yet."""
        with self._condition:
            return len(self._waiting)

    def lane(self, priority: int) -> Lane:
        """An executor whose calls wait at ``priority`` (0 first)."""
        return Lane(self, priority)

    def submit(
        self, priority: int, fn: Callable[[Any], Any], arg: Any, key: str = ""
    ) -> cf.Future[Any]:
        """Queue ``fn(arg)`` at ``priority``; the future completes with its result."""
        outer: cf.Future[Any] = cf.Future()
        with self._condition:
            if self._stopped:
                outer.set_exception(ExecutorStoppedError("the shared executor was stopped"))
                return outer
            heapq.heappush(self._waiting, (priority, next(self._order), fn, arg, key, outer))
            self._condition.notify_all()
        return outer

    def _dispatch(self) -> None:
        while True:
            with self._condition:
                while not self._stopped and (
                    self._paused or not self._waiting or self._running >= self.slots
                ):
                    self._condition.wait()
                if self._stopped:
                    return
                _, _, fn, arg, key, outer = heapq.heappop(self._waiting)
                self._running += 1
            try:
                inner = self.inner.submit(fn, arg, key=key)
            except BaseException as exc:  # the executor could not take it
                outer.set_exception(exc)
                self._release()
                continue
            inner.add_done_callback(functools.partial(self._relay, outer=outer))

    def _relay(self, done: cf.Future[Any], *, outer: cf.Future[Any]) -> None:
        try:
            outer.set_result(done.result())
        except BaseException as exc:
            outer.set_exception(exc)
        self._release()

    def _release(self) -> None:
        with self._condition:
            self._running -= 1
            self._condition.notify_all()

    def stop(self) -> None:
        """Fail every waiting call (:class:`ExecutorStoppedError`) and accept no more; calls
        in flight finish on ``inner`` (abort ``inner`` to end them)."""
        with self._condition:
            self._stopped = True
            waiting, self._waiting = self._waiting, []
            self._condition.notify_all()
        for *_, outer in waiting:
            outer.set_exception(ExecutorStoppedError("the shared executor was stopped"))
        self._dispatcher.join()


class Lane(Executor):
    """A view of a :class:`PriorityExecutor` at one priority (:attr:`submitted`: calls
    submitted through it so far)."""

    def __init__(self, shared: PriorityExecutor, priority: int) -> None:
        self._shared = shared
        self.priority = priority
        self.submitted = 0
        # A study submits all its calls at once (as on Dask): a freed slot then always goes by
        # priority, never to whichever study had a call waiting while the urgent one was
        # still to refill. The shared executor keeps only ``slots`` of them running.
        self.max_in_flight = None
        self.lost_together = shared.inner.lost_together

    @property
    def description(self) -> str:
        return self._shared.inner.description

    def submit(self, fn: Callable[[Any], Any], arg: Any, *, key: str = "") -> cf.Future[Any]:
        self.submitted += 1
        return self._shared.submit(self.priority, fn, arg, key)

    def close(self) -> None:
        """Nothing: the shared executor's owner closes it."""

    def abort(self) -> None:
        self._shared.stop()
        self._shared.inner.abort()
