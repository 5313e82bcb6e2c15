"""The episode runner: one world, one encoder, one detector and one agent, reused episode after episode.

An :class:`EpisodeRunner` builds its backends through the plugin registry once; :meth:`EpisodeRunner.run`
drives one episode to STOP or the step budget and returns a plain-data *EpisodeResult* (a dict that
goes into ``episodes.jsonl`` as one line). The runner, not the agent, owns the step budget and times
the "sensing" stage (``world.reset`` / ``world.act``).

Every result also carries ``diagnostics`` (:mod:`aecnav_cli.episode.diagnostics`, docs/failures.md): what the agent
committed to and what that really was, the distance to the goal over time, the stop rule's tests, the end pose.

Failure causes, decided once the episode ended, first match wins:

1. ``None``: the world scored a success.
2. ``error``: the episode raised (the result carries ``error`` and ``traceback``).
3. ``no_frontiers``: the agent's last reason says there was no frontier left (the AECNav agent then
   calls STOP: exploration ran out before the target was committed to).
4. ``stopped_at_distractor``: the agent called STOP away from every goal instance (the world's
   ``stopped_near_category``, when it reports one, names what it stopped at).
5. ``stuck``: the budget ran out and the agent's last reason says it is stuck, or it moved less than
   ``STUCK_DISPLACEMENT_M`` over its last ``STUCK_WINDOW_STEPS`` steps.
6. ``never_saw_target``: the budget ran out and no frame ever showed at least
   ``MIN_TARGET_FRACTION`` of its pixels on a goal instance (ground truth, for metrics only).
7. ``saw_but_did_not_stop``: the target was seen but no cluster was ever committed to.
8. ``budget_exhausted``: a cluster was committed to, but the budget ran out before STOP.

Two more causes come from the executor, for an episode that never returned a result (its record
carries ``error`` too): ``timeout`` (past ``run.episode_timeout_s``) and ``crashed`` (its worker
process died; ``signal`` names how). See :mod:`aecnav_cli.bench.workers`.

Compilation: ``compile_s`` is the time numba spent compiling kernels during the episode (part of
``wall_s``; a process's first episodes on a machine with no kernel cache), ``compile_method_s`` the
part of it inside ``agent.step`` (so inside the method's stages of ``stage_ms``); the summary takes
both out of its per-episode and per-step figures and reports them apart.
"""

from __future__ import annotations

import math
import random
import sys
import time
import traceback
import zlib
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from aecnav_cli.episode.compile_clock import compile_seconds
from aecnav_cli.episode.diagnostics import EpisodeDiagnostics
from aecnav_cli.episode.observers import ObserverFactory, StepObserver, close_all, recorder
from aecnav_cli.kinds import Action, EpisodeSpec, Observation

STAGES = ("sensing", "perception", "evidence", "mapping", "planning", "scheduling")
"""Per-step stages every result reports (the paper's Table VII, plus the split of perception)."""
CLOCK_FIELDS = ("wall_s", "stage_ms", "compile_s", "compile_method_s")
"""A result's clock readings: the fields two runs of one episode may differ in (numba compiles only
in a process's first episodes on a machine with no kernel cache, so ``compile_s`` moves too)."""
MIN_TARGET_FRACTION = 0.001
"""A goal instance counts as seen when it covers at least this share of a frame's pixels."""
STUCK_WINDOW_STEPS = 50
STUCK_DISPLACEMENT_M = 0.25
_TRUTH_STRIDE = 4  # the "ever saw the target" check counts every 4th pixel in each direction

AgentFactory = Callable[[Any, Any, Any], Any]
"""``factory(nav_cfg, encoder, detector) -> agent`` with the interface of ``aecnav_cli.nav.agent.Agent``."""


def episode_seed(run_seed: int, episode_id: str) -> int:
    """The per-episode seed: CRC-32 of ``"<run_seed>/<episode_id>"`` (stable across processes, unlike hash())."""
    return zlib.crc32(f"{int(run_seed)}/{episode_id}".encode("utf-8")) & 0x7FFFFFFF


def stage_stats(samples_ms: list[float]) -> dict[str, float]:
    """``{"median", "p95", "sum", "n"}`` of one stage's per-step times in ms (zeros when empty)."""
    if not samples_ms:
        return {"median": 0.0, "p95": 0.0, "sum": 0.0, "n": 0}
    arr = np.asarray(samples_ms, dtype=np.float64)
    return {
        "median": round(float(np.median(arr)), 4),
        "p95": round(float(np.percentile(arr, 95)), 4),
        "sum": round(float(arr.sum()), 4),
        "n": int(arr.size),
    }


def select_episodes(specs: list[EpisodeSpec], n: int | None, spread_houses: bool = False) -> list[EpisodeSpec]:
    """The episodes a run takes from the world's set: the first ``n`` (all when None), or with
    ``spread_houses`` the first ``n`` of a round-robin over the houses (scene ids in order of first
    appearance; each house's episodes in the set's order). Either order is fixed, so raising ``n``
    extends a run."""
    if spread_houses:
        by_house: dict[str, list[EpisodeSpec]] = {}
        for s in specs:
            by_house.setdefault(str(s.scene_id), []).append(s)
        queues = list(by_house.values())
        specs = [q[i] for i in range(max((len(q) for q in queues), default=0)) for q in queues if i < len(q)]
    return list(specs[:n]) if n is not None else list(specs)


def _seed_globals(seed: int) -> None:
    """Seed the global RNGs a sloppy backend might use, so results never depend on worker assignment."""
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch = sys.modules.get("torch")  # only when a backend already imported it: never import torch here
    if torch is not None:
        torch.manual_seed(seed)


class _ScoreTap:
    """Wraps an encoder and remembers the scene score of the last frame it encoded (for recordings)."""

    def __init__(self, encoder: Any) -> None:
        self._encoder = encoder
        self.last_scene_score = math.nan

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        self.last_scene_score = math.nan
        self._encoder.reset(goal, confusers, seed)

    @property
    def backend_name(self) -> str:
        """The wrapped encoder's class name, for the messages that name a broken backend."""
        return type(self._encoder).__name__

    def encode(self, obs: Observation):
        features = self._encoder.encode(obs)
        try:
            self.last_scene_score = float(features.scene_score)
        except (TypeError, ValueError, AttributeError):  # the agent's check_features names the backend
            self.last_scene_score = math.nan
        return features

    def close(self) -> None:
        self._encoder.close()

    def __getattr__(self, name: str) -> Any:  # anything else the agent asks of its encoder
        return getattr(self._encoder, name)


from aecnav_cli.episode.framefile import FrameFileWriter as _FrameRecorder  # noqa: E402  (streams to disk; format there)


def _goal_pixels(obs: Observation, goal: str) -> int:
    """Pixels (on the strided grid, scaled back) showing an instance of category ``goal``."""
    truth = obs.truth
    if truth is None:
        return 0
    goal_key = goal.strip().lower().replace("_", " ")
    ids = [i for i, c in truth.categories.items() if c.strip().lower().replace("_", " ") == goal_key]
    if not ids:
        return 0
    sub = truth.instance_ids[::_TRUTH_STRIDE, ::_TRUTH_STRIDE]
    return int(np.isin(sub, np.asarray(ids)).sum()) * _TRUTH_STRIDE * _TRUTH_STRIDE


def _default_agent_factory(nav_cfg: Any, encoder: Any, detector: Any) -> Any:
    from aecnav_cli.nav.agent import Agent

    return Agent(nav_cfg, encoder, detector)


class EpisodeRunner:
    """Runs episodes of one RunConfig; builds its backends and agent once, at construction.

    ``registry`` defaults to the process-wide plugin registry; ``agent_factory`` to the AECNav agent.
    ``shared``: backends built elsewhere, by role (``"world"``, ``"encoder"``, ``"detector"``), used
    instead of building them from ``cfg`` and left open by :meth:`close` (runners that take turns on
    one world: `aecnav_cli.bench.gridrun`). Use it as a context manager (or call :meth:`close`) to
    release the backends.
    """

    def __init__(self, cfg: Any, *, registry: Any = None, agent_factory: AgentFactory | None = None,
                 shared: dict[str, Any] | None = None) -> None:
        if registry is None:
            from aecnav_cli.registry import get_registry

            registry = get_registry()
        self.cfg = cfg
        shared = shared or {}
        self._own = [role for role in ("world", "encoder", "detector") if role not in shared]
        self.world = shared["world"] if "world" in shared else registry.create(cfg.world_kind, cfg.world)
        self.encoder = shared["encoder"] if "encoder" in shared else registry.create("encoder", cfg.encoder)
        self.detector = shared["detector"] if "detector" in shared else registry.create("detector", cfg.detector)
        self._tap = _ScoreTap(self.encoder)
        self.agent = (agent_factory or _default_agent_factory)(cfg.nav, self._tap, self.detector)
        self._episodes: list[EpisodeSpec] | None = None
        self.step_sink: ObserverFactory | None = None
        """One more observer for every episode this runner runs (the rerun view): ``step_sink(spec, recorder_or_None)``
        (:mod:`aecnav_cli.episode.observers`); it stands in for the recorder, which it is given to forward to."""

    # -- episodes ---------------------------------------------------------------------------

    def episodes(self) -> list[EpisodeSpec]:
        """The run's episodes of the world's set (:func:`select_episodes` by ``run.episodes`` and ``run.spread_houses``)."""
        if self._episodes is None:
            self._episodes = select_episodes(list(self.world.episodes()), self.cfg.run.episodes, self.cfg.run.spread_houses)
            ids = [s.episode_id for s in self._episodes]
            if len(set(ids)) != len(ids):
                from collections import Counter

                from aecnav_cli.errors import AecnavError

                repeated = [i for i, n in Counter(ids).items() if n > 1]
                shown = ", ".join(repr(i)[:80] for i in repeated[:5]) + (f" and {len(repeated) - 5} more" if len(repeated) > 5 else "")
                raise AecnavError(f"{self.cfg.world_kind} {self.cfg.world.type}'s episode set repeats the episode ids "
                                  f"{shown}; results are keyed by id, so give every episode its own id")
        return self._episodes

    def run(self, spec: EpisodeSpec, record_frames: Path | None = None, recording_dir: Path | None = None, *,
            observers: Sequence[StepObserver] = (), max_steps: int | None = None) -> dict[str, Any]:
        """Run one episode; never raises for an episode that fails (the result records the error).

        record_frames: write the episode's frames to this ``.npz`` (format: :class:`_FrameRecorder`).
        recording_dir: write the step log and video (docs/recordings.md) under this folder; the
        recorder's time counts in ``wall_s`` but in no stage. observers: more observers of this
        episode (:mod:`aecnav_cli.episode.observers`), called after the recorder and closed at the
        end. max_steps: a shorter step budget than ``nav.control.max_steps`` (a recording cut short).
        """
        seed = episode_seed(self.cfg.run.seed, spec.episode_id)
        result: dict[str, Any] = {
            "episode_id": spec.episode_id, "scene_id": spec.scene_id,
            "object_category": spec.object_category, "seed": seed,
        }
        t0, c0 = time.perf_counter(), compile_seconds()
        try:
            result.update(self._run(spec, seed, record_frames, recording_dir, list(observers), max_steps))
            result["error"] = None
        except Exception as exc:  # an episode that raises is recorded and the run goes on
            result.update(
                success=False, spl=0.0, soft_spl=0.0, distance_to_goal=None, steps=None, path_length=None,
                stage_ms={}, gate_calls=0, gate_skips=0, failure_cause="error",
                error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(),
            )
        result["wall_s"] = round(time.perf_counter() - t0, 4)
        result["compile_s"] = round(compile_seconds() - c0, 4)  # inside wall_s; the summary reports it apart
        return result

    def _run(self, spec: EpisodeSpec, seed: int, record_frames: Path | None, recording_dir: Path | None,
             observers: list[StepObserver], max_steps: int | None) -> dict[str, Any]:
        agent = self.agent
        _seed_globals(seed)
        sensing: list[float] = []
        t = time.perf_counter()
        obs = self.world.reset(spec, seed)
        sensing.append((time.perf_counter() - t) * 1e3)
        agent.reset(spec.object_category, seed)
        start_len = {k: len(v) for k, v in _timings(agent).items()}  # works whether reset clears them or not
        gate = getattr(agent, "gate", None)
        gate0 = (getattr(gate, "calls", 0), getattr(gate, "skips", 0), getattr(gate, "capped", 0))
        frames = _FrameRecorder(Path(record_frames)) if record_frames is not None else None
        steplog = recorder(Path(recording_dir), spec.episode_id) if recording_dir is not None else None
        if self.step_sink is not None:
            steplog = self.step_sink(spec, steplog)  # it forwards each step to the recorder, if any
        diagnostics = EpisodeDiagnostics(self.world, spec.object_category)  # every run keeps them (docs/failures.md)
        watchers = ([steplog] if steplog is not None else []) + observers + [diagnostics]
        try:
            loop = self._loop(spec, obs, sensing, frames, watchers, max_steps)
        finally:
            close_all(watchers)
        metrics = dict(self.world.metrics())
        stage_ms = {"sensing": stage_stats(sensing)}
        for name, values in _timings(agent).items():
            stage_ms[name] = stage_stats(list(values)[start_len.get(name, 0):])
        stage_ms["steps"] = loop["steps"]
        if frames is not None:
            frames.save(Path(record_frames), spec)
        reason = str(getattr(agent, "last_reason", "") or "")
        success = bool(metrics.get("success", False))
        return {
            "success": success,
            # a world without geodesic distances (a real robot) reports no SPL: unknown, not 0
            "spl": _maybe_float(metrics.get("spl")),
            "soft_spl": _maybe_float(metrics.get("soft_spl")),
            "distance_to_goal": _maybe_float(metrics.get("distance_to_goal")),
            "steps": loop["steps"],
            "path_length": _maybe_float(metrics.get("path_length")),
            "collisions": metrics.get("collisions"),
            "stopped": loop["stopped"],
            "stopped_near_category": metrics.get("stopped_near_category"),
            "saw_target": loop["saw_target"],
            "first_seen_step": loop["first_seen_step"],
            **{k: metrics[k] for k in ("first_sighting_step",) if k in metrics},  # the world's sighting metric, when it has one
            "committed": loop["committed"],
            "last_reason": reason or None,
            "stage_ms": stage_ms,
            "compile_method_s": round(loop["compile_method_s"], 4),  # inside the method's stages of stage_ms
            "gate_calls": int(getattr(gate, "calls", 0)) - gate0[0],
            "gate_skips": int(getattr(gate, "skips", 0)) - gate0[1],
            "detections_capped": int(getattr(gate, "capped", 0)) - gate0[2],  # nav.perception.MAX_DETECTIONS_PER_FRAME
            "failure_cause": failure_cause(
                success=success, stopped=loop["stopped"], saw_target=loop["saw_target"],
                committed=loop["committed"], positions=loop["positions"], last_reason=reason,
            ),
            "diagnostics": diagnostics.result(),
        }

    def _loop(self, spec: EpisodeSpec, obs: Observation, sensing: list[float],
              frames: _FrameRecorder | None, watchers: list[StepObserver], budget: int | None = None) -> dict[str, Any]:
        """Step until STOP or the budget; the runner's bookkeeping beside the agent's decisions."""
        agent, world = self.agent, self.world
        max_steps = int(self.cfg.nav.control.max_steps if budget is None else budget)
        evidence = getattr(agent, "evidence", None)
        goals_xy = world.goal_positions() if watchers and hasattr(world, "goal_positions") else None
        min_px = max(1, int(MIN_TARGET_FRACTION * obs.depth_m.shape[0] * obs.depth_m.shape[1]))
        out: dict[str, Any] = {"steps": 0, "stopped": False, "saw_target": False, "first_seen_step": None,
                               "committed": False, "positions": [], "compile_method_s": 0.0}
        while out["steps"] < max_steps:
            step = out["steps"]
            if not out["saw_target"] and _goal_pixels(obs, spec.object_category) >= min_px:
                out["saw_target"], out["first_seen_step"] = True, step
            out["positions"].append(obs.position_xy)
            c0 = compile_seconds()
            action = agent.step(obs)
            out["compile_method_s"] += compile_seconds() - c0
            if frames is not None:
                frames.add(obs, self._tap.last_scene_score)
            if watchers:
                step_ms = {"sensing": sensing[-1], **_last_step_ms(agent)}
                for watcher in watchers:
                    watcher.add_step(step, obs, agent, action, step_ms, goals_xy)
            if not out["committed"] and evidence is not None and evidence.committed() is not None:
                out["committed"] = True
            out["steps"] = step + 1
            t = time.perf_counter()
            obs = world.act(action)
            sensing.append((time.perf_counter() - t) * 1e3)
            if action == Action.STOP:
                out["stopped"] = True
                break
        return out

    # -- lifetime ---------------------------------------------------------------------------

    def close(self) -> None:
        """Close the backends it built (idempotent); shared ones are their owner's to close."""
        for role in self._own:
            try:
                getattr(self, role).close()
            except Exception:
                pass

    def __enter__(self) -> "EpisodeRunner":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _timings(agent: Any) -> dict[str, list[float]]:
    """The agent's per-stage ms lists (re-read each time: an agent may replace the dict on reset)."""
    timings = getattr(agent, "timings_ms", None)
    return timings if timings is not None else {}


def _last_step_ms(agent: Any) -> dict[str, float]:
    """The stages that ran in the agent's last step and their ms (a stage that did not run, such as
    planning on STOP, is absent rather than repeated from an earlier step)."""
    timer = getattr(agent, "timer", None)
    return dict(getattr(timer, "last", None) or {})


def _maybe_float(value: Any) -> float | None:
    return None if value is None else float(value)


def failure_cause(
    *, success: bool, stopped: bool, saw_target: bool, committed: bool,
    positions: list[np.ndarray], last_reason: str = "",
) -> str | None:
    """The failure cause of a finished episode, by the rule in this module's docstring."""
    if success:
        return None
    reason = last_reason.lower()
    if "frontier" in reason and ("no " in reason or "none" in reason or "no_" in reason):
        return "no_frontiers"
    if stopped:
        return "stopped_at_distractor"
    if "stuck" in reason:
        return "stuck"
    if len(positions) >= STUCK_WINDOW_STEPS:
        moved = np.linalg.norm(np.asarray(positions[-STUCK_WINDOW_STEPS:]) - positions[-1], axis=1).max()
        if moved < STUCK_DISPLACEMENT_M:
            return "stuck"
    if not saw_target:
        return "never_saw_target"
    if not committed:
        return "saw_but_did_not_stop"
    return "budget_exhausted"
