"""Thread policy: serial below the size threshold, else the cores other processes leave free."""

from __future__ import annotations

import numba
import pytest

from pfdem import thread_policy as tp


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def fake_machine(monkeypatch):
    """A 2-core machine whose busy time and this process's CPU time the test sets."""
    clock = _Clock()
    state = {"busy": 0.0, "own": 0.0}
    monkeypatch.setattr(tp.time, "monotonic", clock)
    monkeypatch.setattr(tp, "_busy_cpu_seconds", lambda: state["busy"])
    monkeypatch.setattr(tp, "_own_cpu_seconds", lambda: state["own"])
    monkeypatch.setattr(tp.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(tp.os, "getloadavg", lambda: (5.0, 5.0, 5.0))
    monkeypatch.setattr(tp, "other_process_load", tp.OtherProcessLoad())
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)

    def advance(seconds: float, busy_cores: float, own_cores: float) -> None:
        clock.now += seconds
        state["busy"] += seconds * busy_cores
        state["own"] += seconds * own_cores

    return advance


def test_small_work_is_serial():
    assert tp.parallel_threads(tp.PARALLEL_MIN_CELLS - 1) == 1
    assert tp.parallel_threads(10, min_items=11) == 1


def test_own_threads_do_not_count_as_load(fake_machine):
    """Alone on the machine with two busy threads: both cores stay ours (the load average,
    5 here, would have given one thread)."""
    assert tp.parallel_threads(10**6) == 1  # no interval measured yet: load-average fallback
    fake_machine(1.0, busy_cores=2.0, own_cores=2.0)
    assert tp.other_process_load() == pytest.approx(0.0)
    assert tp.parallel_threads(10**6) == 2


@pytest.mark.parametrize(
    ("others", "own", "threads"),
    [(0.0, 1.0, 2), (0.2, 1.0, 2), (0.3, 1.0, 1), (1.0, 1.0, 1), (1.9, 0.1, 1)],
)
def test_other_processes_take_cores(fake_machine, others, own, threads):
    """Under load this process gets less than a core; what the others use is what counts."""
    tp.other_process_load()
    fake_machine(1.0, busy_cores=others + own, own_cores=own)
    assert tp.other_process_load() == pytest.approx(others)
    assert tp.parallel_threads(10**6) == threads


def test_estimate_is_kept_between_samples_and_dropped_when_stale(fake_machine):
    tp.other_process_load()
    fake_machine(1.0, busy_cores=2.0, own_cores=1.0)
    assert tp.other_process_load() == pytest.approx(1.0)
    fake_machine(0.1, busy_cores=0.0, own_cores=0.0)  # within the interval: same estimate
    assert tp.other_process_load() == pytest.approx(1.0)
    fake_machine(tp.STALE_AFTER_S + 1.0, busy_cores=0.0, own_cores=0.0)
    assert tp.other_process_load() is None  # history: back to the load average
    assert tp.free_cores() == pytest.approx(2 - 5.0 + 1)


def test_no_proc_stat_falls_back_to_the_load_average(monkeypatch):
    monkeypatch.setattr(tp, "_PROC_STAT", "/nonexistent/stat")
    assert tp._busy_cpu_seconds() is None
    estimator = tp.OtherProcessLoad()
    assert estimator() is None


def test_kernel_threads_restores_the_pool(fake_machine):
    previous = numba.get_num_threads()
    with tp.kernel_threads(10) as threads:
        assert threads == 1 == numba.get_num_threads()
    assert numba.get_num_threads() == previous


def test_a_registered_child_counts_as_own(monkeypatch):
    """The run's figure process importing matplotlib beside the run is the run's own work: its
    CPU time is added to this process's, and forgotten once the child is gone."""
    cpu = {4242: 1.5}
    monkeypatch.setattr(tp, "_own_children", set())
    monkeypatch.setattr(tp, "_child_cpu_seconds", lambda pid: cpu.get(pid))
    before = tp._own_cpu_seconds()
    tp.count_as_own(4242)
    assert tp._own_cpu_seconds() - before == pytest.approx(1.5, abs=0.05)
    del cpu[4242]  # the child exited and was reaped
    tp._own_cpu_seconds()
    assert tp._own_children == set()


def test_child_cpu_is_read_from_proc():
    """A real child: its /proc CPU time is read while it lives, None once it is reaped."""
    import subprocess
    import sys
    from pathlib import Path

    if not Path("/proc/self/stat").exists():
        pytest.skip("no /proc")
    child = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time\nt = time.process_time()\n"
            "while time.process_time() - t < 0.3: pass\ninput()",
        ],
        stdin=subprocess.PIPE,
    )
    try:
        import time

        deadline = time.monotonic() + 30.0
        while (tp._child_cpu_seconds(child.pid) or 0.0) < 0.25 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert tp._child_cpu_seconds(child.pid) >= 0.25
    finally:
        child.communicate(b"\n")
    assert tp._child_cpu_seconds(child.pid) is None


def test_a_primed_estimator_gives_its_first_estimate_after_a_short_interval(fake_machine):
    """The first estimate comes after FIRST_INTERVAL_S (not the 0.5 s of later ones): the
    run's first decision is measured, not taken from a load average of runs that ended."""
    estimator = tp.OtherProcessLoad()
    estimator.prime()
    fake_machine(tp.FIRST_INTERVAL_S / 2, busy_cores=1.0, own_cores=1.0)
    assert estimator() is None  # too short yet
    fake_machine(tp.FIRST_INTERVAL_S, busy_cores=1.0, own_cores=1.0)
    assert estimator() == pytest.approx(0.0)
    fake_machine(0.1, busy_cores=2.0, own_cores=1.0)  # later ones wait SAMPLE_INTERVAL_S
    assert estimator() == pytest.approx(0.0)
    fake_machine(tp.SAMPLE_INTERVAL_S, busy_cores=2.0, own_cores=1.0)
    assert estimator() == pytest.approx(1.0)


def test_the_module_primes_its_estimator_at_import():
    import subprocess
    import sys

    code = "from pfdem import thread_policy as tp; print(tp.other_process_load._sample is not None)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "True"


def test_allowed_cores_is_the_affinity_mask_not_the_load(monkeypatch):
    import os

    monkeypatch.setattr(tp, "free_cores", lambda: 0.0)  # a saturated machine
    if hasattr(os, "sched_getaffinity"):
        assert tp.allowed_cores() == len(os.sched_getaffinity(0))
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {3})
        assert tp.allowed_cores() == 1
    monkeypatch.delattr(os, "sched_getaffinity", raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 6)
    assert tp.allowed_cores() == 6
