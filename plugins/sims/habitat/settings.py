"""Settings of the ``habitat`` sim backend (imports pydantic only, so a config validates without habitat-sim)."""

from __future__ import annotations

import re
from typing import Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from aecnav_cli.datasets.select import RANGE_RE


class HabitatSettings(BaseModel):
    """Habitat ObjectNav: the paper's rig (habitat-lab's objectnav_hm3d.yaml), episodes from the official files."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    dataset: Literal["hm3d_v2", "mp3d", "ovon", "aecnav_procedural"] = Field(
        "hm3d_v2", description="benchmark: sets the episode file layout, the split names and the success distance "
        "(aecnav_procedural: the embedded houses written by `aecnav sim export --format habitat`)")
    split: Optional[str] = Field(None, min_length=1, description="split folder to run; null = the paper's (val, val, val_unseen)")
    data_root: str = Field(".", description="folder that holds habitat-lab's data/ (data/datasets, data/scene_datasets)")
    episodes_file: Optional[str] = Field(
        None, description="episode file ({split}.json.gz, shards in content/ beside it); null = the benchmark's under data_root")
    scenes_dir: Optional[str] = Field(None, description="scene datasets folder; null = <data_root>/data/scene_datasets")
    episodes: Optional[str] = Field(
        None, description="range of the selected episodes: 'A:B' as a Python slice ('0:100' = the first 100) or [A, B]; "
        "quote A:B in YAML (unquoted, YAML reads 10:20 as the number 620); null = all")
    scenes: tuple[str, ...] = Field(
        (), description="run only these scenes (a scene_id, its file name, or a name such as TEEsavR23oF); empty = all")
    goal_categories: tuple[str, ...] = Field(
        (), description="run only episodes whose goal is one of these categories (aecnav run --target sets it); empty = all")
    width: int = Field(640, ge=16, le=4096, description="RGB-D width in pixels (Habitat ObjectNav: 640)")
    height: int = Field(480, ge=16, le=4096, description="RGB-D height in pixels (Habitat ObjectNav: 480)")
    hfov_deg: float = Field(79.0, gt=10.0, lt=170.0, description="horizontal field of view, degrees (Habitat ObjectNav: 79)")
    camera_height: float = Field(0.88, gt=0.0, le=3.0, description="camera height over the agent's base, metres (Habitat: 0.88)")
    depth_min: float = Field(0.5, ge=0.0, le=10.0, description="closer depth readings are clipped up to this, as habitat-lab does, metres (Habitat: 0.5)")
    depth_max: float = Field(5.0, gt=0.0, le=100.0, description="farther depth readings are clipped to this, metres (Habitat: 5.0)")
    agent_radius: float = Field(0.18, gt=0.0, le=2.0, description="agent radius, metres (Habitat ObjectNav: 0.18)")
    agent_height: float = Field(0.88, gt=0.0, le=3.0, description="agent height, metres (Habitat ObjectNav: 0.88)")
    forward_step_m: float = Field(0.25, gt=0.0, le=2.0, description="length of MOVE_FORWARD, metres (Habitat: 0.25)")
    turn_deg: float = Field(30.0, gt=0.0, le=180.0, description="angle of TURN_LEFT / TURN_RIGHT, degrees (Habitat: 30)")
    max_episode_steps: int = Field(500, ge=1, le=100_000, description="actions after which the episode ends unscored as a stop (Habitat: 500)")
    success_distance: Optional[float] = Field(
        None, gt=0.0, le=10.0, description="STOP within this geodesic distance of a view point succeeds, metres; "
        "null = the benchmark's (ObjectNav 0.1, OVON 0.25)")
    allow_sliding: bool = Field(False, description="slide along walls on collision (habitat-lab ObjectNav: False)")
    recompute_navmesh: bool = Field(
        False, description="recompute the navmesh for agent_radius / agent_height (habitat-lab >= 0.2.5 does); False uses "
        "the scene's baked navmesh as habitat-lab 0.2.4 (VLFM's version) does")
    gpu_device_id: Optional[int] = Field(
        None, ge=-1, le=64, description="CUDA device for rendering; -1 = CPU (EGL/Mesa llvmpipe, habitat-sim >= 0.3.2 only, "
        "slow); null = 0 when an NVIDIA device is present (/dev/nvidia0), else -1")
    semantic_sensor: bool = Field(
        True, description="render the semantic sensor: ground truth (Observation.truth) for metrics and the oracle backends")
    action_duration_s: float = Field(0.25, gt=0.0, le=60.0, description="simulated time one action takes, seconds (Observation.stamp_s)")

    @field_validator("episodes", mode="before")
    @classmethod
    def _range_forms(cls, v: Any) -> Any:
        """[A, B] and YAML's reading of an unquoted ``A:`` (a mapping {A: None}) as 'A:B'; a number is refused."""
        if isinstance(v, (list, tuple)) and len(v) == 2 and all(x is None or (isinstance(x, int) and not isinstance(x, bool)) for x in v):
            return ":".join("" if x is None else str(x) for x in v)
        if isinstance(v, dict) and len(v) == 1:
            (k, val), = v.items()
            if isinstance(k, int) and (val is None or isinstance(val, int)):
                return f"{k}:{'' if val is None else val}"
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            raise ValueError(f"got the number {v}: YAML reads an unquoted A:B such as 10:20 as a base-60 number; "
                             "quote it ('10:20') or write [10, 20]")
        return v

    @field_validator("episodes")
    @classmethod
    def _range(cls, v: Optional[str]) -> Optional[str]:
        if v is not None and not RANGE_RE.match(v):
            raise ValueError(f"expected A:B as a Python slice (0:100, 100:, :50), got {v[:40]!r}")
        return v

    @field_validator("scenes", "goal_categories")
    @classmethod
    def _names(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if any(not s.strip() for s in v):
            raise ValueError("names must be non-empty")
        return v

    @field_validator("split")
    @classmethod
    def _split(cls, v: Optional[str]) -> Optional[str]:
        if v is not None and not re.fullmatch(r"[A-Za-z0-9_.-]+", v):
            raise ValueError(f"a split is a folder name such as val or val_unseen, got {v[:40]!r}")
        return v

    @model_validator(mode="after")
    def _check(self) -> "HabitatSettings":
        if self.depth_min >= self.depth_max:
            raise ValueError(f"depth_min ({self.depth_min}) must be below depth_max ({self.depth_max})")
        if self.camera_height > self.agent_height + 1e-9:
            raise ValueError(f"camera_height ({self.camera_height}) is above agent_height ({self.agent_height})")
        return self

    def target_categories(self) -> tuple[str, ...]:
        """What ``aecnav run --target`` may name: the benchmark's categories (HM3D 6, MP3D 21); for the
        open-vocabulary OVON, the categories of the episode file when it can be read (else none)."""
        from aecnav_cli.datasets.layouts import BENCHMARKS, episode_file

        bench = BENCHMARKS[self.dataset]
        if bench.categories:
            return bench.categories
        try:
            from aecnav_cli.datasets.objectnav import read_objectnav

            path = self.episodes_file or episode_file(bench, self.split or bench.split, self.data_root)
            return tuple(sorted({e.object_category for e in read_objectnav(path).episodes}))
        except Exception:  # noqa: BLE001 - no file yet: nothing to offer, the run itself reports the file
            return ()

    def resolved_gpu_device_id(self) -> int:
        """``gpu_device_id``, or 0 when an NVIDIA device node exists and -1 (CPU rendering) when none does."""
        if self.gpu_device_id is not None:
            return self.gpu_device_id
        import os

        return 0 if os.path.exists("/dev/nvidia0") else -1

    def resolved_success_distance(self) -> float:
        """``success_distance``, or the benchmark's."""
        from aecnav_cli.datasets.layouts import BENCHMARKS

        return self.success_distance if self.success_distance is not None else BENCHMARKS[self.dataset].success_distance
