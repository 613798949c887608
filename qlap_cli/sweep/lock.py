"""One writer per results folder: an exclusive lock on ``<out>/.qlap.lock``.

The operating system holds the lock for the process (POSIX record locks on Unix, a locked byte
on Windows) and drops it when the process ends however it ends, kill -9 included, so a stale
lock never blocks a rerun. Forked workers do not inherit a POSIX record lock. The file keeps the
holder's pid, for the message a second writer gets.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from qlap_cli.errors import QlapError

LOCK_FILE = ".qlap.lock"

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]
    import msvcrt


class FolderBusy(QlapError):
    """Another process holds the folder's lock."""


class FolderLock:
    """``with FolderLock(out_dir):`` holds the folder for this process, or raises
    :class:`FolderBusy` naming the holder (``wait=True`` blocks until it is free instead)."""

    def __init__(self, directory: Path, *, wait: bool = False, on_wait=None) -> None:
        self.directory = Path(directory)
        self.path = self.directory / LOCK_FILE
        self.wait = wait
        self.on_wait = on_wait  # told the holder's pid before waiting
        self._fd: int | None = None

    def holder(self) -> str:
        try:
            return self.path.read_text(encoding="utf-8").strip() or "unknown"
        except OSError:
            return "unknown"

    def acquire(self) -> FolderLock:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise QlapError(
                f"--out {self.directory}: cannot create {LOCK_FILE} there ({err.strerror}); "
                f"choose a folder you can write to"
            ) from None
        try:
            if not _try_lock(fd):
                holder = self.holder()
                if not self.wait:
                    raise FolderBusy(
                        f"--out {self.directory}: another qlap process (pid {holder}) is writing "
                        f"there; wait for it to finish, pass --wait to queue behind it, or "
                        f"choose another --out"
                    )
                if self.on_wait is not None:
                    self.on_wait(holder)
                _lock(fd)
            os.ftruncate(fd, 0)
            os.lseek(fd, 0, os.SEEK_SET)
            os.write(fd, f"{os.getpid()}\n".encode())
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing drops the lock
            self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def _try_lock(fd: int) -> bool:
    try:
        if fcntl is not None:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        else:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
    except OSError:
        return False
    return True


def _lock(fd: int) -> None:
    if fcntl is not None:
        fcntl.lockf(fd, fcntl.LOCK_EX)
    else:
        while not _try_lock(fd):  # msvcrt's blocking mode gives up after 10 s
            time.sleep(0.5)
