"""An exclusive lock on a directory while one hexdrake process writes in it (a training, a campaign, an evaluation).

The lock is a `flock` on the directory itself (no lock file: the kernel drops it when the process ends, however
it ends), so a second process that would write into the same directory is refused at once.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from hexdrake.common.config import ConfigError
from hexdrake.common.files import make_dirs_undoably, remove_created


class DirectoryBusy(ConfigError):
    """Another process holds the directory's lock (a ConfigError: the commands exit 2 on it)."""


class DirectoryLock:
    """`lock()` / `unlock()`, or `with DirectoryLock(path).held():`, on an existing directory."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._fd: int | None = None

    def lock(self) -> None:
        fd = os.open(self.path, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as exc:
            os.close(fd)
            raise DirectoryBusy(
                f"{self.path}: another hexdrake process (a training, campaign or evaluation) is "
                "running in this directory (it holds the directory's lock); wait for it or "
                "choose another --out"
            ) from exc
        self._fd = fd

    def unlock(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._fd, fcntl.LOCK_UN)
                os.close(self._fd)
            self._fd = None

    @contextlib.contextmanager
    def held(self) -> Iterator[DirectoryLock]:
        self.lock()
        try:
            yield self
        finally:
            self.unlock()


@contextlib.contextmanager
def writing_into(path: str | Path) -> Iterator[Path]:
    """Creates `path` (and its missing parents) and holds its lock for the block. A refused lock (DirectoryBusy)
    removes the directories this call created, so a refused process leaves nothing behind."""
    path = Path(path)
    created = make_dirs_undoably(path)
    lock = DirectoryLock(path)
    try:
        lock.lock()
    except DirectoryBusy:
        remove_created(created)
        raise
    try:
        yield path
    finally:
        lock.unlock()
