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

from aecnav_cli.files.userfiles import make_user_file
from aecnav_plugins.sims.procedural import annotate as A
from aecnav_plugins.sims.procedural.house import describe
from aecnav_plugins.sims.procedural.settings import ProceduralSettings

PX_PER_M = 64
"""Plan scale: at 64 px/m the object labels of a furnished room fit beside each other."""
ROOM_TINT = {"living_room": (200, 225, 245), "kitchen": (215, 245, 215), "bedroom": (240, 215, 235), "bathroom": (245, 240, 200),
             "office": (225, 225, 250), "hallway": (230, 230, 230), "dining_room": (250, 225, 205)}


def category_color(name: str) -> tuple[int, int, int]:
    """A stable colour per category (crc32, not Python's randomised hash)."""
    h = zlib.crc32(name.encode())
    return (60 + h % 180, 60 + (h >> 8) % 180, 60 + (h >> 16) % 180)


def _write_png(path: Path, rgb: np.ndarray) -> Path:
    """Write an RGB image as PNG through a temp file and ``os.replace``, with the usual file mode."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".png")
    os.close(fd)
    if not cv2.imwrite(tmp, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        os.unlink(tmp)
        raise OSError(f"cannot write {path}")
    make_user_file(tmp)  # mkstemp makes 0600; a picture is an ordinary user file
    os.replace(tmp, path)
    return path


def _pretty(category: str) -> str:
    return category.replace("_", " ")


def depth_image(depth_m: np.ndarray, depth_max: float) -> np.ndarray:
    """(H, W, 3) uint8 colour-mapped depth (turbo, near = red, far = blue); invalid (0) pixels black."""
    d8 = np.clip(depth_m / depth_max * 255, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(255 - d8, cv2.COLORMAP_TURBO), cv2.COLOR_BGR2RGB)
    rgb[depth_m <= 0] = 0
    return rgb


def depth_figure(depth_m: np.ndarray, depth_max: float) -> np.ndarray:
    """The depth image with a colour bar in metres on its right (H, W + bar, 3) uint8."""
    img = depth_image(depth_m, depth_max)
    bar = A.colour_bar(img.shape[0], 0.0, float(depth_max), cv2.COLORMAP_TURBO, unit="m", title="depth",
                       invert=True, note="black: no depth", width=max(96, img.shape[1] // 6),
                       scale=0.45 if img.shape[0] >= 240 else 0.33)
    return np.concatenate([img, bar], axis=1)


def instance_image(ids: np.ndarray, categories: dict[int, str], rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: instances in their category colour (shaded per instance), structure as dim grey."""
    lut = np.zeros((max(categories, default=0) + 1, 3), np.float32)
    for i, c in categories.items():
        lut[i] = np.array(category_color(c)) * (0.8 + 0.4 * ((i * 2654435761) % 97) / 97)
    out = lut[ids]
    grey = rgb.mean(2, keepdims=True) * 0.35
    return np.where(ids[..., None] > 0, np.clip(out, 0, 255), grey).astype(np.uint8)


MIN_LABEL_FRACTION = 0.002
"""An instance gets a label in the instance image when it covers at least this share of the pixels."""


def instance_figure(ids: np.ndarray, categories: dict[int, str], rgb: np.ndarray,
                    labels_out: list | None = None) -> np.ndarray:
    """The instance image with each visible instance's category written at its most interior pixel.

    Larger instances are labelled first; a label that would clip or overlap another is left out.
    labels_out: when a list, receives the placed (text, (x0, y0, x1, y1)) boxes.
    """
    img = instance_image(ids, categories, rgb)
    h, w = ids.shape
    placer = A.LabelPlacer(w, h)
    scale = 0.5 if w >= 480 else 0.33
    found, counts = np.unique(ids[ids > 0], return_counts=True)
    for i, n in sorted(zip(found.tolist(), counts.tolist()), key=lambda t: -t[1]):
        if n < MIN_LABEL_FRACTION * h * w or i not in categories:
            continue
        mask = np.pad((ids == i).astype(np.uint8), 1)  # padded: the image border counts as outside
        dist = cv2.distanceTransform(mask, cv2.DIST_L2, 3)[1:-1, 1:-1]
        y, x = np.unravel_index(int(np.argmax(dist)), dist.shape)
        placer.place(img, _pretty(categories[i]), (x, y), (20, 20, 20), scale, background=(250, 250, 250))
    if labels_out is not None:
        labels_out.extend(placer.placed)
    return img


START_COLOUR = (30, 60, 220)
GOAL_COLOUR = (230, 30, 30)
VIEW_POINT_COLOUR = (40, 170, 60)
WALL_COLOUR = (60, 60, 60)


def plan_image(scene, start_xyyaw: tuple[float, float, float], goal_ids: list[int], view_points: np.ndarray,
               labels_out: list | None = None) -> np.ndarray:
    """(H, W, 3) uint8 top-down plan, north up, with a legend on its right and a 1-5 m scale bar.

    Rooms (tinted by type, named), walls, furniture in its category colour, the goal instances (red),
    the goals' view points (green), the start and heading (blue). Labels never leave the plan nor
    overlap (room names first, then goals, then the other objects by size; a label with no free
    spot is left out, and the legend names every category's colour). labels_out: when a list,
    receives the placed (text, (x0, y0, x1, y1)) boxes, legend entries as ("legend: <label>", box).
    """
    house = scene.house
    sx, sy = house.size_m
    m = 24
    h, w = int(sy * PX_PER_M) + 2 * m + 20, int(sx * PX_PER_M) + 2 * m
    img = np.full((h, w, 3), 255, np.uint8)
    bottom = h - m - 20  # the scale bar goes in the 20 px strip under the plan

    def px(xy):
        xy = np.asarray(xy, float)
        return np.stack([m + xy[..., 0] * PX_PER_M, bottom - xy[..., 1] * PX_PER_M], -1)

    for r, c in np.argwhere(house.grid >= 0):
        tint = ROOM_TINT.get(house.rooms[int(house.grid[r, c])].type, (235, 235, 235))
        p0, p1 = px([c, r + 1]).astype(int), px([c + 1, r]).astype(int)
        cv2.rectangle(img, tuple(p0), tuple(p1), tint, -1)
    y0, x0 = int(px([0, sy])[1]), m
    nav = cv2.resize(scene.nav.navigable[::-1].astype(np.uint8), (int(sx * PX_PER_M), int(sy * PX_PER_M)),
                     interpolation=cv2.INTER_NEAREST)
    inner = img[y0:y0 + nav.shape[0], x0:x0 + nav.shape[1]]
    inner[nav > 0] = (inner[nav > 0] * 0.93).astype(np.uint8)
    for wall in (w_ for w_ in house.walls if w_.z_range[0] < 0.1):  # lintels over doors are not drawn
        cv2.fillPoly(img, [np.round(px(wall.footprint_xy()) * 16).astype(np.int32)], WALL_COLOUR, cv2.LINE_AA, 4)
    for inst in sorted(house.instances, key=lambda i: i.position[2]):
        color = GOAL_COLOUR if inst.id in goal_ids else category_color(inst.category)
        for part in inst.parts:
            cv2.fillPoly(img, [np.round(px(part.footprint_xy()) * 16).astype(np.int32)], color, cv2.LINE_AA, 4)
    for q in px(view_points[:, :2]).astype(int) if len(view_points) else []:
        cv2.circle(img, tuple(q), 1, VIEW_POINT_COLOUR, -1)
    x, y, yaw = start_xyyaw
    q = px([x, y]).astype(int)
    tip = px([x + 0.6 * math.cos(yaw), y + 0.6 * math.sin(yaw)]).astype(int)
    cv2.circle(img, tuple(q), 7, START_COLOUR, -1)
    cv2.arrowedLine(img, tuple(q), tuple(tip), START_COLOUR, 2, cv2.LINE_AA, tipLength=0.35)

    placer = A.LabelPlacer(w, h)
    placer.blocked.append((int(q[0]) - 9, int(q[1]) - 9, int(q[0]) + 10, int(q[1]) + 10))  # the start marker
    placer.blocked.append(A.scale_bar(img, PX_PER_M, (m, h - m // 2 - 4)))
    for room in house.rooms:
        cells = np.argwhere(house.grid == room.id)
        placer.place(img, _pretty(room.type), px(cells.mean(0)[::-1] + 0.5), (70, 70, 150), 0.5, background=None)

    def size(inst):
        lo, hi = inst.bounds()
        return float(np.prod(hi[:2] - lo[:2]))

    for inst in sorted(house.instances, key=lambda i: (i.id not in goal_ids, -size(i))):
        lo, hi = inst.bounds()
        goal = inst.id in goal_ids
        placer.place(img, _pretty(inst.category), px((lo[:2] + hi[:2]) / 2), (150, 0, 0) if goal else (30, 30, 30),
                     0.45 if goal else 0.38, background=(255, 255, 255))
    goal_names = sorted({_pretty(i.category) for i in house.instances if i.id in goal_ids})
    entries = [("start, heading", START_COLOUR, "arrow"), (f"goal: {', '.join(goal_names) or '-'}", GOAL_COLOUR, "box"),
               ("goal view points", VIEW_POINT_COLOUR, "dot"), ("wall", WALL_COLOUR, "box")]
    entries += [(_pretty(t), c, "box") for t, c in ROOM_TINT.items() if any(r.type == t for r in house.rooms)]
    entries += [(_pretty(c), category_color(c), "box")
                for c in sorted({i.category for i in house.instances if i.id not in goal_ids})]
    leg = A.legend(entries, 150, scale=0.42)
    canvas = np.full((max(h, leg.shape[0]), w + leg.shape[1], 3), 255, np.uint8)
    canvas[:h, :w] = img
    canvas[:leg.shape[0], w:] = leg
    if labels_out is not None:
        labels_out.extend(placer.placed)
        row = leg.shape[0] / (len(entries) + 1)
        labels_out.extend((f"legend: {e[0]}", (w, int(row * (k + 1)), w + leg.shape[1], int(row * (k + 2))))
                          for k, e in enumerate(entries))
    return canvas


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
        "depth": _write_png(out_dir / "depth.png", depth_figure(obs.depth_m, s.depth_max)),
        "instances": _write_png(out_dir / "instances.png", instance_figure(obs.truth.instance_ids, obs.truth.categories, obs.rgb)),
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
