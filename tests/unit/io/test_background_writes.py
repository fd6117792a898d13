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
