"""Where campaign cases run: a local process pool or Dask distributed, behind one interface.

An :class:`Executor` takes a picklable callable and one argument and returns a
:class:`concurrent.futures.Future`. If the process running the call dies (killed, out of
memory, ``os._exit``) the future raises :class:`WorkerLostError`; any exception raised by the
callable itself is re-raised by the future as is. The campaign engine turns both into case
records, so neither stops a campaign.

* :class:`ProcessPoolExecutor` -- the default. ``spawn`` start method (no fork of a parent
  that may hold threads or numba state); each worker sets ``NUMBA_NUM_THREADS``,
  ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` to
  ``cores // workers`` in its initializer, before the case imports numpy or numba. When a
  worker dies the pool is broken: every case in flight on it fails with the same
  :attr:`WorkerLostError.incident`, and the pool is restarted for the next submission.
* :class:`DaskExecutor` -- a ``distributed.LocalCluster`` (``n_workers`` processes, one
  thread each) or an existing cluster (``scheduler`` address, e.g. a dask-jobqueue
  ``SLURMCluster``). Dask's default ``MALLOC_TRIM_THRESHOLD_=65536`` in
  ``distributed.nanny.pre-spawn-environ`` makes NumPy temporaries 2-8x slower, so it is
  removed from the config (and from this process's environment, for the executor's life)
  before the cluster starts; an existing cluster is checked and a warning logged if its
  workers still carry it. A worker killed mid-case is restarted by its nanny; the case fails
  with :class:`WorkerLostError` once the scheduler gives up on it
  (``distributed.scheduler.allowed-failures``, set to 0 for the local cluster so a case that
  kills its worker is not re-run).
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import logging
import os
import signal
import sys
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from types import TracebackType
from typing import Any

from pfdem.thread_policy import allowed_cores

log = logging.getLogger(__name__)

THREAD_ENV_VARS = (
    "NUMBA_NUM_THREADS",
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
)
EXECUTORS = ("process", "dask")


class WorkerLostError(RuntimeError):
    """The process running a case died before returning.

    Attributes
    ----------
    incident : cases that fail with the same incident were lost in the same event (a broken
        process pool takes every case in flight with it); the engine re-runs those one at a
        time to find the one that killed its worker.
    """

    def __init__(self, message: str, incident: int) -> None:
        super().__init__(message)
        self.incident = incident


def threads_for(n_workers: int, cores: int | None = None) -> int:
    """Threads per worker so that workers x threads fills the cores: ``max(1, cores // n)``."""
    return max(1, (cores or allowed_cores()) // max(1, n_workers))


class Executor(ABC):
    """Runs ``fn(arg)`` calls somewhere and hands back futures."""

    #: Largest number of cases the engine keeps in flight; ``None``: submit them all.
    max_in_flight: int | None
    #: Whether one worker death fails every case in flight (a broken process pool).
    lost_together: bool

    @abstractmethod
    def submit(self, fn: Callable[[Any], Any], arg: Any, *, key: str = "") -> cf.Future[Any]:
        """Start ``fn(arg)``; ``key`` names the call (for dashboards and logs)."""

    @abstractmethod
    def close(self) -> None:
        """Stop the workers (waits for nothing that was not already returned)."""

    def abort(self) -> None:
        """Stop now, ending the cases in flight (on interrupt); default: :meth:`close`."""
        self.close()

    @property
    @abstractmethod
    def description(self) -> str:
        """One line saying where cases run (recorded in each case's status)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _watch_parent(parent_pid: int, interval_s: float = 0.5) -> None:
    """End this worker process as soon as its parent is gone (killed campaign)."""
    while os.getppid() == parent_pid:
        time.sleep(interval_s)
    os._exit(1)


def _init_worker(threads: int, parent_pid: int) -> None:
    """Process-pool initializer: cap the thread pools before numpy/numba are imported.

    Also: ignore SIGINT (a Ctrl-C in the terminal reaches the whole process group; the parent
    decides, and stops the workers itself), and watch the parent: a worker whose parent died
    (``kill -9`` of ``pfdem sweep``) exits instead of finishing its case for no one.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    numba = sys.modules.get("numba")
    for name in THREAD_ENV_VARS:
        os.environ[name] = str(threads)
    if numba is not None:
        # A main module imported by spawn (the ``pfdem`` script) loaded numba before this
        # initializer: its pool size is fixed, and numba re-reads the environment at every
        # compilation, refusing a NUMBA_NUM_THREADS that differs from the launched pool. Keep
        # the variable at the pool's size and cap the threads in use instead.
        os.environ["NUMBA_NUM_THREADS"] = str(numba.config.NUMBA_NUM_THREADS)
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


class ProcessPoolExecutor(Executor):
    """Cases in a local pool of ``n_workers`` spawned processes.

    Parameters
    ----------
    n_workers : number of worker processes; default: the available cores
    threads_per_worker : numba/BLAS threads in each worker; default ``cores // n_workers``
    start_method : ``"spawn"`` (default) or ``"forkserver"``
    """

    def __init__(
        self,
        n_workers: int | None = None,
        *,
        threads_per_worker: int | None = None,
        start_method: str = "spawn",
    ) -> None:
        if start_method not in ("spawn", "forkserver"):
            raise ValueError(f"start_method must be 'spawn' or 'forkserver', got {start_method!r}")
        self.n_workers = n_workers or allowed_cores()
        if self.n_workers < 1:
            raise ValueError(f"n_workers must be >= 1, got {self.n_workers}")
        self.threads_per_worker = threads_per_worker or threads_for(self.n_workers)
        self.max_in_flight = self.n_workers
        self.lost_together = True
        self._start_method = start_method
        self._pool: cf.ProcessPoolExecutor | None = None
        self._generation = 0
        self._lock = threading.Lock()

    @property
    def description(self) -> str:
        return (
            f"process pool: {self.n_workers} workers x {self.threads_per_worker} threads "
            f"({self._start_method})"
        )

    def _current_pool(self) -> tuple[cf.ProcessPoolExecutor, int]:
        import multiprocessing

        with self._lock:
            if self._pool is None:
                self._pool = cf.ProcessPoolExecutor(
                    max_workers=self.n_workers,
                    mp_context=multiprocessing.get_context(self._start_method),
                    initializer=_init_worker,
                    initargs=(self.threads_per_worker, os.getpid()),
                )
            return self._pool, self._generation

    def _discard(self, generation: int) -> None:
        """Drop a broken pool once; the next submission starts a fresh one."""
        with self._lock:
            if generation != self._generation or self._pool is None:
                return
            pool, self._pool = self._pool, None
            self._generation += 1
        log.warning("a worker process died; restarting the process pool")
        pool.shutdown(wait=False, cancel_futures=True)

    def submit(self, fn: Callable[[Any], Any], arg: Any, *, key: str = "") -> cf.Future[Any]:
        outer: cf.Future[Any] = cf.Future()
        for _ in range(2):
            pool, generation = self._current_pool()
            try:
                inner = pool.submit(fn, arg)
                break
            except BrokenProcessPool:
                self._discard(generation)
        else:  # pragma: no cover - a fresh pool broke before accepting work
            raise RuntimeError("could not start a process pool")

        def relay(done: cf.Future[Any]) -> None:
            try:
                outer.set_result(done.result())
            except BrokenProcessPool:
                self._discard(generation)
                outer.set_exception(
                    WorkerLostError(
                        "the worker process died while this case was in flight (killed by a "
                        "signal, out of memory, or exited)",
                        incident=generation,
                    )
                )
            except BaseException as exc:
                outer.set_exception(exc)

        inner.add_done_callback(relay)
        return outer

    def close(self) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Kill the worker processes (cases in flight end) and drop the pool."""
        with self._lock:
            pool, self._pool = self._pool, None
            self._generation += 1
        if pool is None:
            return
        processes = list(getattr(pool, "_processes", {}).values())  # no public handle in 3.11
        for process in processes:
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.join(timeout=10)


_dask_incidents = itertools.count()


class DaskExecutor(Executor):
    """Cases on Dask distributed: a new ``LocalCluster`` or an existing scheduler.

    Parameters
    ----------
    n_workers : worker processes of the local cluster (default: the available cores);
        ignored with ``scheduler``
    scheduler : address of an existing scheduler (``tcp://host:8786``), or a
        ``distributed.Client`` / cluster object to use as is
    threads_per_worker : numba/BLAS threads per worker of the local cluster; default
        ``cores // n_workers``. Each worker runs one case at a time.
    allowed_failures : worker deaths a case may cause before it is failed (local cluster)
    """

    def __init__(
        self,
        n_workers: int | None = None,
        *,
        scheduler: Any = None,
        threads_per_worker: int | None = None,
        allowed_failures: int = 0,
    ) -> None:
        import dask
        from distributed import Client, LocalCluster

        self._cluster: Any = None
        self._env_saved: dict[str, str | None] = {}
        self._futures: dict[str, Any] = {}
        self._lock = threading.Lock()
        if scheduler is not None:
            self._client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
            self._own_client = not isinstance(scheduler, Client)
            self.n_workers = len(self._client.scheduler_info().get("workers", {}))
            self.threads_per_worker = 0
            address = self._client.scheduler_info().get("address", scheduler)
            self._where = f"dask cluster at {address}"
            self._check_malloc_trim()
        else:
            self.n_workers = n_workers or allowed_cores()
            self.threads_per_worker = threads_per_worker or threads_for(self.n_workers)
            threads = str(self.threads_per_worker)
            environ = "distributed.nanny.pre-spawn-environ"
            config: dict[str, Any] = {f"{environ}.MALLOC_TRIM_THRESHOLD_": None}
            config.update({f"{environ}.{name}": threads for name in THREAD_ENV_VARS})
            config["distributed.scheduler.allowed-failures"] = allowed_failures
            # One case per worker: nothing waits on a worker where a crash would count against it.
            config["distributed.scheduler.worker-saturation"] = 1.0
            # The nanny spawns (and re-spawns) workers with this process's environment:
            # keep MALLOC_TRIM_THRESHOLD_ out of it while the cluster lives.
            watched = ("MALLOC_TRIM_THRESHOLD_", *THREAD_ENV_VARS, "PYTHONHASHSEED")
            self._env_saved = {name: os.environ.get(name) for name in watched}
            os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
            self._config = dask.config.set(config)
            self._config.__enter__()
            try:
                self._cluster = LocalCluster(
                    n_workers=self.n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
                self._client = Client(self._cluster)
            except BaseException:
                self._restore()
                raise
            self._own_client = True
            self._where = (
                f"dask LocalCluster: {self.n_workers} workers x {self.threads_per_worker} threads"
            )
        # A Dask cluster schedules (and may scale) on its own; the engine submits every case.
        self.max_in_flight = None
        self.lost_together = False

    @property
    def description(self) -> str:
        return self._where

    @property
    def client(self) -> Any:
        """The ``distributed.Client`` in use."""
        return self._client

    def _check_malloc_trim(self) -> None:
        try:
            found = self._client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_")
        except Exception:  # pragma: no cover - diagnostics only
            return
        bad = sorted(w for w, v in found.items() if v is not None)
        if bad:
            log.warning(
                "%d Dask worker(s) run with MALLOC_TRIM_THRESHOLD_ set, which slows NumPy 2-8x; "
                "start them with distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_ "
                "removed (docs/campaigns.md)",
                len(bad),
            )

    def submit(self, fn: Callable[[Any], Any], arg: Any, *, key: str = "") -> cf.Future[Any]:
        from distributed import KilledWorker

        outer: cf.Future[Any] = cf.Future()
        incident = next(_dask_incidents)
        task_key = f"pfdem-case-{key}-{incident}"
        future = self._client.submit(fn, arg, key=task_key, pure=False)
        with self._lock:
            self._futures[task_key] = future  # a dropped dask future would cancel its task

        def relay(done: Any) -> None:
            with self._lock:
                self._futures.pop(task_key, None)
            try:
                outer.set_result(done.result())
            except KilledWorker as exc:
                outer.set_exception(
                    WorkerLostError(
                        f"the Dask worker running this case died: {exc}", incident=incident
                    )
                )
            except BaseException as exc:
                outer.set_exception(exc)

        future.add_done_callback(relay)
        return outer

    def _restore(self) -> None:
        if self._env_saved:
            for name, value in self._env_saved.items():
                if value is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = value
            self._env_saved = {}
            self._config.__exit__(None, None, None)

    def close(self) -> None:
        with self._lock:
            pending = list(self._futures.values())
            self._futures.clear()
        for future in pending:
            future.cancel()
        if self._own_client:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
        self._restore()


def make_executor(
    kind: str = "process",
    *,
    n_workers: int | None = None,
    scheduler: str | None = None,
    threads_per_worker: int | None = None,
) -> Executor:
    """Executor by name (``"process"`` or ``"dask"``); a ``scheduler`` address implies Dask."""
    if scheduler is not None or kind == "dask":
        return DaskExecutor(n_workers, scheduler=scheduler, threads_per_worker=threads_per_worker)
    if kind == "process":
        return ProcessPoolExecutor(n_workers, threads_per_worker=threads_per_worker)
    raise ValueError(f"unknown executor {kind!r}; valid: {', '.join(EXECUTORS)}")
