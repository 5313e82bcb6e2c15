"""Fault-injecting backends, registered as a test plugin: each misbehaves in ONE chosen episode.

Two families, the same faults:

- ``sim faulty`` / ``encoder faulty`` subclass the bench fakes (fast; used with :class:`PerceivingAgent`,
  the fake agent that perceives through the method's real ``perceive``, so encoder outputs are checked);
- ``sim faulty-procedural`` / ``encoder faulty-oracle`` subclass the embedded world and the oracle
  encoder (for runs through the real CLI and the real agent; in ``faults_real``, so that the fast
  family's workers do not import open3d).

World faults (``fault`` on the sim, in episode ``fault_episode``, at its third action): ``raise`` (an
exception), ``hang`` (sleeps for an hour), ``segfault`` (SIGSEGV to itself). Encoder fault: NaN scene
and patch scores from the episode whose seed is ``nan_seed`` (an encoder sees seeds, not episode ids).
"""

from __future__ import annotations

import dataclasses
import os
import signal
import sys
import time
from typing import Literal

import numpy as np
from pydantic import Field

from aecnav_cli.hookspecs import hookimpl
from aecnav_cli.kinds import Features
from aecnav_cli.nav.params import GateConfig
from aecnav_cli.nav.perception import Gate, perceive
from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings
from aecnav_plugins.sims.procedural.settings import ProceduralSettings
from tests.bench import bench_fakes as F

Fault = Literal["none", "raise", "hang", "segfault", "fill", "remove", "interrupt"]
_FAULT_AT_STEP = 2


def inject(fault: str, episode_id: str, path: str = "") -> None:
    """Misbehave now, as ``fault`` says (``fill``: write ``path`` until the disk is full; ``remove``:
    delete the folder ``path``, as a user's ``rm -r`` of the results during a run would)."""
    if fault == "fill":
        import errno

        with open(path, "ab", buffering=0) as f:
            for chunk in (65536, 4096, 1):  # to the last byte: whatever space was freed is taken again
                try:
                    for _ in range((4 << 30) // chunk):  # at most 4 GiB: a test's tmpfs fills long before
                        f.write(b"\0" * chunk)
                except OSError as exc:
                    if exc.errno != errno.ENOSPC:
                        raise
    if fault == "remove":
        import shutil

        shutil.rmtree(path, ignore_errors=True)
    if fault == "raise":
        raise RuntimeError(f"injected fault in {episode_id}")
    if fault == "interrupt":  # a backend that raises KeyboardInterrupt itself (a C extension's SIGINT, a bug)
        raise KeyboardInterrupt
    if fault == "hang":
        time.sleep(3600)
    if fault == "segfault":
        os.kill(os.getpid(), signal.SIGSEGV)


class _FaultMixin:
    """A world (mixed in before it) that counts the actions of the current episode and faults at the
    third one of ``fault_episode``; it cannot be built in a worker when ``broken_in_workers``."""

    def __init__(self, settings) -> None:
        refuse_in_workers(settings)
        super().__init__(settings)
        self.fault_settings = settings

    def reset(self, episode, seed):
        self._armed = episode.episode_id == self.fault_settings.fault_episode or getattr(self, "_filling", False)
        self._filling = self._armed and self.fault_settings.fault == "fill"  # a full disk stays full
        self._episode_id = episode.episode_id
        self._n_act = 0
        return super().reset(episode, seed)

    def act(self, command):
        self._n_act += 1
        if self._armed and self._n_act == _FAULT_AT_STEP:
            inject(self.fault_settings.fault, self._episode_id, self.fault_settings.fault_path)
        return super().act(command)


# -- fast family ------------------------------------------------------------------------------


class FaultySimSettings(F.FakeSimSettings):
    fault: Fault = Field("none", description="what goes wrong in fault_episode")
    fault_episode: str = Field("", description="the episode that goes wrong")
    fault_path: str = Field("", description="the file a 'fill' fault writes, the folder a 'remove' fault deletes")
    repeat_ids: bool = Field(False, description="list every episode twice (a broken episode set)")
    broken_in_workers: bool = Field(False, description="cannot be built in a worker process (lists fine in the parent)")


def refuse_in_workers(settings) -> None:
    """Fail to build in a worker process, as a backend whose weights are missing there would."""
    import multiprocessing

    if settings.broken_in_workers and multiprocessing.parent_process() is not None:
        from aecnav_cli.errors import BackendUnavailable

        raise BackendUnavailable("faulty world: weights missing; download them first")


class FaultyWorld(_FaultMixin, F.FakeWorld):
    def episodes(self):
        specs = super().episodes()
        return specs + specs if self.fault_settings.repeat_ids else specs



class FaultyEncoderSettings(F.FakeSettings):
    nan_seed: int | None = Field(None, description="the episode seed whose frames get NaN scores")


class _NanMixin:
    """An encoder (mixed in before it) whose frames score NaN, scene and patches, in the episode whose
    seed is ``nan_seed``."""

    def __init__(self, settings) -> None:
        super().__init__(settings)
        self.nan_seed = settings.nan_seed
        self.poisoned = False

    def reset(self, goal, confusers, seed) -> None:
        super().reset(goal, confusers, seed)
        self.poisoned = seed == self.nan_seed

    def encode(self, obs) -> Features:
        f = super().encode(obs)
        if self.poisoned:
            nan_patches = None if f.patch_scores is None else np.full_like(f.patch_scores, np.nan)
            return dataclasses.replace(f, scene_score=float("nan"), patch_scores=nan_patches)
        return f


class FaultyEncoder(_NanMixin, F.FakeEncoder):
    """The bench fake encoder with NaN scores in one episode (:class:`_NanMixin`)."""


class PerceivingAgent(F.FakeAgent):
    """The bench fake agent, perceiving through the method's ``perceive`` (which validates encoders)."""

    def __init__(self, nav, encoder, detector) -> None:
        super().__init__(nav, encoder, detector)
        self.gate = Gate(GateConfig())

    def _perceive(self, obs) -> None:
        perceive(obs, self.encoder, self.detector, self.gate)

    def reset(self, goal: str, seed: int) -> None:
        super().reset(goal, seed)
        self.gate.reset()


# -- the embedded world and the oracle encoder --------------------------------------------------


class FaultyProceduralSettings(ProceduralSettings):
    fault: Fault = Field("none", description="what goes wrong in fault_episode")
    fault_episode: str = Field("", description="the episode that goes wrong")
    fault_path: str = Field("", description="the file a 'fill' fault writes, the folder a 'remove' fault deletes")
    broken_in_workers: bool = Field(False, description="cannot be built in a worker process (lists fine in the parent)")


class FaultyOracleSettings(OracleEncoderSettings):
    nan_seed: int | None = Field(None, description="the episode seed whose frames get NaN scores")


class StartupSettings(F.FakeSettings):
    trust_remote_code: bool = Field(False, description="allow the (pretend) remote code")
    needs_trust: bool = Field(False, description="refuse to build without trust_remote_code, as c-radio-v4 does")
    start_sleep_s: float = Field(0.0, ge=0, le=60, description="seconds a worker takes to build it")
    atexit_sleep_s: float = Field(0.0, ge=0, le=60, description="seconds an atexit callback of the worker takes "
                                  "(a library flushing at exit), registered before it refuses")


class StartupEncoder(F.FakeEncoder):
    """The fake encoder, slow to build in a worker, or refusing without ``--trust-remote-code``."""

    def __init__(self, settings: StartupSettings) -> None:
        import multiprocessing

        from aecnav_cli.trust import require_trust

        if settings.atexit_sleep_s and multiprocessing.parent_process() is not None:
            import atexit

            atexit.register(time.sleep, settings.atexit_sleep_s)
        if settings.needs_trust:
            require_trust(settings, "encoder startup", "it would run hubconf.py of a pretend repository")
        if multiprocessing.parent_process() is not None:
            time.sleep(settings.start_sleep_s)
        super().__init__(settings)


class FloodSettings(F.FakeSettings):
    n_detections: int = Field(3000, ge=0, description="full-frame detections returned per call")


class FloodDetector(F.FakeDetector):
    """A detector that returns ``n_detections`` full-frame detections on every frame (a broken backend)."""

    def __init__(self, settings: FloodSettings) -> None:
        super().__init__(settings)
        self.n = settings.n_detections
        self.calls = 0

    def reset(self, goal, confusers, seed) -> None:
        self.rng = np.random.default_rng(seed)

    def detect(self, obs, features):
        from aecnav_cli.kinds import Detection

        self.calls += 1
        full = np.ones(obs.depth_m.shape, dtype=bool)  # one array shared by all: the cost is the method's
        scores = self.rng.uniform(size=(self.n, 2))
        return [Detection(full, float(g), float(c)) for g, c in scores]


# -- registration ------------------------------------------------------------------------------

_HERE = "tests.robustness.faults"


@hookimpl
def register_backends(register):
    register("sim", "faulty", settings=FaultySimSettings, factory=f"{_HERE}:FaultyWorld", description="fake world with one faulty episode")
    register("encoder", "faulty", settings=FaultyEncoderSettings, factory=f"{_HERE}:FaultyEncoder", description="fake encoder, NaN in one episode")
    register("detector", "fake", settings=F.FakeSettings, factory="tests.bench.bench_fakes:FakeDetector", description="fake")
    register("encoder", "startup", settings=StartupSettings, factory=f"{_HERE}:StartupEncoder",
             description="fake encoder: slow to start, or needing --trust-remote-code")
    register("detector", "flood", settings=FloodSettings, factory=f"{_HERE}:FloodDetector",
             description="thousands of full-frame detections per frame")
    register("sim", "faulty-procedural", settings=FaultyProceduralSettings, factory=f"{_HERE}_real:FaultyProceduralWorld",
             description="the embedded world with one faulty episode")
    register("encoder", "faulty-oracle", settings=FaultyOracleSettings, factory=f"{_HERE}_real:FaultyOracleEncoder",
             description="the oracle encoder, NaN in one episode")


def faulty_registry():
    """A registry holding only this plugin's backends."""
    from aecnav_cli.registry import Registry

    reg = Registry()
    reg.add_module(sys.modules[__name__], "test-faults")
    return reg


def faulty_config(*, fault: str = "none", fault_episode: str = "ep001", nan_seed: int | None = None,
                  n_episodes: int = 4, step_sleep_s: float = 0.0, repeat_ids: bool = False, **run):
    """A RunConfig of the fast family: ``n_episodes`` fake episodes, one faulty."""
    from aecnav_cli.config import build_config

    data = {"sim": {"type": "faulty", "n_episodes": n_episodes, "fault": fault, "fault_episode": fault_episode,
                    "step_sleep_s": step_sleep_s, "repeat_ids": repeat_ids},
            "encoder": {"type": "faulty", "nan_seed": nan_seed}, "detector": {"type": "fake"},
            "nav": {"control": {"max_steps": 30}}, "run": {"workers": 1, "seed": 0, **run}}
    return build_config(data, faulty_registry())


def make_runner(cfg):
    """The picklable runner factory of the fast family."""
    from aecnav_cli.episode.runner import EpisodeRunner

    return EpisodeRunner(cfg, registry=faulty_registry(), agent_factory=PerceivingAgent)


def hanging_runner(cfg):
    """A runner factory that never finishes building (a backend stuck while it loads)."""
    time.sleep(3600)


def dying_once_runner(cfg):
    """A runner factory whose first worker (the one that creates $AECNAV_TEST_DIE_ONCE) is killed
    while it starts up; every other worker starts normally."""
    try:
        fd = os.open(os.environ["AECNAV_TEST_DIE_ONCE"], os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return make_runner(cfg)
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)


def dying_runner(cfg):
    """A runner factory whose worker is killed while it starts up (as the OOM killer would)."""
    os.kill(os.getpid(), signal.SIGKILL)
