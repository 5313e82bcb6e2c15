"""Local worker processes that no episode can take down: a supervisor that knows which episode each
worker runs, stops one that runs past its time limit, replaces one that dies, and goes on.

Each worker is a ``spawn``-ed process with its own pipe. It builds its runner (world, encoder,
detector, agent) once, says ``ready``, then runs the episodes it is sent one at a time. The parent
sends an episode only to a ready, idle worker, so start-up (loading weights) never counts against
an episode's time limit, and it always knows which episode a worker holds. What can happen to an
episode in flight:

- it finishes: its result (which may carry an ``error`` the runner caught) is delivered;
- it runs past ``episode_timeout_s``: the worker is stopped (SIGTERM, then SIGKILL after a grace
  period) and replaced, and the episode becomes a result with ``failure_cause="timeout"``;
- its worker dies (a segfault in a backend, the OOM killer, ``os._exit``): the worker is replaced and
  the episode becomes a result with ``failure_cause="crashed"`` and the signal (or exit code) in
  ``signal`` and in the one-line ``error``.

A worker that dies before it is ready (the OOM killer while weights load) is replaced, up to
``MAX_STARTS`` starts per worker; one whose backends raise while they are built (missing weights, a
refused ``--trust-remote-code``) is not, as a new one would fail the same way. The run goes on with
the workers that started and fails, with one line saying why, only when every start failed. Workers
print no traceback when they are stopped, refused or interrupted (``AECNAV_DEBUG=1`` shows them). Workers die with their parent: on
Linux through ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, everywhere through a thread that watches the
parent's pid and multiprocessing's parent sentinel; they ignore SIGINT, so a Ctrl-C is the parent's
to handle (it stops them). (PDEATHSIG fires when the parent *thread* that started the worker ends:
run a pool from a thread that outlives it, as ``run_benchmark`` does.)
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Iterator

from aecnav_cli.errors import AecnavError
from aecnav_cli.kinds import EpisodeSpec

_THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
_PARENT_POLL_S = 0.5  # how often a worker's watchdog checks that its parent still exists
_STOP_GRACE_S = 2.0  # between SIGTERM and SIGKILL: time for a worker to close its backends
_PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>
MAX_STARTS = 3
"""Starts one worker slot gets when its process dies during start-up, before the slot is given up."""
_finished = False
"""Set once a worker's body is done: a SIGTERM after that (during interpreter exit) just exits."""


def signal_name(exitcode: int | None) -> str:
    """``-11 -> "SIGSEGV"``; a plain exit code as ``"exit code 3"`` (multiprocessing's convention)."""
    if exitcode is None:
        return "unknown"
    if exitcode < 0:
        try:
            return signal.Signals(-exitcode).name
        except ValueError:
            return f"signal {-exitcode}"
    return f"exit code {exitcode}"


def failed_result(cfg: Any, spec: EpisodeSpec, cause: str, error: str, wall_s: float, **extra: Any) -> dict[str, Any]:
    """An EpisodeResult for an episode that never returned one (same keys as the runner's error results;
    plus the task's ``result_tags`` when it has them, as a grid's task names its variant)."""
    from aecnav_cli.episode.runner import episode_seed

    return {
        "episode_id": spec.episode_id, "scene_id": spec.scene_id, "object_category": spec.object_category,
        "seed": episode_seed(cfg.run.seed, spec.episode_id),
        "success": False, "spl": 0.0, "soft_spl": 0.0, "distance_to_goal": None, "steps": None, "path_length": None,
        "stage_ms": {}, "gate_calls": 0, "gate_skips": 0, "failure_cause": cause, "error": error,
        "traceback": None, **extra, **getattr(spec, "result_tags", {}), "wall_s": round(wall_s, 4),
    }


# --------------------------------------------------------------------------------------------
# The worker process
# --------------------------------------------------------------------------------------------


def _die_with_parent(parent_pid: int) -> None:
    """Exit when the parent dies, so no worker computes results nobody will record."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):  # best effort: the watchdog below covers every OS
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)

    import multiprocessing

    parent = multiprocessing.parent_process()  # its sentinel works on every OS (Windows does not reparent)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid or (parent is not None and not parent.is_alive()):
                os._exit(1)  # reparented, or the parent's sentinel says it exited
            time.sleep(_PARENT_POLL_S)

    if os.getppid() != parent_pid:  # died before prctl took effect
        os._exit(1)
    threading.Thread(target=watch, name="aecnav-parent-watch", daemon=True).start()


def _on_sigterm(signum: int, frame: Any) -> None:
    if _finished:  # already in interpreter exit (atexit callbacks): raising there prints "Exception ignored"
        os._exit(128 + signum)
    raise SystemExit(128 + signum)  # unwinds through the runner's finally blocks: backends get closed


def _debug() -> bool:
    return os.environ.get("AECNAV_DEBUG", "").strip().lower() in ("1", "true", "yes")


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, AecnavError):
        return str(exc)
    return f"a worker could not build its backends: {type(exc).__name__}: {exc}".replace("\n", " ")


def _worker_main(conn: Any, cfg: Any, runner_factory: Callable[[Any], Any], parent_pid: int) -> None:
    """The body of a worker process: build the runner, then run episodes until told to stop.

    Stopped (SIGTERM), refused or interrupted, it exits without a traceback; the parent says what
    happened, once. ``AECNAV_DEBUG=1`` prints the traceback too.
    """
    global _finished
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (ignored already since the parent started us: _sigint_ignored)
    if hasattr(signal, "SIGTERM"):
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        try:
            runner = runner_factory(cfg)
        except SystemExit:  # stopped by the parent while starting up: it knows why
            return
        except BaseException as exc:
            if _debug():
                import traceback

                traceback.print_exc()
            with contextlib.suppress(OSError, ValueError):  # the parent may be gone already
                conn.send(("init_error", _one_line(exc)))
            return
        try:
            conn.send(("ready", None))
            while True:
                try:
                    msg = conn.recv()
                except (EOFError, OSError):
                    break
                if msg is None:
                    break
                spec, kwargs = msg
                conn.send(("result", runner.run(spec, **kwargs)))
        except (SystemExit, KeyboardInterrupt, BrokenPipeError, ConnectionResetError) as exc:
            # stopped, a backend's own KeyboardInterrupt, or the parent gone: the parent records the
            # episode (crashed, with this exit code), so no traceback here
            if _debug():
                import traceback

                traceback.print_exc()
            code = 1
            if isinstance(exc, SystemExit) and isinstance(exc.code, int):
                code = exc.code
            elif isinstance(exc, KeyboardInterrupt):
                code = 128 + int(signal.SIGINT)
            with contextlib.suppress(BaseException):
                runner.close()
            _finished = True
            with contextlib.suppress(Exception):
                sys.stdout.flush()
                sys.stderr.flush()
            os._exit(code)
        finally:
            with contextlib.suppress(SystemExit):
                runner.close()
    finally:
        _finished = True


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT in this process while a worker is started: an ignored signal stays ignored
    through fork and exec (a handler or a blocked mask does not: spawn resets both), so a Ctrl-C
    while the worker's interpreter starts, before it ignores SIGINT itself, cannot print a
    KeyboardInterrupt traceback there. (A Ctrl-C in the few milliseconds of a start is lost for the
    parent too; the next one is not.) Only the main thread may change it; elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


# --------------------------------------------------------------------------------------------
# The supervisor
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def child_threads(n_threads: int) -> Iterator[None]:
    """Set the thread-count variables that spawned children read at import (restored after)."""
    saved = {k: os.environ.get(k) for k in _THREAD_ENV}
    for k in _THREAD_ENV:
        if saved[k] is None:  # the user's explicit setting wins
            os.environ[k] = str(n_threads)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@dataclass
class _Worker:
    proc: Any
    conn: Any
    starts: int = 1
    """How many processes this slot has started without one getting ready."""
    ready: bool = False
    spec: EpisodeSpec | None = None
    started: float = 0.0
    """time.monotonic() when ``spec`` was sent."""


class WorkerPool:
    """``workers`` supervised processes for one RunConfig (see the module docstring).

    The processes start, and build their runners, as soon as the pool exists, so that start-up
    overlaps whatever the caller does next (listing the episodes). Each child limits its math
    libraries to ``cores // workers`` threads, so N workers do not oversubscribe the machine.
    ``episode_timeout_s`` None: no time limit.
    """

    def __init__(self, cfg: Any, workers: int, runner_factory: Callable[[Any], Any], *,
                 episode_timeout_s: float | None = None, start_method: str = "spawn") -> None:
        import multiprocessing as mp

        self.cfg = cfg
        self.runner_factory = runner_factory
        self.timeout_s = episode_timeout_s
        self.n = max(1, int(workers))
        self._ctx = mp.get_context(start_method)
        self._threads = max(1, (os.cpu_count() or 1) // self.n)
        self._workers: list[_Worker] = []
        self._start_failure: str | None = None
        """Why the last worker that failed to start failed (said once, when every start failed)."""
        try:
            for _ in range(self.n):
                self._workers.append(self._spawn())
        except BaseException:
            self.close(wait=False)
            raise

    def _spawn(self, starts: int = 1) -> _Worker:
        parent_conn, child_conn = self._ctx.Pipe(duplex=True)
        with child_threads(self._threads):
            proc = self._ctx.Process(target=_worker_main, name="aecnav-worker",
                                     args=(child_conn, self.cfg, self.runner_factory, os.getpid()))
            with _sigint_ignored():
                proc.start()
        child_conn.close()  # the child holds its end; EOF on ours then means the child is gone
        return _Worker(proc, parent_conn, starts=starts)

    @property
    def pids(self) -> list[int]:
        """The worker processes' ids (for tests and diagnostics)."""
        return [w.proc.pid for w in self._workers]

    # -- running -----------------------------------------------------------------------------

    def wait_ready(self, timeout_s: float | None = None) -> bool:
        """Block until at least one worker is ready (True) or ``timeout_s`` passed (False).

        Raises the one-line start-up error when a worker fails to build its backends or dies first.
        """
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while not any(w.ready for w in self._workers):
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return False
            self._wait(left, lambda result: None)  # nothing is in flight yet
        return True

    def run_specs(self, specs: list[EpisodeSpec], on_result: Callable[[dict], None],
                  kwargs_for: Callable[[EpisodeSpec], dict]) -> None:
        """Run ``specs`` (``kwargs_for(spec)``: the keyword arguments of ``EpisodeRunner.run``),
        calling ``on_result`` in this thread as each finishes or fails."""
        queue = deque(specs)

        def dispatch() -> None:
            for w in self._workers:
                if queue and w.ready and w.spec is None:
                    spec = queue[0]
                    try:
                        w.conn.send((spec, kwargs_for(spec)))
                    except OSError:  # died while idle: the next wait replaces it, the episode waits
                        continue
                    queue.popleft()
                    w.spec, w.started = spec, time.monotonic()

        dispatch()
        while queue or any(w.spec is not None for w in self._workers):
            self._wait(self._next_deadline(), on_result)
            dispatch()

    def _next_deadline(self) -> float | None:
        busy = [w.started for w in self._workers if w.spec is not None]
        if self.timeout_s is None or not busy:
            return None
        return max(0.0, min(busy) + self.timeout_s - time.monotonic())

    def _wait(self, timeout: float | None, on_result: Callable[[dict], None]) -> None:
        """Wait for a message, a death or the next deadline, and handle whatever happened."""
        from multiprocessing.connection import wait

        waitables = [w.conn for w in self._workers] + [w.proc.sentinel for w in self._workers]
        wait(waitables, timeout)
        for w in list(self._workers):
            dead = self._drain(w, on_result)
            i = self._workers.index(w)
            if dead:
                new = self._replace(w, on_result)
                if new is None:
                    del self._workers[i]
                else:
                    self._workers[i] = new
            elif w.spec is not None and self.timeout_s is not None and time.monotonic() - w.started > self.timeout_s:
                self._timeout(i, w, on_result)
        if not self._workers:  # every start failed: say why, once
            raise AecnavError(self._start_failure or "every worker process failed to start")

    def _drain(self, w: _Worker, on_result: Callable[[dict], None]) -> bool:
        """Handle every message waiting from ``w``; True when the worker is gone."""
        while True:
            try:
                if not w.conn.poll():
                    break
                kind, payload = w.conn.recv()
            except (EOFError, OSError):
                return True
            if kind == "ready":
                w.ready = True
            elif kind == "init_error":  # its backends raised: a new process would fail the same way
                self._start_failure = str(payload)
                w.starts = MAX_STARTS
                w.proc.join(_STOP_GRACE_S)  # it returns by itself after saying so
                if w.proc.is_alive():
                    _stop(w.proc, _STOP_GRACE_S)
                return True
            elif kind == "result":
                w.spec = None
                on_result(payload)
        return not w.proc.is_alive()

    def _replace(self, w: _Worker, on_result: Callable[[dict], None]) -> _Worker | None:
        """A dead worker: record its episode as crashed and start another; one that died during
        start-up is started again up to ``MAX_STARTS`` times, then its slot is given up (None)."""
        w.proc.join(5)
        how = signal_name(w.proc.exitcode)
        w.conn.close()
        if not w.ready:
            if self._start_failure is None or w.starts < MAX_STARTS:
                self._start_failure = (
                    f"a worker process died during start-up ({how}), before it could run an episode "
                    "(out of memory? a crash while loading a backend?)")
            if w.starts >= MAX_STARTS:
                return None
            return self._spawn(starts=w.starts + 1)
        spec = w.spec
        if spec is not None:
            on_result(failed_result(
                self.cfg, spec, "crashed",
                f"the worker process died with {how} while running episode {spec.episode_id!r} "
                "(a crash in a backend? out of memory?); the run went on without it",
                time.monotonic() - w.started, signal=how,
            ))
        return self._spawn()

    def _timeout(self, i: int, w: _Worker, on_result: Callable[[dict], None]) -> None:
        spec, elapsed = w.spec, time.monotonic() - w.started
        _stop(w.proc, _STOP_GRACE_S)
        w.conn.close()
        on_result(failed_result(
            self.cfg, spec, "timeout",
            f"episode {spec.episode_id!r} ran past run.episode_timeout_s={self.timeout_s:g} s; its worker was "
            "stopped and replaced (raise the limit if the episode is just slow)",
            elapsed,
        ))
        self._workers[i] = self._spawn()

    # -- lifetime ----------------------------------------------------------------------------

    def close(self, wait: bool = True) -> None:
        """Stop the workers: ask them to finish (``wait``) or stop them now (after an error or Ctrl-C)."""
        for w in self._workers:
            if wait and w.ready and w.proc.is_alive():
                with contextlib.suppress(OSError, ValueError):
                    w.conn.send(None)
        deadline = time.monotonic() + (10.0 if wait else 0.0)
        for w in self._workers:
            if w.ready:  # one still starting up (a replacement) holds no episode: stop it at once
                w.proc.join(max(0.0, deadline - time.monotonic()))
            if w.proc.is_alive():
                _stop(w.proc, _STOP_GRACE_S)
            with contextlib.suppress(OSError):
                w.conn.close()
        self._workers = []

    def __enter__(self) -> "WorkerPool":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close(wait=exc[0] is None)


def _stop(proc: Any, grace_s: float) -> None:
    """SIGTERM (the worker closes its backends), then SIGKILL if it has not exited after ``grace_s``."""
    with contextlib.suppress(OSError):
        proc.terminate()
    proc.join(grace_s)
    if proc.is_alive():
        with contextlib.suppress(OSError):
            proc.kill()
        proc.join(5)
