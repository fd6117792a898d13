"""File writes in one background thread, in the order they were asked for.

A run's snapshots and checkpoints are written atomically (write beside, fsync, rename:
:mod:`pfdem.io.atomic`); the fsync and rename wait on the disk (~10 ms each on the
development machine, 40 % of the main job's stepping time). :class:`BackgroundWrites` hands
each write to one worker thread, so the stepping goes on while the disk catches up. The
caller passes data that no later step changes (copies); the writes run one at a time in
submission order, so a checkpoint is never older than the series written before it. A
failed write re-raises in the caller at the next :meth:`submit` or at :meth:`wait`.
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

    def submit(self, fn: Callable[..., Any], *args: Any) -> None:
        """Queue a write; first re-raise the error of any earlier write that failed."""
        while self._pending and self._pending[0].done():
            self._pending.popleft().result()
        if self._pool is None:
            self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="pfdem-writes")
        self._pending.append(self._pool.submit(fn, *args))

    def wait(self) -> None:
        """Block until every queued write is on disk; re-raise the first failure."""
        error: BaseException | None = None
        while self._pending:
            try:
                self._pending.popleft().result()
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
