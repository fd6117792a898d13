"""File writes in one background thread, in the order they were asked for.

A run's snapshots and checkpoints are written atomically (write beside, fsync, rename:
:mod:`pfdem.io.atomic`); the fsync and rename wait on the disk (~10 ms each on the
development machine, 40 % of the main job's stepping time). :class:`BackgroundWrites` hands
each write to one worker thread, so the stepping goes on while the disk catches up. The
caller passes data that no later step changes (copies); the writes run one at a time in
submission order, so a checkpoint is never older than the series written before it. A
failed write re-raises in the caller at the next :meth:`submit` or at :meth:`wait`.

A write that replaces a whole file (the checkpoint, series.csv) is submitted with a ``key``:
when the next write of that key is queued before the worker has started the previous one,
the previous one is dropped, since its file would be overwritten anyway. The folder ends the
same; a worker that falls behind the stepping (the fsyncs of the main job's 21 checkpoints,
series rewrites and 11 snapshots took longer than its 0.8 s of stepping on the development
machine) then writes the newest state instead of working through a backlog, so the run waits
less for its files at the end and the checkpoint on disk is never older than that backlog.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
from collections import deque
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class BackgroundWrites:
    """One writer thread; ``submit(fn, *args)`` queues ``fn(*args)``."""

    def __init__(self) -> None:
        self._pool: cf.ThreadPoolExecutor | None = None
        self._pending: deque[cf.Future[Any]] = deque()
        self._latest: dict[str, cf.Future[Any]] = {}
        self.dropped = 0
        """Writes dropped because a later write of their key was queued before they started."""

    def submit(self, fn: Callable[..., Any], *args: Any, key: str | None = None) -> None:
        """Queue a write; first re-raise the error of any earlier write that failed. With
        ``key`` (the file it replaces), a write of that key still waiting is dropped."""
        while self._pending and self._pending[0].done():
            _result(self._pending.popleft())
        if self._pool is None:
            self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="pfdem-writes")
        if key is not None:
            earlier = self._latest.get(key)
            if earlier is not None and earlier.cancel():
                self.dropped += 1
        future = self._pool.submit(fn, *args)
        if key is not None:
            self._latest[key] = future
        self._pending.append(future)

    def wait(self) -> None:
        """Block until every queued write is on disk; re-raise the first failure."""
        error: BaseException | None = None
        while self._pending:
            try:
                _result(self._pending.popleft())
            except Exception as exc:  # the rest are still waited for
                error = error or exc
        if error is not None:
            raise error

    def wait_quietly(self) -> None:
        """:meth:`wait`, logging a failed write instead of raising (the caller is already
        handling another error)."""
        try:
            self.wait()
        except Exception:
            log.exception("a background write failed")

    def close(self) -> None:
        """Wait for the queued writes (re-raising a failure) and stop the thread."""
        try:
            self.wait()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None


def _result(future: cf.Future[Any]) -> None:
    """Re-raise the error of a finished write (a dropped one has none)."""
    if not future.cancelled():
        future.result()
