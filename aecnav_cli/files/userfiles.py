"""Files the user keeps (results, recordings, pictures): written whole or not at all, with the
usual file mode. One place for both, so every writer behaves the same. Imports the standard library only."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def _read_umask() -> int:
    """The process umask without setting it (os.umask sets it, which races with other threads)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    return 0o022


USER_FILE_MODE = 0o666 & ~_read_umask()
"""The mode ``open()`` would give a new file; mkstemp's 0600 is reset to it before a rename."""


def make_user_file(path: str | Path) -> None:
    """Give a temporary file (mkstemp makes 0600) the mode of an ordinary user file."""
    os.chmod(path, USER_FILE_MODE)


def atomic_write_bytes(path: Path, data: bytes, *, fsync: bool = True) -> None:
    """Write ``data`` to a temporary file beside ``path``, then ``os.replace`` it into place.

    fsync: flush to disk before the rename (results); off where many small files are written per
    episode and a torn one is rewritten anyway (step-log arrays).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        make_user_file(tmp)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """``atomic_write_bytes`` of UTF-8 text (with fsync)."""
    atomic_write_bytes(path, text.encode("utf-8"))
