"""One loaded house: mesh, renderer, navigation grid, goal view points and geodesic fields (cached)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from aecnav_cli.datasets import ObjectGoal
from aecnav_plugins.sims.procedural.house import House
from aecnav_plugins.sims.procedural.mesh import build_mesh
from aecnav_plugins.sims.procedural.navgrid import NavGrid
from aecnav_plugins.sims.procedural.glrender import make_renderer

VIEWPOINT_STRIDE_CELLS = 2
"""View points are kept on a lattice of every 2nd cell (0.1 m): success (< 0.1 m) is unaffected and files stay small."""


def scene_id_for(seed: int, index: int, layout: str = "flat") -> str:
    """The scene id of house ``index`` of set ``seed``; its basename is unique within a set.

    A layout other than ``flat`` is part of the id (``procedural/seed0-hm3d/house003.house.json``),
    so the id alone says how to regenerate the house and houses of two layouts never share an id.
    """
    folder = f"seed{seed}" if layout == "flat" else f"seed{seed}-{layout}"
    return f"procedural/{folder}/house{index:03d}.house.json"


def full_height_walls(house: House) -> np.ndarray:
    """(N, 4) (x0, y0, x1, y1) footprints of the house's floor-to-ceiling wall slabs (not the lintels over doors)."""
    out = [(w.center[0] - w.size[0] / 2, w.center[1] - w.size[1] / 2, w.center[0] + w.size[0] / 2, w.center[1] + w.size[1] / 2)
           for w in house.walls if w.kind == "box" and abs(w.yaw) < 1e-9 and w.center[2] - w.size[2] / 2 <= 1e-6
           and w.center[2] + w.size[2] / 2 >= house.wall_height - 1e-6]
    return np.array(out, float).reshape(-1, 4)


class Scene:
    """A house ready to render and score. Built once per house and cached by the world."""

    def __init__(self, house: House, scene_id: str, nav_cell_m: float, agent_radius: float, agent_height: float,
                 camera_height: float, viewpoint_radius: float, render_threads: int = 0, adaptive_rays: bool = True,
                 renderer: str = "raster"):
        self.house, self.scene_id = house, scene_id
        self.mesh = build_mesh(house)
        self.renderer = make_renderer(renderer, self.mesh, house.grid, render_threads, adaptive_rays, full_height_walls(house),
                                      house.wall_height)
        self.nav = NavGrid(house, nav_cell_m, agent_radius, agent_height)
        self.camera_height, self.viewpoint_radius = camera_height, viewpoint_radius
        self._goals: dict[str, list[ObjectGoal]] = {}
        self._fields: dict[str, np.ndarray] = {}

    @property
    def categories(self) -> dict[int, str]:
        return self.house.categories()

    def instance_footprint(self, inst_id: int) -> np.ndarray:
        """(H, W) bool nav-grid cells under any part of the instance (whatever its height)."""
        mask = np.zeros(self.nav.shape, np.uint8)
        inst = next(i for i in self.house.instances if i.id == inst_id)
        for p in inst.parts:
            poly = np.round(p.footprint_xy() / self.nav.cell_m * 16 - 8).astype(np.int32)
            cv2.fillPoly(mask, [poly], 1, lineType=cv2.LINE_8, shift=4)
        return mask.astype(bool)

    def view_points(self, inst_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """((V, 2) int cells, (V,) yaw radians, (V,) visible share of sample points) of one instance.

        Habitat's definition: navigable positions within ``viewpoint_radius`` of the instance from which
        it is in view; here, from the camera height at least one of its part centres is the first hit.
        """
        inst = next(i for i in self.house.instances if i.id == inst_id)
        foot = self.instance_footprint(inst_id)
        if not foot.any():
            return np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0)
        from scipy import ndimage  # here: its import (half a second) is not paid by a process that builds no house

        dist = ndimage.distance_transform_edt(~foot) * self.nav.cell_m
        cand = (dist <= self.viewpoint_radius) & self.nav.navigable
        lattice = np.zeros_like(cand)
        lattice[::VIEWPOINT_STRIDE_CELLS, ::VIEWPOINT_STRIDE_CELLS] = True
        cells = np.argwhere(cand & lattice)
        if len(cells) == 0:
            return cells, np.zeros(0), np.zeros(0)
        targets = np.array([p.center if p.kind != "cyl" else (p.center[0], p.center[1], p.center[2] + p.size[2] / 2) for p in inst.parts])
        if len(targets) > 8:
            targets = targets[np.linspace(0, len(targets) - 1, 8).round().astype(int)]
        xy = self.nav.to_xy(cells)
        origins = np.c_[xy, np.full(len(xy), self.camera_height)]
        o = np.repeat(origins, len(targets), 0)
        t = np.tile(targets, (len(origins), 1))
        # aim just short of the target point so a hit on the part itself counts
        hit = self.renderer.first_instance(o, o + (t - o) * 1.02).reshape(len(origins), len(targets))
        share = (hit == inst_id).mean(1)
        keep = share > 0
        c = inst.center()
        yaws = np.arctan2(c[1] - xy[keep, 1], c[0] - xy[keep, 0])
        return cells[keep], yaws, share[keep]

    def goals(self, category: str) -> list[ObjectGoal]:
        """Goal instances of ``category`` that have at least one view point (cached)."""
        if category not in self._goals:
            out = []
            for inst in self.house.instances:
                if inst.category != category:
                    continue
                cells, yaws, share = self.view_points(inst.id)
                if len(cells) == 0:
                    continue
                xy = self.nav.to_xy(cells)
                lo, hi = inst.bounds()
                out.append(ObjectGoal(inst.id, category, inst.center(), np.c_[xy, np.zeros(len(xy))], yaws, share,
                                      float(np.linalg.norm(hi - lo) / 2), f"{category}_{inst.id}", None, inst.room_id,
                                      self.house.rooms[inst.room_id].type))
            self._goals[category] = out
        return self._goals[category]

    def set_goals(self, category: str, goals: list[ObjectGoal]) -> None:
        """Use ``goals`` (for example read from an episode file) for ``category``."""
        self._goals[category] = goals
        self._fields.pop(category, None)

    def distance_field(self, category: str) -> np.ndarray:
        """(H, W) float32 geodesic metres to the nearest view point of any ``category`` goal (cached)."""
        if category not in self._fields:
            pts = [g.view_points[:, :2] for g in self.goals(category) if len(g.view_points)]
            cells = self.nav.to_cell(np.concatenate(pts)) if pts else np.zeros((0, 2), np.int64)
            self._fields[category] = self.nav.distance_field(cells)
        return self._fields[category]

    def geodesic(self, category: str, xy: np.ndarray) -> float:
        """Geodesic metres from xy (house frame) to the nearest view point of ``category``; inf if unreachable."""
        return self.nav.lookup(self.distance_field(category), xy)

    def nearest_instance(self, xy: np.ndarray, radius: float) -> tuple[str | None, int | None]:
        """(category, id) of the instance whose footprint is nearest to xy within ``radius`` m, else (None, None)."""
        best, best_d = (None, None), math.inf
        for inst in self.house.instances:
            lo, hi = inst.bounds()
            d = math.hypot(max(lo[0] - xy[0], 0, xy[0] - hi[0]), max(lo[1] - xy[1], 0, xy[1] - hi[1]))
            if d <= radius and d < best_d:
                best, best_d = (inst.category, inst.id), d
        return best
