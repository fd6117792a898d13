"""Threads of the parallel numba kernels: from the size of the work and the cores that other
processes leave free.

On a shared machine threads that wait for a core make a parallel kernel slower than one thread
(2-3× measured with 2 cores shared by 5 processes: every parallel region waits for its slowest
thread). The policy therefore runs a kernel serially below a size threshold (thread start-up
costs more than it saves) and above it with the cores the *other* processes leave free.

Free cores are measured, where ``/proc/stat`` exists (Linux), as ``cores - (busy - own) / Δt``
over the last interval of at least :data:`SAMPLE_INTERVAL_S`: ``busy`` the machine's busy CPU
time (user, nice, system, irq, softirq, steal), ``own`` this process's CPU time
(``os.times``, with its reaped children and the live helper processes registered by
:func:`count_as_own`, e.g. the run's figure process), so this process's own threads and
helpers never count against it. The 1-minute load
average cannot tell them apart: it counts this process's runnable threads too, so a process
running two threads alone on two cores reads a load of 2 and the estimate ``cores - load + 1``
drops it to one thread a minute later, and back when the load has decayed. That estimate is the
fallback before the first interval, after a pause longer than :data:`STALE_AFTER_S`, and where
``/proc/stat`` does not exist.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager

PARALLEL_MIN_CELLS = 100_000
"""Grids smaller than this run the serial kernels: thread start-up would cost more than it saves."""

SAMPLE_INTERVAL_S = 0.5
"""``/proc/stat`` is read at most this often; the estimate is that of the last interval."""

FIRST_INTERVAL_S = 0.05
"""The first estimate of a process may come from an interval this short (its first sample
is taken when this module is imported, at the start of ``pfdem``): a run's first kernel-thread
decisions fall on it instead of on the 1-minute load average, which still counts the runs
that have just ended. It was made for the figure-process decision (back to back, the main job
read a load of 1.3 on an idle machine and drew its figures itself: 0.7 s against 0.27 s),
which now follows :func:`allowed_cores` and reads no load at all."""

STALE_AFTER_S = 10.0
"""A sample older than this is not used (the load it measured is history)."""

SPARE_CORE_MARGIN = 0.25
"""Threads are ``floor(free + margin)``: on two cores, two threads only while the other
processes use at most a quarter of a core."""

_PROC_STAT = "/proc/stat"


def _busy_cpu_seconds() -> float | None:
    """Busy CPU time of the whole machine [s] (all cores), or None without ``/proc/stat``."""
    try:
        with open(_PROC_STAT, encoding="ascii") as stat:
            fields = stat.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu" or len(fields) < 9:
        return None
    # user nice system idle iowait irq softirq steal: all but idle and iowait are busy
    ticks = [int(v) for v in fields[1:9]]
    busy = ticks[0] + ticks[1] + ticks[2] + ticks[5] + ticks[6] + ticks[7]
    return busy / os.sysconf("SC_CLK_TCK")


_own_children: set[int] = set()
"""Child processes whose CPU time counts as this process's own (:func:`count_as_own`)."""


def count_as_own(pid: int) -> None:
    """Count the CPU time of the child process ``pid`` (a helper of this run: the figure
    process) as this process's own, so that its work (matplotlib's import while the run
    steps) does not read as another process's load and make the run give up the second core
    that the child itself was started for. Forgotten once the child is gone."""
    _own_children.add(pid)


def _child_cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of the live (or not yet reaped) process ``pid`` [s], from
    ``/proc/<pid>/stat`` (fields 14 and 15); None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _own_cpu_seconds() -> float:
    """This process's CPU time, its reaped children's (``os.times``), and that of the live
    children registered by :func:`count_as_own` [s]. A registered child's time moves from
    ``/proc`` to ``children_*`` when it is reaped, so the sum stays continuous."""
    times = os.times()
    own = times.user + times.system + times.children_user + times.children_system
    for pid in list(_own_children):
        cpu = _child_cpu_seconds(pid)
        if cpu is None:
            _own_children.discard(pid)
        else:
            own += cpu
    return own


class OtherProcessLoad:
    """Cores used by other processes over the last interval (see the module docstring).

    Calling it returns the estimate in cores, or None while none is available (no
    ``/proc/stat``, no recent sample). Cheap between samples (one clock read).
    """

    def __init__(self) -> None:
        self._sample: tuple[float, float, float] | None = None
        self._estimate: float | None = None

    def prime(self) -> None:
        """Take a first sample (no estimate yet) if none has been taken."""
        if self._sample is None:
            self()  # with no earlier sample, a call only samples

    def __call__(self) -> float | None:
        now = time.monotonic()
        sample = self._sample
        if sample is not None:
            # the last interval's estimate until the next is due; the first one as soon as
            # its interval is FIRST_INTERVAL_S long (ticks are 10 ms: ± 0.2 cores at 0.05 s)
            wait = SAMPLE_INTERVAL_S if self._estimate is not None else FIRST_INTERVAL_S
            if now - sample[0] < wait:
                return self._estimate
        busy = _busy_cpu_seconds()
        if busy is None:
            return None
        own = _own_cpu_seconds()
        if sample is not None and now - sample[0] <= STALE_AFTER_S:
            span = now - sample[0]
            self._estimate = max(0.0, ((busy - sample[1]) - (own - sample[2])) / span)
        else:
            self._estimate = None
        self._sample = (now, busy, own)
        return self._estimate


other_process_load = OtherProcessLoad()
"""The process-wide estimator used by :func:`parallel_threads`; primed when this module is
imported (:data:`FIRST_INTERVAL_S`)."""
other_process_load.prime()


def free_cores() -> float:
    """Cores not used by other processes: measured (``/proc/stat``), else from the 1-minute
    load average, which counts this process's running thread (``cpu_count - load + 1``)."""
    cores = os.cpu_count() or 1
    others = other_process_load()
    if others is None:
        return float(cores - os.getloadavg()[0] + 1.0)
    return cores - others


def allowed_cores() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one, else the core
    count), whatever other processes do: the rule for the run's figure process and its second
    drawer. Unlike a parallel kernel, whose threads wait for the slowest one, an independent
    process loses nothing to a busy machine but its fair share, and the figures drawn beside
    the run beat drawing them after it at every load measured on two cores, none, one core
    busy, two busy loops (docs/performance.md, "The figure process at any load"); on one
    allowed core they only add the child's start-up."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def usable_cores() -> int:
    """Whole cores this process may use: ``floor(free + SPARE_CORE_MARGIN)`` of
    :func:`free_cores` (the rule for kernel threads; the run's figure process follows
    :func:`allowed_cores`)."""
    return math.floor(free_cores() + SPARE_CORE_MARGIN)


def parallel_threads(n_items: int, min_items: int = PARALLEL_MIN_CELLS) -> int:
    """Threads for a parallel kernel over ``n_items`` (cells, contact pairs): 1 below
    ``min_items``, else :func:`usable_cores`, at most numba's pool and the core count and at
    least 1.

    ``pfdem bench --only allen_cahn_step`` and ``--only dem_step`` time this choice against
    one thread.
    """
    if n_items < min_items:
        return 1
    import numba  # here, not at the top: the run's first check of free cores comes before it

    cores = os.cpu_count() or 1
    return max(1, min(int(numba.config.NUMBA_NUM_THREADS), cores, usable_cores()))


@contextmanager
def kernel_threads(n_items: int, min_items: int = PARALLEL_MIN_CELLS) -> Iterator[int]:
    """Run the block's numba kernels with :func:`parallel_threads` threads (never more than
    numba's current setting), then restore; yields the count, so a caller can pick a serial
    kernel when it is 1."""
    import numba

    previous = numba.get_num_threads()
    chosen = min(parallel_threads(n_items, min_items), previous)
    if chosen != previous:
        numba.set_num_threads(chosen)
    try:
        yield chosen
    finally:
        if chosen != previous:
            numba.set_num_threads(previous)
