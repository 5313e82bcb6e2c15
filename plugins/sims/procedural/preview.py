"""``aecnav sim preview``: the start view of an episode (RGB, depth, instances) and a top-down plan."""

from __future__ import annotations

import math
import os
import tempfile
import zlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from aecnav_plugins.sims.procedural.house import describe
from aecnav_plugins.sims.procedural.settings import ProceduralSettings

PX_PER_M = 40
ROOM_TINT = {"living_room": (200, 225, 245), "kitchen": (215, 245, 215), "bedroom": (240, 215, 235), "bathroom": (245, 240, 200),
             "office": (225, 225, 250), "hallway": (230, 230, 230), "dining_room": (250, 225, 205)}


def category_color(name: str) -> tuple[int, int, int]:
    """A stable colour per category (crc32, not Python's randomised hash)."""
    h = zlib.crc32(name.encode())
    return (60 + h % 180, 60 + (h >> 8) % 180, 60 + (h >> 16) % 180)


def _write_png(path: Path, rgb: np.ndarray) -> Path:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".png")
    os.close(fd)
    if not cv2.imwrite(tmp, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        os.unlink(tmp)
        raise OSError(f"cannot write {path}")
    os.replace(tmp, path)
    return path


def depth_image(depth_m: np.ndarray, depth_max: float) -> np.ndarray:
    """(H, W, 3) uint8 colour-mapped depth; invalid (0) pixels black."""
    d8 = np.clip(depth_m / depth_max * 255, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(255 - d8, cv2.COLORMAP_TURBO), cv2.COLOR_BGR2RGB)
    rgb[depth_m <= 0] = 0
    return rgb


def instance_image(ids: np.ndarray, categories: dict[int, str], rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: instances in their category colour (shaded per instance), structure as dim grey."""
    lut = np.zeros((max(categories, default=0) + 1, 3), np.float32)
    for i, c in categories.items():
        lut[i] = np.array(category_color(c)) * (0.8 + 0.4 * ((i * 2654435761) % 97) / 97)
    out = lut[ids]
    grey = rgb.mean(2, keepdims=True) * 0.35
    return np.where(ids[..., None] > 0, np.clip(out, 0, 255), grey).astype(np.uint8)


def plan_image(scene, start_xyyaw: tuple[float, float, float], goal_ids: list[int], view_points: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 top-down plan, north up: rooms, walls, furniture, goals (red), view points, start (blue)."""
    house = scene.house
    sx, sy = house.size_m
    m = 20
    h, w = int(sy * PX_PER_M) + 2 * m, int(sx * PX_PER_M) + 2 * m
    img = np.full((h, w, 3), 255, np.uint8)

    def px(xy):
        xy = np.asarray(xy, float)
        return np.stack([m + xy[..., 0] * PX_PER_M, h - m - xy[..., 1] * PX_PER_M], -1)

    for r, c in np.argwhere(house.grid >= 0):
        tint = ROOM_TINT.get(house.rooms[int(house.grid[r, c])].type, (235, 235, 235))
        p0, p1 = px([c, r + 1]).astype(int), px([c + 1, r]).astype(int)
        cv2.rectangle(img, tuple(p0), tuple(p1), tint, -1)
    nav = cv2.resize(scene.nav.navigable[::-1].astype(np.uint8), (w - 2 * m, h - 2 * m), interpolation=cv2.INTER_NEAREST)
    inner = img[m:h - m, m:w - m]
    inner[nav > 0] = (inner[nav > 0] * 0.93).astype(np.uint8)
    for wall in (w for w in house.walls if w.z_range[0] < 0.1):  # lintels over doors are not drawn
        cv2.fillPoly(img, [np.round(px(wall.footprint_xy()) * 16).astype(np.int32)], (60, 60, 60), cv2.LINE_AA, 4)
    for inst in sorted(house.instances, key=lambda i: i.position[2]):
        color = (230, 30, 30) if inst.id in goal_ids else category_color(inst.category)
        for p in inst.parts:
            cv2.fillPoly(img, [np.round(px(p.footprint_xy()) * 16).astype(np.int32)], color, cv2.LINE_AA, 4)
    for q in px(view_points[:, :2]).astype(int) if len(view_points) else []:
        cv2.circle(img, tuple(q), 1, (40, 170, 60), -1)
    for inst in house.instances:
        lo, hi = inst.bounds()
        q = px((lo[:2] + hi[:2]) / 2).astype(int)
        label = inst.category if inst.id in goal_ids else inst.category[:10]
        cv2.putText(img, label, (q[0] - 12, q[1] + 3), cv2.FONT_HERSHEY_SIMPLEX, 0.28 if inst.id not in goal_ids else 0.4,
                    (150, 0, 0) if inst.id in goal_ids else (30, 30, 30), 1, cv2.LINE_AA)
    for room in house.rooms:
        cells = np.argwhere(house.grid == room.id)
        q = px(cells.mean(0)[::-1] + 0.5).astype(int)
        cv2.putText(img, room.type.replace("_", " "), (q[0] - 25, q[1]), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (90, 90, 160), 1, cv2.LINE_AA)
    x, y, yaw = start_xyyaw
    q = px([x, y]).astype(int)
    tip = px([x + 0.6 * math.cos(yaw), y + 0.6 * math.sin(yaw)]).astype(int)
    cv2.circle(img, tuple(q), 7, (30, 60, 220), -1)
    cv2.arrowedLine(img, tuple(q), tuple(tip), (30, 60, 220), 2, cv2.LINE_AA, tipLength=0.35)
    return img


def write_preview(settings: ProceduralSettings, seed: int, out_dir: Path) -> dict[str, Any]:
    """Write rgb.png, depth.png, instances.png (the first episode's start view) and plan.png of house 0 of set ``seed``.

    Returns {"rgb", "depth", "instances", "plan": Path, "description": str (printable summary)}.
    """
    from aecnav_plugins.sims.procedural.world import ProceduralWorld

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    s = settings.model_copy(update={"seed": int(seed), "num_scenes": 1, "episodes_per_scene": 1, "episodes_file": None})
    world = ProceduralWorld(s)
    episodes = world.episodes()
    if not episodes:
        raise ValueError(f"house 0 of seed {seed} admits no episode for goal categories {list(s.goal_categories)}")
    ep = episodes[0]
    obs = world.reset(ep, 0)
    scene = world.scene(ep.scene_id)
    goals = scene.goals(ep.object_category)
    vps = np.concatenate([g.view_points for g in goals])
    paths = {
        "rgb": _write_png(out_dir / "rgb.png", obs.rgb),
        "depth": _write_png(out_dir / "depth.png", depth_image(obs.depth_m, s.depth_max)),
        "instances": _write_png(out_dir / "instances.png", instance_image(obs.truth.instance_ids, obs.truth.categories, obs.rgb)),
        "plan": _write_png(out_dir / "plan.png", plan_image(scene, (ep.start_position[0], ep.start_position[1], ep.start_yaw_rad),
                                                            [g.object_id for g in goals], vps)),
    }
    visible = sorted({obs.truth.categories[i] for i in np.unique(obs.truth.instance_ids) if i > 0})
    text = (f"{describe(scene.house)}\nepisode {ep.episode_id}: find '{ep.object_category}' "
            f"({len(goals)} instance(s), geodesic {ep.info['geodesic_distance']:.2f} m) from "
            f"({ep.start_position[0]:.2f}, {ep.start_position[1]:.2f}) in the {ep.info['start_room_type']}, "
            f"heading {math.degrees(ep.start_yaw_rad):.0f} deg\nin view at the start: {', '.join(visible) or 'nothing'}\n"
            + "\n".join(f"{k}: {v}" for k, v in paths.items()))
    world.close()
    return {**paths, "description": text}
