"""Recording an episode: one step-log record per agent step, and the video rendered from the records.

The runner creates an :class:`EpisodeRecorder` only when ``run.record`` is true, calls
:meth:`EpisodeRecorder.add_step` after every ``agent.step`` and :meth:`EpisodeRecorder.close` at the
end of the episode; a run that does not record runs none of this module.

The recorder reads the agent's public state (see :func:`agent_state`): ``maps`` (obstacles,
explored, value, confidence, bounds), ``explorer`` (frontiers and the chosen ``current``),
``controller.path_cells``, ``evidence.clusters`` and ``committed()``, ``gate`` and
``snapshot()``. The detections and features of the step come from ``agent.last_detections`` /
``agent.last_features`` when the agent keeps them; otherwise a passive tap around
``agent.encoder``/``agent.detector`` (installed at the first step, removed by ``close``) keeps them.
Which cluster a detection joined comes from ``evidence.last_assignments`` when the evidence module
exposes it, else from re-associating the detection's points with the updated clusters.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from aecnav_cli.kinds import Observation
from aecnav_cli.viz import steplog as S
from aecnav_cli.viz.frame import render_frame, render_layout
from aecnav_cli.viz.legend import plan_north_rad
from aecnav_cli.viz.paths import safe_name
from aecnav_cli.viz.video import Mp4Writer, have_ffmpeg, write_gif

MAP_MARGIN_CELLS = 10
"""The map crop is the box of explored cells (and goal instances) plus this margin."""
MIN_VALUE_SPAN = 0.05
"""The value heat layer spans at least this much score (cosine units), so noise on a flat map stays dark."""
MAX_FRONTIER_CELLS = 300
"""Frontier segments are stored with at most this many cells (evenly subsampled)."""
MAX_CLUSTER_CELLS = 600
"""Clusters are stored as at most this many distinct top-down cells."""
DEPTH_MAX_SIDE = 160
"""The stored depth image (for the 3-D view's point cloud) is subsampled to at most this many pixels a side."""


def depth_stride(width: int, height: int) -> int:
    """The pixel stride that brings a ``width`` x ``height`` depth image to at most DEPTH_MAX_SIDE a side."""
    return max(1, math.ceil(max(int(width), int(height)) / DEPTH_MAX_SIDE))


def small_depth_mm(depth_m: np.ndarray, stride: int) -> np.ndarray:
    """depth_m: (H, W) float metres, 0 = invalid -> (ceil(H / stride), ceil(W / stride)) uint16 millimetres.

    Every ``stride``-th pixel, not an average: an average would invent depths between an edge's sides.
    """
    d = np.asarray(depth_m, np.float32)[::stride, ::stride]
    return np.round(np.clip(np.nan_to_num(d, nan=0.0, posinf=0.0), 0.0, 65.535) * 1000.0).astype(np.uint16)


def _subsample(a: np.ndarray, n: int) -> np.ndarray:
    return a if len(a) <= n else a[np.linspace(0, len(a) - 1, n).astype(np.int64)]


def _ints(a: Any) -> list:
    return np.asarray(a, np.int64).tolist()


def _goals_xy(goals: Any) -> np.ndarray | None:
    """(G, 2) float64 from a (G, 2) or (G, 3) array, or None."""
    if goals is None:
        return None
    a = np.asarray(goals, np.float64)
    return np.zeros((0, 2)) if a.size == 0 else a.reshape(-1, a.shape[-1])[:, :2]


def _plan_north(obs: Observation) -> float | None:
    """Where the house plan's up lies in the episode frame (radians), when the world tells it."""
    north = plan_north_rad(getattr(obs.truth, "extra", None) if obs.truth is not None else None)
    return None if north is None else round(north, 5)


def _floats(a: Any, nd: int = 4) -> list:
    return np.round(np.asarray(a, np.float64), nd).tolist()


class _PerceptionTap:
    """Passive wrapper of an encoder or detector that keeps its last output (recording fallback)."""

    def __init__(self, inner: Any, counter: list[int]):
        self._inner, self._counter = inner, counter
        self.last: Any = None
        self.stamp = -1

    def encode(self, obs):
        out = self._inner.encode(obs)
        self._counter[0] += 1
        self.last, self.stamp = out, self._counter[0]
        return out

    def detect(self, obs, features):
        out = self._inner.detect(obs, features)
        self.last, self.stamp = out, self._counter[0]
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def _associate(evidence: Any, detections: list, obs: Observation) -> list[int | None]:
    """Cluster id each detection joined: ``evidence.last_assignments`` if it exists, else the cluster
    nearest to the detection's centroid (within r_assoc) among the updated clusters."""
    last = getattr(evidence, "last_assignments", None)
    if last is not None and len(last) == len(detections):
        return [None if a is None else int(a) for a in last]
    cfg = getattr(evidence, "cfg", None)
    clusters = list(getattr(evidence, "clusters", []) or [])
    out: list[int | None] = []
    for det in detections:
        if cfg is None or not clusters or not hasattr(evidence, "instance_points") \
                or max(det.goal_score, det.confuser_score) < cfg.tau_det:
            out.append(None)
            continue
        pts = evidence.instance_points(det, obs)
        if not len(pts):
            out.append(None)
            continue
        cen = pts.mean(axis=0)
        d = [float(c.tree.query(cen)[0]) for c in clusters]
        i = int(np.argmin(d))
        out.append(int(clusters[i].id) if d[i] < cfg.r_assoc else None)
    return out


def map_crop(maps: Any, goal_positions_xy: np.ndarray | None = None) -> tuple[int, int, int, int] | None:
    """(r0, r1, c0, c1) half-open: the box of explored cells and goal instances plus MAP_MARGIN_CELLS.

    Searches only inside ``maps.bounds`` (the touched window). None before the first map update.
    """
    n = maps.cfg.size_cells
    b0, b1, b2, b3 = (int(x) for x in maps.bounds)
    if b1 <= b0 or b3 <= b2:
        return None
    win = maps.explored[b0:b1, b2:b3]
    rows, cols = np.flatnonzero(win.any(axis=1)), np.flatnonzero(win.any(axis=0))
    if rows.size:
        r0, r1, c0, c1 = b0 + rows[0], b0 + rows[-1] + 1, b2 + cols[0], b2 + cols[-1] + 1
    else:
        r0, r1, c0, c1 = b0, b1, b2, b3
    if goal_positions_xy is not None and len(goal_positions_xy):
        g = maps.world_to_cell(np.asarray(goal_positions_xy, np.float64).reshape(-1, 2)[:, :2])
        r0, r1 = min(r0, int(g[:, 0].min())), max(r1, int(g[:, 0].max()) + 1)
        c0, c1 = min(c0, int(g[:, 1].min())), max(c1, int(g[:, 1].max()) + 1)
    m = MAP_MARGIN_CELLS
    return max(r0 - m, 0), min(r1 + m, n), max(c0 - m, 0), min(c1 + m, n)


def agent_state(agent: Any, obs: Observation, layout: dict[str, int], detections: list | None,
                features: Any, goal_positions_xy: np.ndarray | None = None) -> dict[str, Any]:
    """The drawable state of the agent after its step on ``obs`` (JSON fields and raw arrays)."""
    rec: dict[str, Any] = {}
    snap = agent.snapshot() if hasattr(agent, "snapshot") else {}
    rec["reason"] = snap.get("reason", getattr(agent, "last_reason", "")) or ""

    # Gate: from the snapshot, else from the gate's counters moving this step.
    gate = getattr(agent, "gate", None)
    gcfg = getattr(gate, "cfg", None)
    rec["gate"] = {
        "open": snap.get("gate_open"),
        "patch_score": snap.get("patch_score", getattr(features, "patch_score", None) if features is not None else None),
        "tau_gate": float(getattr(gcfg, "tau_gate", 0.08)),
        "enabled": bool(getattr(gcfg, "enabled", True)),
        "calls": int(getattr(gate, "calls", 0)),
        "skips": int(getattr(gate, "skips", 0)),
    }
    if rec["gate"]["patch_score"] is not None:
        rec["gate"]["patch_score"] = float(rec["gate"]["patch_score"])
    scene = snap.get("scene_score", getattr(features, "scene_score", None) if features is not None else None)
    rec["scene_score"] = None if scene is None or not math.isfinite(float(scene)) else float(scene)
    ps = getattr(features, "patch_scores", None) if features is not None else None
    rec["patch_scores"] = None if ps is None else np.asarray(ps, np.float16).astype(np.float32)

    # Maps, cropped to the explored cells (and the goal instances) plus a margin.
    maps = agent.maps
    crop = map_crop(maps, goal_positions_xy)
    if crop is not None:
        r0, r1, c0, c1 = crop
        valued = maps.confidence[r0:r1, c0:c1] > 0
        val = maps.value[r0:r1, c0:c1]
        lo, hi = (float(val[valued].min()), float(val[valued].max())) if valued.any() else (0.0, 0.0)
        hi = max(hi, lo + MIN_VALUE_SPAN)  # a flat value map stays flat instead of amplifying float noise
        q = np.zeros(val.shape, np.uint8)
        q[valued] = np.round(np.clip((val[valued] - lo) / (hi - lo), 0.0, 1.0) * 255.0).astype(np.uint8)
        rec["map"] = {"crop": list(crop), "value_range": [round(lo, 6), round(hi, 6)]}
        rec["map_obstacles"] = maps.obstacles[r0:r1, c0:c1].copy()
        rec["map_explored"] = maps.explored[r0:r1, c0:c1].copy()
        rec["map_valued"] = valued
        rec["map_value"] = q
    else:
        rec["map"] = {"crop": None, "value_range": [0.0, 0.0]}

    # Frontiers: only when the explorer ran this step (its list is stale otherwise).
    explorer = getattr(agent, "explorer", None)
    explored_now = snap.get("frontier_target_xy") is not None if snap else True
    fronts = list(getattr(explorer, "frontiers", []) or []) if explored_now else []
    current = getattr(explorer, "current", None)
    rec["frontiers"] = [
        {
            "cells": _ints(_subsample(np.asarray(f.cells).reshape(-1, 2), MAX_FRONTIER_CELLS)),
            "target": _ints(f.target_cell), "utility": round(float(f.utility), 4),
            "semantic": round(float(f.semantic), 4), "info_gain": round(float(f.info_gain), 2),
            "cost_m": round(float(f.cost_m), 3), "chosen": f is current,
        }
        for f in fronts
    ]
    chosen = current if explored_now and any(f is current for f in fronts) else None
    rec["frontier_path"] = _ints(np.asarray(chosen.path_cells).reshape(-1, 2)) if chosen is not None else []
    rec["viewpoints"] = _floats(np.asarray(chosen.viewpoints).reshape(-1, 3)) if chosen is not None else []
    plan = getattr(getattr(agent, "controller", None), "path_cells", None)
    rec["plan_path"] = _ints(np.asarray(plan).reshape(-1, 2)) if plan is not None else []

    # Clusters: top-down cells, belief, commitment.
    evidence = getattr(agent, "evidence", None)
    committed = evidence.committed() if evidence is not None else None
    clusters = []
    for c in list(getattr(evidence, "clusters", []) or []):
        pts = np.asarray(c.points_w).reshape(-1, 3)
        cells = np.unique(maps.world_to_cell(pts[:, :2]), axis=0) if len(pts) else np.zeros((0, 2), np.int64)
        clusters.append({
            "id": int(c.id), "belief": round(float(c.belief), 4),
            "score": round(float(evidence.score(c)), 4) if hasattr(evidence, "score") else round(float(c.belief), 4),
            "committed": committed is not None and c.id == committed.id, "n_obs": int(c.n_obs),
            "label": getattr(c, "best_label", None), "centroid_xy": _floats(pts[:, :2].mean(axis=0)) if len(pts) else None,
            "cells": _ints(_subsample(cells, MAX_CLUSTER_CELLS)),
            # The axis-aligned 3-D box of its points, world metres (the 3-D view draws it).
            "bbox": _floats(np.concatenate([pts.min(axis=0), pts.max(axis=0)])) if len(pts) else None,
        })
    rec["clusters"] = clusters

    # Detections of this step, their masks at the left panel's size and the cluster each joined.
    H, W = layout["panel_h"], layout["left_w"]
    dets = list(detections or [])
    assigned = _associate(evidence, dets, obs) if evidence is not None and dets else []
    rec["detections"] = [
        {"goal_score": round(float(d.goal_score), 4), "confuser_score": round(float(d.confuser_score), 4),
         "confuser_label": d.confuser_label, "cluster_id": a}
        for d, a in zip(dets, assigned)
    ]
    if dets:
        rec["masks"] = np.stack([
            cv2.resize(np.asarray(d.mask, np.uint8), (W, H), interpolation=cv2.INTER_NEAREST).astype(bool) for d in dets
        ])
    else:
        rec["masks"] = None
    return rec


class EpisodeRecorder:
    """Writes the step log (and, with ``video``, the video) of one episode under ``out_dir``.

    Files: ``out_dir/<episode>/`` (the step log, docs/recordings.md) and ``out_dir/<episode>.mp4``
    (``.gif`` when imageio-ffmpeg is missing). Both stream: each step's record goes to disk as it is
    made (MP4 frames are encoded as steps arrive; a GIF is rendered from the log in ``close``), and
    the recorder keeps only the latest record and frame, so its memory does not grow with the episode.
    With ``log=False`` (or ``out_dir=None``) it writes nothing and only builds :attr:`last_record`.
    """

    def __init__(self, out_dir: Path | None, episode_id: str, *, video: bool = True, fps: int = 4, log: bool = True):
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.episode_id = str(episode_id)
        self.log_dir = self.out_dir / safe_name(self.episode_id) if self.out_dir is not None else None
        self.log = bool(log) and self.out_dir is not None
        """False: write nothing, only keep :attr:`last_record` (the live 3-D view without a recording)."""
        self.video = bool(video) and self.log
        self.fps = int(fps)
        self.header: dict[str, Any] | None = None
        self.last_record: dict[str, Any] | None = None
        """The record of the latest step, decoded form (what a replay of that step reads)."""
        self.last_frame: np.ndarray | None = None
        """The latest rendered frame (MP4 mode)."""
        self.steps = 0
        self._writer: S.StepLogWriter | None = None
        self._mp4: Mp4Writer | None = None
        self._trajectory: list[list[float]] = []
        self._taps: tuple[Any, Any, Any] | None = None
        self._closed = False

    # -- per step -------------------------------------------------------------------------

    def add_step(self, step: int, obs: Observation, agent: Any, action: Any, stage_ms: dict[str, float] | None,
                 goal_positions_xy: np.ndarray | None = None) -> None:
        """Record the agent's state after it decided ``action`` on ``obs`` at ``step``.

        stage_ms: this step's milliseconds per stage (sensing included, when the runner has it);
        goal_positions_xy: (G, 2) (or (G, 3), z ignored) world metres of the goal instances (ground
        truth), or None.
        """
        if self._closed:
            raise RuntimeError("EpisodeRecorder.add_step after close()")
        if self.header is None:
            self._start(obs, agent)
        assert self.header is not None
        layout = self.header["render"]
        features, detections = self._perception(agent)
        goals = _goals_xy(goal_positions_xy)
        rec = agent_state(agent, obs, layout, detections, features, goals)
        rgb = cv2.resize(np.asarray(obs.rgb, np.uint8), (layout["left_w"], layout["panel_h"]), interpolation=cv2.INTER_AREA)
        rec["rgb"], jpeg = S.jpeg_roundtrip(rgb)
        rec["depth_mm"] = small_depth_mm(obs.depth_m, self.header["depth_stride"])
        name = getattr(action, "name", None) or str(action)
        if stage_ms is None:
            stage_ms = {k: v[-1] for k, v in (getattr(agent, "timings_ms", {}) or {}).items() if len(v)}
        xy = [round(float(v), 4) for v in obs.position_xy]
        self._trajectory.append(xy)
        rec.update(
            step=int(step), action=name, stamp_s=round(float(obs.stamp_s), 4),
            stage_ms={k: round(float(v), 3) for k, v in stage_ms.items()},
            pose={"xy": xy, "yaw": round(float(obs.yaw_rad), 5),
                  "T": _floats(np.asarray(obs.pose_world_from_cam, np.float64)[:3, :4], 5)},
            goals_xy=_floats(goals) if goals is not None else [],
        )
        if self._writer is not None:
            self._writer.append(rec, jpeg)
        # Draw from exactly what a replay reads back (JSON-cleaned fields, decoded arrays).
        live = S.json_part(rec)
        live.update({k: rec.get(k) for k in S.ARRAY_KEYS})
        live["trajectory_xy"] = np.asarray(self._trajectory, np.float64)
        rec = self.last_record = live
        self.steps += 1
        if self._mp4 is not None:
            self.last_frame = render_frame(rec, self.header)
            self._mp4.append(self.last_frame)

    def _start(self, obs: Observation, agent: Any) -> None:
        maps_cfg = agent.maps.cfg
        explore_cfg = getattr(getattr(agent, "explorer", None), "cfg", None)
        evidence_cfg = getattr(getattr(agent, "evidence", None), "cfg", None)
        gate_cfg = getattr(getattr(agent, "gate", None), "cfg", None)
        cam = obs.camera
        self.header = {
            "episode_id": self.episode_id,
            "goal": getattr(agent, "goal", None) or getattr(getattr(agent, "evidence", None), "goal", None),
            "confusers": list(getattr(agent, "confusers", []) or []),
            "cell_size": float(maps_cfg.cell_size), "size_cells": int(maps_cfg.size_cells),
            "tau_gate": float(getattr(gate_cfg, "tau_gate", 0.08)),
            "tau_stop": float(getattr(evidence_cfg, "tau_stop", 1.0)),
            "ray_fov_deg": float(getattr(explore_cfg, "ray_fov_deg", 79.0)),
            "ray_range": float(getattr(explore_cfg, "ray_range", 5.0)),
            "camera": {"width": cam.width, "height": cam.height, "hfov_deg": round(cam.hfov_deg, 3),
                       "fx": round(float(cam.fx), 4), "fy": round(float(cam.fy), 4),
                       "cx": round(float(cam.cx), 4), "cy": round(float(cam.cy), 4)},
            "depth_stride": depth_stride(cam.width, cam.height),
            "fps": self.fps,
            "render": render_layout(cam.width, cam.height),
            "plan_north_rad": _plan_north(obs),
        }
        if self.log:
            self._writer = S.StepLogWriter(self.log_dir, self.header)
            self.header = S.read_header(self.log_dir)
        else:
            self.header = json.loads(json.dumps(S._finite({"format": S.FORMAT, "version": S.VERSION, **self.header})))
        if self.video and have_ffmpeg():
            self._mp4 = Mp4Writer(self.out_dir / f"{safe_name(self.episode_id)}.mp4", self.fps)
        keeps = hasattr(agent, "last_detections") and hasattr(agent, "last_features")
        if not keeps and hasattr(agent, "encoder") and hasattr(agent, "detector"):
            counter = [0]
            enc, det = _PerceptionTap(agent.encoder, counter), _PerceptionTap(agent.detector, counter)
            self._taps = (agent, agent.encoder, agent.detector)
            agent.encoder, agent.detector = enc, det

    def _perception(self, agent: Any) -> tuple[Any, list | None]:
        """(features, detections) of the step just taken, or (None, None) when unknown (first tapped step)."""
        if hasattr(agent, "last_detections") and hasattr(agent, "last_features"):
            return agent.last_features, list(agent.last_detections or [])
        enc, det = agent.encoder, agent.detector
        if not isinstance(enc, _PerceptionTap) or enc.stamp < 0:
            return None, None
        fresh = isinstance(det, _PerceptionTap) and det.stamp == enc.stamp
        return enc.last, list(det.last or []) if fresh else []

    # -- end ------------------------------------------------------------------------------

    def close(self) -> dict[str, Path]:
        """Finish the log and the video; returns ``{"log": <log folder>, "video": <file>}`` (video if any)."""
        if self._closed:
            return self._paths
        self._closed = True
        if self._taps is not None:
            agent, enc, det = self._taps
            agent.encoder, agent.detector = enc, det
        paths: dict[str, Path] = {}
        if self._writer is not None:
            self._writer.close()
            paths["log"] = self.log_dir
            if self._mp4 is not None:
                paths["video"] = self._mp4.close()
            elif self.video and self.steps:
                from aecnav_cli.viz.replay import iter_frames

                paths["video"] = write_gif(iter_frames(self.log_dir), self.out_dir / f"{safe_name(self.episode_id)}.gif", self.fps)
        self._paths = paths
        return paths

    def __enter__(self) -> "EpisodeRecorder":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
