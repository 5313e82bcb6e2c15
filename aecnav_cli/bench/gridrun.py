"""Run an ablation's variants episode by episode, so that they share the world's rendered frames.

The variants of a grid start every episode at the same pose and take the same first steps: the
initial turn, then the same decisions until their settings part them. The embedded world renders a
pose to the same frame every time and keeps recent frames in its frame cache. Run variant after
variant, each variant renders every frame of every episode again. Run here, a worker takes the
variants of one episode one after another on one world, whose frame cache (raised to hold
``GRID_CACHE_FRAMES`` frames) then serves a later variant the frames an earlier one rendered. On 6
episodes x the first 8 variants of the paper grid at 640x480, 75 % of the frames were repeats of
one the episode's earlier variants had rendered, against 5 % within a variant
(``benchmarks/grid_frames.py``); on one long episode (about 400 steps a variant) of 14 of its
variants, a cache of 134, 268 and 537 frames served 62, 72 and 79 % of the frames. The frames, and
so the results, are the same either way.

Only variants that differ in ``nav`` alone share a world: the same world, encoder, detector and
run settings (a group). Each worker builds the group's world, encoder and detector once, and an
agent of its variant for each task. The tasks go out episode by episode, each variant of an
episode in turn, to whichever worker is free; each result goes to its variant's folder exactly as
:func:`~aecnav_cli.bench.benchmark.run_benchmark` writes it (locked, resumable, summarised), and a
timed-out or crashed task is recorded for its variant alone.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import check_episode_list, list_episodes, prepare_dir, wait_for_workers
from aecnav_cli.bench.executors import LocalPool
from aecnav_cli.bench.lock import FolderLock
from aecnav_cli.episode.runner import EpisodeRunner
from aecnav_cli.bench.summary import write_summary
from aecnav_cli.errors import AecnavError
from aecnav_cli.kinds import EpisodeSpec

GRID_CACHE_FRAMES = 256
"""Frames a grid worker's world caches (1.4 GB at 640 x 480, 18 bytes a pixel): an episode's frames,
of every variant, for the variants after the first. A world whose cache is off (``frame_cache_mb``
0) keeps it off."""

VariantProgress = Callable[[int, int, int, "dict | None"], None]
"""``progress(variant, done, total, result)``, as :data:`~aecnav_cli.bench.benchmark.Progress` per variant."""


def group_key(cfg: Any) -> str:
    """What variants must share to share a world: every section but ``nav``."""
    data = cfg.to_data()
    return json.dumps({k: v for k, v in data.items() if k != "nav"}, sort_keys=True, default=str)


@dataclass(frozen=True)
class VariantTask:
    """One episode of one variant: what a grid worker is sent."""

    variant: int
    spec: EpisodeSpec

    @property
    def result_tags(self) -> dict[str, int]:
        """What a result of this task carries besides the episode's fields (`failed_result` adds them too)."""
        return {"variant": self.variant}

    @property
    def episode_id(self) -> str:
        return self.spec.episode_id

    @property
    def scene_id(self) -> str:
        return self.spec.scene_id

    @property
    def object_category(self) -> str:
        return self.spec.object_category


class GridRunner:
    """A worker's runner for a group: one world, encoder and detector for all its variants, and for
    each task an agent of the task's variant (built anew: an agent is reset for every episode anyway,
    and one at a time keeps a worker's memory that of one agent, not of one per variant)."""

    def __init__(self, cfgs: list[Any], cache_frames: int = GRID_CACHE_FRAMES) -> None:
        from aecnav_cli.registry import get_registry

        self.cfgs = list(cfgs)
        self._registry, first = get_registry(), self.cfgs[0]
        self._shared: dict[str, Any] = {}
        try:
            self._shared["world"] = self._registry.create(first.world_kind, first.world)
            self._shared["encoder"] = self._registry.create("encoder", first.encoder)
            self._shared["detector"] = self._registry.create("detector", first.detector)
            world = self._shared["world"]
            cache, camera = getattr(world, "frame_cache", None), getattr(world, "camera", None)
            if cache is not None and camera is not None and getattr(cache, "budget_bytes", 0) > 0:  # 0: the user turned it off
                # depth 4, instance 4 and room 2 bytes a pixel, and the hits (8) its colour is shaded from when read
                frame = 18 * camera.width * camera.height
                cache.budget_bytes = max(cache.budget_bytes, int(cache_frames) * frame)
            for v in range(len(self.cfgs)):  # every variant's agent builds: a bad one fails the start, not its episodes
                self._runner(v).close()
        except BaseException:
            self.close()
            raise

    @property
    def world(self) -> Any:
        """The world every variant's episodes run in."""
        return self._shared["world"]

    def episodes(self) -> list[EpisodeSpec]:
        """The group's episodes (the first variant's run.episodes of the shared world's set)."""
        return self._runner(0).episodes()

    def _runner(self, variant: int) -> EpisodeRunner:
        return EpisodeRunner(self.cfgs[variant], registry=self._registry, shared=self._shared)

    def run(self, task: VariantTask, **kwargs: Any) -> dict[str, Any]:
        runner = self._runner(task.variant)
        try:
            result = runner.run(task.spec, **kwargs)
        finally:
            runner.close()  # its agent; the backends are shared
        result.update(task.result_tags)
        return result

    def close(self) -> None:
        for backend in self._shared.values():
            try:
                backend.close()
            except Exception:
                pass
        self._shared = {}


class GridRunnerFactory:
    """``factory(cfg) -> GridRunner`` for the worker pool (picklable; the pool's own cfg is the group's first)."""

    def __init__(self, cfgs: list[Any], cache_frames: int = GRID_CACHE_FRAMES) -> None:
        self.cfgs, self.cache_frames = list(cfgs), int(cache_frames)

    def __call__(self, cfg: Any) -> GridRunner:
        return GridRunner(self.cfgs, self.cache_frames)


def run_group(cfgs: list[Any], folders: list[Path], progress: VariantProgress | None = None,
              cache_frames: int = GRID_CACHE_FRAMES) -> None:
    """Run the variants ``cfgs`` (one group: `group_key` equal) into ``folders``, episode by episode.

    Each folder is a results folder as ``run_benchmark`` makes it; one that holds a run is resumed.
    """
    if len({group_key(c) for c in cfgs}) != 1:
        raise ValueError("run_group runs variants that differ in nav alone; group them with group_key")
    folders = [Path(f) for f in folders]
    locks: list[FolderLock] = []
    made: list[Path] = []  # folders this call created
    wrote: list[Path] = []  # the files it wrote in folders that held no run
    try:
        for cfg, folder in zip(cfgs, folders):
            if folder.exists() and not folder.is_dir():
                raise AecnavError(f"{folder} is a file, not a folder; give the ablation another --out")
            if not folder.exists():
                made.append(folder)
            folder.mkdir(parents=True, exist_ok=True)
            lock = FolderLock(folder)
            lock.acquire()
            locks.append(lock)
            resume = (folder / R.CONFIG_FILE).exists()
            if not resume and not (folder / R.EPISODES_FILE).exists():
                wrote += [folder / R.CONFIG_FILE, folder / R.VERSIONS_FILE]
            prepare_dir(cfg, folder, resume=resume)
        _run_tasks(cfgs, folders, progress, cache_frames)
    except BaseException:
        for path in wrote:
            if not (path.parent / R.EPISODES_FILE).exists():  # nothing ran there: leave no trace
                path.unlink(missing_ok=True)
        raise
    finally:
        for folder in folders:
            if (folder / R.EPISODES_FILE).exists():
                write_summary(folder)  # also after Ctrl-C or a failure: the summary of what finished
        for lock in locks:
            lock.release()
        for folder in reversed(made):
            if folder.exists() and not any(folder.iterdir()):
                folder.rmdir()


def _run_tasks(cfgs: list[Any], folders: list[Path], progress: VariantProgress | None, cache_frames: int) -> None:
    first = cfgs[0]
    specs = list_episodes(first)
    check_episode_list(specs, first)
    done = [{r["episode_id"] for r in R.read_episodes(f / R.EPISODES_FILE)} for f in folders]
    tasks = [VariantTask(v, s) for s in specs for v in range(len(cfgs)) if s.episode_id not in done[v]]
    n_done = [sum(s.episode_id in d for s in specs) for d in done]
    if progress is not None:
        for v in range(len(cfgs)):
            progress(v, n_done[v], len(specs), None)
    if not tasks:
        return

    def on_result(result: dict) -> None:
        v = int(result.pop("variant"))
        R.append_jsonl(folders[v] / R.EPISODES_FILE, result)
        n_done[v] += 1
        if progress is not None:
            progress(v, n_done[v], len(specs), result)

    def kwargs_for(task: VariantTask) -> dict[str, Any]:
        record = cfgs[task.variant].run.record
        return {"record_frames": None, "recording_dir": folders[task.variant] / "recordings" if record else None}

    pool = LocalPool(first, max(1, min(first.run.workers, len(tasks))), GridRunnerFactory(cfgs, cache_frames))
    finished = False
    try:
        wait_for_workers(pool, first)
        pool.run_specs(tasks, on_result, kwargs_for)
        finished = True
    finally:
        pool.close(wait=finished)
