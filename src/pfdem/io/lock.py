"""An OS file lock on a run folder, held while a run writes it.

``with RunFolderLock(path):`` takes an exclusive ``flock`` on ``path/.pfdem.lock`` without
waiting; if another process holds it, :class:`RunFolderBusyError` names that process (its pid,
host and start time are written in the lock file). The operating system releases the lock on
any exit of the holder, ``kill -9`` included; a clean exit also removes the lock file.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import os
import platform
from pathlib import Path
from types import TracebackType

LOCK_FILE = ".pfdem.lock"


class RunFolderError(ValueError):
    """A run folder cannot be used as asked (occupied, locked, missing or not a folder)."""


class RunFolderBusyError(RunFolderError):
    """Another process holds the run folder's lock."""


class RunFolderLock:
    """Exclusive, non-blocking lock on the run folder ``path`` (created if missing)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.lock_path = self.path / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> None:
        if self.path.exists() and not self.path.is_dir():
            raise RunFolderError(f"{self.path} exists and is not a folder")
        self.path.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_holder(fd)
                os.close(fd)
                raise RunFolderBusyError(
                    f"{self.path} is being written by another pfdem run ({holder}); wait for "
                    "it to finish, stop it, or choose another folder"
                ) from None
            # The previous holder may have removed the file between our open and flock:
            # then we locked an unlinked inode and must start again on the new file.
            try:
                same = os.fstat(fd).st_ino == os.stat(self.lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {platform.node()} since {started}\n".encode())
        self._fd = fd

    def release(self) -> None:
        if self._fd is None:
            return
        self.lock_path.unlink(missing_ok=True)
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> RunFolderLock:
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


def _read_holder(fd: int) -> str:
    os.lseek(fd, 0, os.SEEK_SET)
    text = os.read(fd, 200).decode("utf-8", "replace").strip()
    return text or "pid unknown"
