"""For tests that Ctrl-C a child process: start it as a terminal starts a foreground program."""

from __future__ import annotations

import signal


def as_foreground() -> None:
    """A ``preexec_fn`` that gives the child SIGINT's default handling, unblocked.

    A child inherits an ignored or blocked SIGINT from whatever started the test run (a command put in
    the background by a shell without job control ignores it, for one), and Python then never installs
    its KeyboardInterrupt handler: the Ctrl-C a test sends would do nothing.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
