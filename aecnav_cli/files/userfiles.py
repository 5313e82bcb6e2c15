"""Files the user keeps (results, recordings, pictures): written whole or not at all, with the
usual file mode, and never through a symbolic link planted where a results file belongs. One place
for all of it, so every writer behaves the same. Imports the standard library (and aecnav's errors) only."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from aecnav_cli.errors import AecnavError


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


# --------------------------------------------------------------------------------------------
# Links where a results file belongs
# --------------------------------------------------------------------------------------------

O_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
"""Open flag that refuses a symlink as the last path component (0 where the OS has none: Windows)."""


class LinkRefused(AecnavError):
    """A results file that is a symbolic link (or not a plain file): never followed, refused in one line."""


def refused(path: Path, what: str = "a file") -> LinkRefused:
    """The one-line error for ``path``, a link (or other non-file) where ``what`` belongs."""
    return LinkRefused(f"{path} is a symbolic link (or not {what}) where the results folder keeps {what}; "
                       "aecnav never follows links in a results folder: replace it with the real file, or give another folder")


def check_not_link(path: Path, *, folder: bool = False) -> None:
    """Refuse ``path`` when it exists as a symlink, or as something else than a plain file (a folder
    with ``folder``); a missing path passes."""
    import stat

    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    ok = stat.S_ISDIR(st.st_mode) if folder else stat.S_ISREG(st.st_mode)
    if stat.S_ISLNK(st.st_mode) or not ok:
        raise refused(Path(path), "a folder" if folder else "a file")


def open_nofollow(path: Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` that refuses a symlink at ``path`` (one line, :func:`refused`) and a non-regular file."""
    import errno
    import stat

    try:
        fd = os.open(path, flags | O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0), mode)
    except OSError as exc:
        if exc.errno == errno.ELOOP or (not O_NOFOLLOW and os.path.islink(path)):
            raise refused(Path(path)) from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise refused(Path(path))
    if not O_NOFOLLOW and os.path.islink(path):  # no O_NOFOLLOW on this OS: the lstat check instead
        os.close(fd)
        raise refused(Path(path))
    return fd


def read_bytes_nofollow(path: Path, limit: int | None = None) -> bytes:
    """A results file's bytes (at most ``limit``), never through a symlink."""
    fd = open_nofollow(Path(path), os.O_RDONLY)
    with os.fdopen(fd, "rb") as f:
        return f.read() if limit is None else f.read(limit)


def read_text_nofollow(path: Path, limit: int | None = None) -> str:
    """:func:`read_bytes_nofollow` decoded as UTF-8 (undecodable bytes replaced)."""
    return read_bytes_nofollow(path, limit).decode("utf-8", "replace")
