"""Background writes: in submission order, failures re-raised, all done after wait."""

from __future__ import annotations

import threading
import time

import pytest

from pfdem.io.background import BackgroundWrites


def test_writes_run_in_order_off_the_calling_thread():
    done: list[int] = []
    threads: set[int] = set()

    def write(k: int) -> None:
        time.sleep(0.002 * (5 - k))  # later writes are quicker: order must still hold
        threads.add(threading.get_ident())
        done.append(k)

    writes = BackgroundWrites()
    for k in range(5):
        writes.submit(write, k)
    writes.close()
    assert done == [0, 1, 2, 3, 4]
    assert threads and threading.get_ident() not in threads


def test_a_failed_write_is_raised_at_wait_and_later_writes_still_run():
    done: list[str] = []

    def fail() -> None:
        time.sleep(0.2)  # still running when the next write is queued
        raise OSError("disk full")

    writes = BackgroundWrites()
    writes.submit(fail)
    writes.submit(done.append, "after")
    with pytest.raises(OSError, match="disk full"):
        writes.close()
    assert done == ["after"]


def test_a_failed_write_is_raised_at_the_next_submit():
    writes = BackgroundWrites()
    writes.submit(lambda: 1 / 0)
    time.sleep(0.05)
    with pytest.raises(ZeroDivisionError):
        writes.submit(lambda: None)
    writes.close()


def test_wait_quietly_logs(caplog):
    writes = BackgroundWrites()
    writes.submit(lambda: 1 / 0)
    writes.wait_quietly()
    writes.close()
    assert "a background write failed" in caplog.text


def test_a_keyed_write_still_queued_is_dropped_for_the_next_of_its_key():
    done: list[str] = []
    started = threading.Event()
    release = threading.Event()

    def slow() -> None:
        started.set()
        release.wait(5.0)
        done.append("slow")

    writes = BackgroundWrites()
    writes.submit(slow)
    started.wait(5.0)  # the worker is busy: what follows waits in the queue
    writes.submit(done.append, "checkpoint 1", key="checkpoint")
    writes.submit(done.append, "snapshot")
    writes.submit(done.append, "checkpoint 2", key="checkpoint")
    writes.submit(done.append, "series 1", key="series")
    release.set()
    writes.close()
    assert done == ["slow", "snapshot", "checkpoint 2", "series 1"]
    assert writes.dropped == 1


def test_a_keyed_write_already_running_is_not_dropped():
    done: list[str] = []
    started = threading.Event()
    release = threading.Event()

    def first() -> None:
        started.set()
        release.wait(5.0)
        done.append("checkpoint 1")

    writes = BackgroundWrites()
    writes.submit(first, key="checkpoint")
    started.wait(5.0)
    writes.submit(done.append, "checkpoint 2", key="checkpoint")
    release.set()
    writes.close()
    assert done == ["checkpoint 1", "checkpoint 2"]
    assert writes.dropped == 0
