"""PriorityExecutor: a shared executor fed in priority order, at most `slots` calls at a time."""

from __future__ import annotations

import concurrent.futures as cf
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest

from pfdem.campaigns.executors import Executor
from pfdem.campaigns.priority import ExecutorStoppedError, PriorityExecutor


class ThreadExecutor(Executor):
    """Runs calls on threads and records how many ran at once."""

    max_in_flight = None
    lost_together = True

    def __init__(self, workers: int) -> None:
        self._pool = cf.ThreadPoolExecutor(workers)
        self._lock = threading.Lock()
        self.running = 0
        self.most_running = 0

    @property
    def description(self) -> str:
        return "threads"

    def submit(self, fn: Callable[[Any], Any], arg: Any, *, key: str = "") -> cf.Future[Any]:
        def call(value: Any) -> Any:
            with self._lock:
                self.running += 1
                self.most_running = max(self.most_running, self.running)
            try:
                return fn(value)
            finally:
                with self._lock:
                    self.running -= 1

        return self._pool.submit(call, arg)

    def close(self) -> None:
        self._pool.shutdown(wait=True)


def test_waiting_calls_start_by_priority_then_in_submission_order():
    inner = ThreadExecutor(4)  # more threads than slots: only the slot count may limit it
    shared = PriorityExecutor(inner, slots=1)
    gate = threading.Event()
    started: list[str] = []
    try:
        blocker = shared.submit(9, lambda _: gate.wait(5.0), None)
        time.sleep(0.05)  # the blocker holds the only slot
        futures = [
            shared.lane(priority).submit(started.append, name)
            for priority, name in ((3, "c"), (1, "a1"), (2, "b"), (1, "a2"), (0, "first"))
        ]
        gate.set()
        assert blocker.result(5.0) is True
        for f in futures:
            f.result(5.0)
        assert started == ["first", "a1", "a2", "b", "c"]
        assert inner.most_running == 1
    finally:
        shared.stop()
        inner.close()


def test_slots_bound_the_calls_in_flight_and_results_and_errors_come_back():
    inner = ThreadExecutor(8)
    shared = PriorityExecutor(inner, slots=2)
    try:
        lane = shared.lane(1)
        assert lane.max_in_flight is None and lane.lost_together and lane.description == "threads"
        futures = [lane.submit(lambda x: (time.sleep(0.01), x * x)[1], k) for k in range(12)]
        assert [f.result(5.0) for f in futures] == [k * k for k in range(12)]
        assert inner.most_running == 2
        failing = lane.submit(lambda _: 1 / 0, None)
        with pytest.raises(ZeroDivisionError):
            failing.result(5.0)
        assert lane.submit(lambda x: x + 1, 1).result(5.0) == 2  # the slot was given back
    finally:
        shared.stop()
        inner.close()


def test_stop_fails_the_waiting_calls_and_refuses_new_ones():
    inner = ThreadExecutor(1)
    shared = PriorityExecutor(inner, slots=1)
    gate = threading.Event()
    try:
        running = shared.submit(0, lambda _: gate.wait(5.0), None)
        time.sleep(0.05)
        waiting = shared.submit(0, lambda _: "never", None)
        shared.stop()
        with pytest.raises(ExecutorStoppedError):
            waiting.result(1.0)
        with pytest.raises(ExecutorStoppedError):
            shared.submit(0, lambda _: "late", None).result(1.0)
        gate.set()
        assert running.result(5.0) is True  # the call in flight finishes on the inner executor
    finally:
        gate.set()
        shared.stop()
        inner.close()


def test_slots_must_be_positive():
    with pytest.raises(ValueError, match="slots must be >= 1, got 0"):
        PriorityExecutor(ThreadExecutor(1), slots=0)


def _study(lane: Executor, names: list[str], started: list[str]) -> None:
    """Submit like the campaign engine: at most max_in_flight calls out, refill on return."""
    queue = list(names)
    out: set[cf.Future[Any]] = set()
    while queue or out:
        while queue and len(out) < (lane.max_in_flight or len(names)):
            out.add(lane.submit(lambda n: (started.append(n), time.sleep(0.002)), queue.pop(0)))
        done, out = cf.wait(out, return_when=cf.FIRST_COMPLETED)
        for f in done:
            f.result()


def test_a_study_that_refills_keeps_its_priority_over_a_later_one():
    inner = ThreadExecutor(2)
    shared = PriorityExecutor(inner, slots=2)
    gate = threading.Event()
    started: list[str] = []
    try:
        blockers = [shared.submit(9, lambda _: gate.wait(5.0), None) for _ in range(2)]
        time.sleep(0.05)
        urgent = [f"a{k}" for k in range(10)]
        studies = [
            threading.Thread(target=_study, args=(shared.lane(1), ["b0", "b1", "b2"], started)),
            threading.Thread(target=_study, args=(shared.lane(0), urgent, started)),
        ]
        for t in studies:
            t.start()
        deadline = time.monotonic() + 5.0
        while shared.waiting < len(urgent) + 3 and time.monotonic() < deadline:
            time.sleep(0.005)  # until both have submitted all their calls
        gate.set()
        for t in studies:
            t.join(10.0)
        assert sorted(started) == sorted([*urgent, "b0", "b1", "b2"])
        assert all(name.startswith("a") for name in started[: len(urgent)])
        assert [blocker.result(5.0) for blocker in blockers] == [True, True]
    finally:
        gate.set()
        shared.stop()
        inner.close()
