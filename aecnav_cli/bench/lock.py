"""One writer per results folder: a lock held for the length of a run or a resume.

The lock is ``DIR/.aecnav.lock``, a small JSON file naming its holder (pid, host, start time). Where
the OS has ``fcntl`` (Linux, macOS) the file is also ``flock``-ed: the kernel drops that lock the
moment its process dies, however it dies, so a stale file never blocks. Elsewhere the holder's pid is
checked: a lock of a process that no longer exists on this host is taken over. The file is removed
when the run ends. It is opened with ``O_NOFOLLOW``: a symbolic link planted at its name is refused
in one line, never written through.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import socket
from pathlib import Path
from typing import Any

from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import open_nofollow, read_text_nofollow

LOCK_FILE = ".aecnav.lock"

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]


class FolderLocked(AecnavError):
    """Another run holds the results folder."""


def _holder_text(info: dict[str, Any]) -> str:
    return f"pid {info.get('pid', '?')} on {info.get('host', '?')}, started {info.get('started', '?')}"


def _read_info(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(read_text_nofollow(path, 4096))
    except (OSError, ValueError, AecnavError):
        return {}
    return data if isinstance(data, dict) else {}


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists, owned by someone else (or the OS cannot say): assume alive
    return True


class FolderLock:
    """``with FolderLock(dir): ...`` holds ``dir``'s lock or raises :class:`FolderLocked` naming the holder."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> "FolderLock":
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}
        for _ in range(10):  # a holder may remove the file between our open and our flock: retry
            fd = self._open()
            if fd is None:
                continue
            self._fd = fd
            try:
                os.ftruncate(fd, 0)
                os.write(fd, (json.dumps(info) + "\n").encode("utf-8"))
                os.fsync(fd)
            except OSError:  # a full disk: no lock left behind
                self.release()
                raise
            return self
        raise FolderLocked(f"{self.folder}: could not take the results folder's lock ({self.path}); try again")

    def _open(self) -> int | None:
        """An open, locked descriptor of the lock file, None to retry, or FolderLocked."""
        if fcntl is None:
            return self._open_without_flock()
        fd = open_nofollow(self.path, os.O_RDWR | os.O_CREAT)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise self._refusal(_read_info(self.path)) from None
        try:
            same = os.fstat(fd).st_ino == os.lstat(self.path).st_ino
        except FileNotFoundError:
            same = False
        if not same:  # we locked a file its holder had just removed
            os.close(fd)
            return None
        return fd

    def _open_without_flock(self) -> int | None:
        try:
            return open_nofollow(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL)
        except FileExistsError:
            info = _read_info(self.path)
            pid = info.get("pid")
            if info.get("host") == socket.gethostname() and isinstance(pid, int) and not _pid_alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.path)  # a dead process's lock
                return None
            raise self._refusal(info) from None

    def _refusal(self, info: dict[str, Any]) -> FolderLocked:
        return FolderLocked(
            f"{self.folder} is in use by another run ({_holder_text(info)}); wait for it to finish or stop it, "
            "or choose another --out"
        )

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)  # first, while still locked: a waiter then sees a new inode and retries
        with contextlib.suppress(OSError):
            os.close(self._fd)
        self._fd = None

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc: Any) -> None:
        self.release()
