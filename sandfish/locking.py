"""Advisory file locks, so that processes sharing a store never compute one result twice.

:class:`FileLock` holds an exclusive ``fcntl.flock`` on a lock file (``<result>.lock``). The
stale-lock rule is the kernel's: a lock belongs to an open file, so it is released the moment
its process exits, however it exits (SIGKILL included); the lock file a killed process leaves
behind is free and the next process takes it at once. The file holds the holder's pid and host
for messages. A released lock removes its file; taking a lock checks that the file locked is
still the one at the path (another process may have removed it meanwhile), so two processes
never both hold one path.

POSIX only (``fcntl``); on network file systems without ``flock`` support the lock is only
as good as the file system's.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import time
from pathlib import Path

__all__ = ["FileLock"]


class FileLock:
    """An exclusive lock on ``path`` (created if missing), held until :meth:`release`."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def _try_once(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return False
        except BaseException:
            os.close(fd)
            raise
        try:
            same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
        except FileNotFoundError:  # removed by its last holder between open and flock
            same = False
        if not same:
            os.close(fd)
            return False
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
        self._fd = fd
        return True

    def acquire(self, timeout: float = 0.0, poll_s: float = 0.05) -> bool:
        """Take the lock; wait up to ``timeout`` seconds (0: one try). True if taken."""
        if self._fd is not None:
            raise RuntimeError(f"lock {self.path} is already held by this object")
        deadline = time.monotonic() + timeout
        while True:
            if self._try_once():
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(poll_s)

    def holder(self) -> str:
        """Who holds the lock, as its file says ("" if unknown)."""
        try:
            return self.path.read_text().strip()
        except (OSError, UnicodeDecodeError):
            return ""

    def release(self) -> None:
        """Remove the lock file and release the lock (no-op if not held)."""
        if self._fd is None:
            return
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)
        os.close(self._fd)
        self._fd = None

    def __enter__(self):
        self.acquire(timeout=float("inf"))
        return self

    def __exit__(self, *exc):
        self.release()
        return False
