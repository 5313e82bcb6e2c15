"""Executors: where episodes run. In this process, in local worker processes, or on a Ray cluster.

Every executor has the same contract: ``execute(cfg, specs, on_result, runner_factory=..., outputs=None)``
runs each spec once and calls ``on_result(result_dict)`` in the calling process as each episode
finishes (in completion order, not spec order). Each worker builds its runner (world, encoder,
detector, agent) once and reuses it for every episode it gets. Because the per-episode seed depends
only on ``(run.seed, episode_id)`` and every episode resets the world, the agent and the global RNGs,
results do not depend on the executor, the worker count or which worker ran which episode.

An episode that raises is a result (``error`` set), not an exception; so is, with local workers, an
episode that runs past ``run.episode_timeout_s`` (``failure_cause="timeout"``) or whose worker dies
(``"crashed"``): see :mod:`aecnav_cli.bench.workers`. An exception out of an executor means the
machinery failed (backends that cannot be built, a worker that died during start-up); the episodes
finished before it are already delivered, so ``--resume`` picks up from there.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from aecnav_cli.episode.runner import EpisodeRunner
from aecnav_cli.bench.workers import WorkerPool, failed_result
from aecnav_cli.errors import AecnavError, BackendUnavailable
from aecnav_cli.kinds import EpisodeSpec

OnResult = Callable[[dict], None]
RunnerFactory = Callable[[Any], EpisodeRunner]
"""``factory(cfg) -> EpisodeRunner``; must be picklable (a module-level function or class)."""

@dataclass(frozen=True)
class Outputs:
    """Per-episode files a run asks for, beside the results (paths on the machine that runs the episode)."""

    frames_dir: Path | None = None
    """``--record-frames DIR``: ``DIR/<episode_id>.npz`` per episode (format: runner._FrameRecorder)."""
    recordings_dir: Path | None = None
    """``run.record``: step log and video per episode (docs/recordings.md)."""
    frames_file: Path | None = None
    """``--record-frames FILE.npz``: the frames of a run of one episode."""

    def for_spec(self, spec: EpisodeSpec) -> dict[str, Any]:
        """The keyword arguments of ``EpisodeRunner.run`` for ``spec``."""
        frames = self.frames_file
        if self.frames_dir is not None:
            safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in spec.episode_id)
            frames = Path(self.frames_dir) / f"{safe}.npz"
        return {"record_frames": frames, "recording_dir": self.recordings_dir}


def _kw(outputs: Outputs | None, spec: EpisodeSpec) -> dict[str, Any]:
    return (outputs or Outputs()).for_spec(spec)


# --------------------------------------------------------------------------------------------
# In process
# --------------------------------------------------------------------------------------------


def run_inprocess(
    cfg: Any, specs: list[EpisodeSpec], on_result: OnResult, *,
    runner_factory: RunnerFactory = EpisodeRunner, outputs: Outputs | None = None, runner: EpisodeRunner | None = None,
) -> None:
    """``workers=1``: one runner in this process (``runner`` reuses one the caller already built)."""
    own = runner is None
    runner = runner or runner_factory(cfg)
    try:
        for spec in specs:
            on_result(runner.run(spec, **_kw(outputs, spec)))
    finally:
        if own:
            runner.close()


# --------------------------------------------------------------------------------------------
# Local worker processes
# --------------------------------------------------------------------------------------------


class LocalPool(WorkerPool):
    """``workers`` supervised processes (``spawn`` context: safe with threads, CUDA and on every OS),
    with ``cfg.run.episode_timeout_s`` per episode; see :mod:`aecnav_cli.bench.workers`."""

    def __init__(self, cfg: Any, workers: int, runner_factory: RunnerFactory = EpisodeRunner,
                 start_method: str = "spawn") -> None:
        super().__init__(cfg, workers, runner_factory, start_method=start_method,
                         episode_timeout_s=getattr(cfg.run, "episode_timeout_s", None))

    def run(self, specs: list[EpisodeSpec], on_result: OnResult, outputs: Outputs | None = None) -> None:
        """Run ``specs``, calling ``on_result`` in this thread as each finishes (or times out, or crashes)."""
        try:
            self.run_specs(specs, on_result, lambda spec: _kw(outputs, spec))
        except BaseException:
            self.close(wait=False)
            raise


def run_local(
    cfg: Any, specs: list[EpisodeSpec], on_result: OnResult, *, workers: int,
    runner_factory: RunnerFactory = EpisodeRunner, outputs: Outputs | None = None, pool: LocalPool | None = None,
) -> None:
    """Run ``specs`` on ``pool``, or on a new pool of ``workers`` processes closed afterwards."""
    if not specs:
        return
    if pool is not None:
        pool.run(specs, on_result, outputs)
        return
    with LocalPool(cfg, min(int(workers), len(specs)), runner_factory) as own:
        own.run(specs, on_result, outputs)


# --------------------------------------------------------------------------------------------
# Ray
# --------------------------------------------------------------------------------------------


def _import_ray():
    try:
        import ray
    except ImportError:
        raise BackendUnavailable("run.executor=ray needs Ray: pip install 'aecnav[ray]' (or pip install 'ray[default]')") from None
    return ray


class _RayWorker:
    """One Ray actor: builds its runner once, then runs the episodes it is sent."""

    def __init__(self, cfg: Any, runner_factory: RunnerFactory) -> None:
        self.runner = runner_factory(cfg)

    def ready(self) -> bool:
        """True once the runner is built (the first call waits for the constructor)."""
        return True

    def run(self, spec: EpisodeSpec, kwargs: dict[str, Any]) -> dict:
        return self.runner.run(spec, **kwargs)


def run_ray(
    cfg: Any, specs: list[EpisodeSpec], on_result: OnResult, *, workers: int, address: str | None,
    runner_factory: RunnerFactory = EpisodeRunner, outputs: Outputs | None = None,
) -> None:
    """``workers`` Ray actors (one CPU each) on the cluster at ``address`` (None: start a local one).

    If Ray is already initialised in this process, that session is used as it is. Recordings are
    written by the actors, on their machine's disk (the same disk for a local Ray). As with local
    workers, an episode past ``run.episode_timeout_s`` or whose actor dies is recorded (``timeout``,
    ``crashed``) and its actor replaced; an actor that cannot start fails the run in one line.
    """
    if not specs:
        return
    import time

    ray = _import_ray()
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    actor_cls = ray.remote(num_cpus=1)(_RayWorker)
    timeout_s = getattr(cfg.run, "episode_timeout_s", None)
    n = max(1, min(int(workers), len(specs)))
    actors: list[Any] = []
    queue = list(specs)
    in_flight: dict[Any, tuple[Any, EpisodeSpec, float]] = {}

    def start_actor() -> Any:
        actor = actor_cls.remote(cfg, runner_factory)
        actors.append(actor)
        try:
            ray.get(actor.ready.remote())  # start-up errors fail the run here, in one line
        except Exception as exc:
            cause = getattr(exc, "cause", None) or exc
            if isinstance(cause, AecnavError):
                raise cause from None
            raise AecnavError(f"a Ray worker could not start: {type(cause).__name__}: {_first_line(cause)}") from None
        return actor

    def feed(actor: Any) -> None:
        if queue:
            spec = queue.pop(0)
            in_flight[actor.run.remote(spec, _kw(outputs, spec))] = (actor, spec, time.monotonic())

    def replace(actor: Any) -> None:
        ray.kill(actor)
        actors.remove(actor)
        feed(start_actor())

    try:
        for _ in range(n):
            feed(start_actor())
        while in_flight:
            wait_s = None
            if timeout_s is not None:
                wait_s = max(0.0, min(t for _, _, t in in_flight.values()) + timeout_s - time.monotonic())
            ready, _ = ray.wait(list(in_flight), num_returns=1, timeout=wait_s)
            if not ready:  # the oldest episode ran past its limit
                ref = min(in_flight, key=lambda r: in_flight[r][2])
                actor, spec, t0 = in_flight.pop(ref)  # replace() kills its actor (Ray cannot force-cancel an actor task)
                on_result(failed_result(cfg, spec, "timeout", f"episode {spec.episode_id!r} ran past run.episode_timeout_s="
                                        f"{timeout_s:g} s; its Ray worker was stopped and replaced", time.monotonic() - t0))
                replace(actor)
                continue
            actor, spec, t0 = in_flight.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except ray.exceptions.RayActorError as exc:  # the actor's process died in this episode
                on_result(failed_result(cfg, spec, "crashed", f"the Ray worker died while running episode {spec.episode_id!r} "
                                        f"({type(exc).__name__}); the run went on without it", time.monotonic() - t0))
                replace(actor)
                continue
            except Exception as exc:
                cause = getattr(exc, "cause", None) or exc
                if isinstance(cause, AecnavError):
                    raise cause from None
                raise AecnavError(f"Ray worker failed on episode {spec.episode_id!r}: {type(cause).__name__}: {_first_line(cause)}") from None
            on_result(result)
            feed(actor)
    finally:
        for actor in actors:  # killing the actors ends their tasks (force-cancel is not for actor tasks)
            ray.kill(actor)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:300] if text else ""


# --------------------------------------------------------------------------------------------


def execute(
    cfg: Any, specs: list[EpisodeSpec], on_result: OnResult, *,
    runner_factory: RunnerFactory = EpisodeRunner, outputs: Outputs | None = None,
    runner: EpisodeRunner | None = None, pool: LocalPool | None = None,
) -> None:
    """Run ``specs`` with the executor and worker count ``cfg.run`` names.

    Local runs always use worker processes, one worker too, so that a backend that crashes or hangs
    costs its episode and not the run. ``runner``: an in-process runner to use instead (no isolation:
    for callers whose runner cannot be sent to a process); ``pool``: started worker processes to use.
    """
    run = cfg.run
    if run.executor == "ray":
        run_ray(cfg, specs, on_result, workers=run.workers, address=run.ray_address,
                runner_factory=runner_factory, outputs=outputs)
    elif runner is not None:
        run_inprocess(cfg, specs, on_result, runner_factory=runner_factory, outputs=outputs, runner=runner)
    else:
        run_local(cfg, specs, on_result, workers=run.workers, runner_factory=runner_factory, outputs=outputs, pool=pool)
