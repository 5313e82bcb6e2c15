"""Errors the CLI reports in one line, without a traceback, and the exit codes they end with.

The exit codes below are those of every ``aecnav`` command; docs/exit-codes.md lists them for users.
Imports the standard library only.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

EXIT_OK = 0
"""Everything ran."""
EXIT_EPISODE_ERRORS = 1
"""``aecnav run``: some episodes ended in an error (timeout, crash, exception); the first is printed."""
EXIT_REFUSED = 2
"""The command could not start or was refused: a bad config, a missing backend, a link in a results folder..."""
EXIT_DISK_FULL = 3
"""No space left on the device (or the quota) where results are written; what finished is kept."""
EXIT_READ_ONLY = 4
"""The results folder cannot be written: a read-only mount, no permission, another I/O error."""
EXIT_VANISHED = 5
"""The results folder disappeared while the command used it (removed, unmounted)."""
EXIT_INTERRUPTED = 130
"""Ctrl-C (SIGINT); what finished is kept."""


class AecnavError(Exception):
    """A problem the user can fix; the message says what is wrong and what to do."""

    exit_code: int = EXIT_REFUSED


class ConfigError(AecnavError):
    """A config file or override that does not validate."""


class PluginError(AecnavError):
    """A backend that is unknown, ambiguous, or failed to load."""


class BackendUnavailable(AecnavError):
    """A backend whose package or weights are missing; the message says what to install or download."""


class EpisodeFileError(AecnavError):
    """An episode file or dataset that cannot be used: the message names the file, the episode and the field."""


class UnknownGoalError(AecnavError):
    """A goal category a backend cannot score (for example one the oracle encoder's prior does not know)."""


class ResultsIOError(AecnavError):
    """A results folder the OS would not let us write (full, read-only, gone): one line naming the path
    and the cause; ``exit_code`` is :data:`EXIT_DISK_FULL`, :data:`EXIT_READ_ONLY` or :data:`EXIT_VANISHED`."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


_FULL = {errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)}


def results_io_error(exc: OSError, folder: Path, doing: str, advice: str) -> ResultsIOError:
    """The one-line :class:`ResultsIOError` for ``exc``, raised while ``doing`` (e.g. "writing the
    results") in ``folder``; ``advice`` says what to do once the cause is fixed."""
    folder = Path(folder)
    path = exc.filename or folder
    if not os.path.isdir(folder):
        return ResultsIOError(f"{folder}: the results folder vanished while {doing} (removed or unmounted?); "
                              f"nothing more was written. {advice}", EXIT_VANISHED)
    if exc.errno in _FULL:
        return ResultsIOError(f"{path}: no space left on the device while {doing}; what finished is kept. "
                              f"Free some space, then {advice}", EXIT_DISK_FULL)
    cause = "the folder is on a read-only file system" if exc.errno == errno.EROFS else (
        "no permission to write there" if exc.errno in (errno.EACCES, errno.EPERM) else
        (exc.strerror or type(exc).__name__).lower())
    return ResultsIOError(f"{path}: cannot write while {doing} ({cause}); what finished is kept. "
                          f"Make it writable, then {advice}", EXIT_READ_ONLY)
