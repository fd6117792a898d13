"""PriorityExecutor: a shared executor fed in priority order, at most `slots` calls at a time;
and §2's studies side by side on it (reproduce_section2 with stand-in studies)."""

from __future__ import annotations

import concurrent.futures as cf
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from pfdem.campaigns import section2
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


def test_a_paused_executor_starts_nothing_until_resumed_then_goes_by_priority():
    inner = ThreadExecutor(2)
    shared = PriorityExecutor(inner, slots=1, paused=True)
    started: list[str] = []
    try:
        late, urgent = shared.lane(5), shared.lane(0)
        futures = [late.submit(started.append, "late"), urgent.submit(started.append, "urgent")]
        time.sleep(0.05)
        assert started == [] and shared.waiting == 2
        assert (late.submitted, urgent.submitted) == (1, 1)
        shared.resume()
        for f in futures:
            f.result(5.0)
        assert started == ["urgent", "late"]
    finally:
        shared.stop()
        inner.close()


@pytest.fixture
def fake_pool(monkeypatch):
    pools: list[ThreadExecutor] = []

    def make(workers: int) -> ThreadExecutor:
        pool = ThreadExecutor(workers)
        pool.abort = pool.close  # type: ignore[method-assign]
        pools.append(pool)
        return pool

    monkeypatch.setattr(section2, "ProcessPoolExecutor", make)
    monkeypatch.setattr(section2, "appendix_figures", lambda out: [])
    monkeypatch.setattr(section2, "report_markdown", lambda report: "table\n")
    return pools


def test_section2_studies_share_the_workers_and_the_report_keeps_the_campaign_order(
    tmp_path, fake_pool, monkeypatch
):
    ran: list[str] = []
    lock = threading.Lock()

    def record(name: str) -> str:
        with lock:
            ran.append(name)
        time.sleep(0.01)  # long enough for the two workers to overlap
        return name

    def campaign(name: str, out: Path, lane: Any) -> dict[str, Any]:
        futures = [lane.submit(record, f"{name}/{k}") for k in range(3)]
        return {"ok": True, "runs": [f.result() for f in futures]}

    def calibration(out: Path, lane: Any) -> dict[str, Any]:
        first = [lane.submit(record, f"synthetic/{k}").result() for k in range(2)]
        return {"runs": first, "wall_time_s": 0.0}

    monkeypatch.setattr(section2, "_campaign", campaign)
    monkeypatch.setattr(section2, "_synthetic_calibration", calibration)
    report = section2.reproduce_section2(tmp_path, workers=2)
    assert list(report["campaigns"]) == list(section2.CAMPAIGNS)
    assert report["campaigns"]["indentation_mesh"]["runs"] == [
        f"indentation_mesh/{k}" for k in range(3)
    ]
    assert len(ran) == 3 * len(section2.CAMPAIGNS) + 2
    assert fake_pool[0].most_running == 2  # one pool of two workers served every study
    # paused until all had queued: the long Table-2 cases start before every lower priority
    table2 = [k for k, name in enumerate(ran) if name.startswith("indentation_diffusion_table2")]
    others = [k for k, name in enumerate(ran) if name.startswith("indentation_mesh")]
    assert max(table2) < min(others)
    assert (tmp_path / "section2.json").exists() and (tmp_path / "section2.md").exists()


def test_a_failing_section2_study_stops_the_others_and_is_raised(tmp_path, fake_pool, monkeypatch):
    def campaign(name: str, out: Path, lane: Any) -> dict[str, Any]:
        if name == "indentation_mesh":
            raise RuntimeError("campaign file broken")
        return {"ok": True, "runs": [lane.submit(abs, -1).result()]}

    monkeypatch.setattr(section2, "_campaign", campaign)
    monkeypatch.setattr(section2, "_synthetic_calibration", lambda out, lane: {})
    with pytest.raises(RuntimeError, match="campaign file broken"):
        section2.reproduce_section2(tmp_path, workers=2)
