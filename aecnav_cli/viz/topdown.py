"""The right panel of a frame: the top-down map of one step-log record, drawn with OpenCV.

The map crop is fitted into a square panel in the episode frame: the agent starts facing right
(+x), image up is world +y (the start's left), so counter-clockwise headings look counter-clockwise.
A compass top right repeats the start heading and, when the world tells it, points "N" at the up of
the house's plan (``plan.png`` of ``aecnav sim preview``). Raster layers (obstacles, explored area, value
heat, frontier and cluster cells) are painted with array indexing; the vector layers (paths, rays,
trajectory, markers) with cv2 polylines and circles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from aecnav_cli.viz import palette as P


@dataclass(frozen=True)
class MapView:
    """The transform from grid cells (row, col) and world metres to panel pixels (u right, v down).

    crop: (r0, r1, c0, c1) half-open grid box shown; size_px: the square panel's side; the crop is
    scaled uniformly to fit and centred; grid row r1 - 1 is the top image row.
    """

    crop: tuple[int, int, int, int]
    size_px: int
    cell_size: float
    size_cells: int

    @property
    def shape_cells(self) -> tuple[int, int]:
        r0, r1, c0, c1 = self.crop
        return r1 - r0, c1 - c0

    @property
    def image_size(self) -> tuple[int, int]:
        """(height, width) in pixels of the scaled crop inside the panel."""
        h, w = self.shape_cells
        s = self.size_px / max(h, w, 1)
        return max(1, int(round(h * s))), max(1, int(round(w * s)))

    @property
    def scale(self) -> tuple[float, float]:
        """(pixels per cell vertically, horizontally)."""
        h, w = self.shape_cells
        ih, iw = self.image_size
        return ih / max(h, 1), iw / max(w, 1)

    @property
    def offset(self) -> tuple[int, int]:
        """(v, u) of the scaled crop's top-left corner in the panel."""
        ih, iw = self.image_size
        return (self.size_px - ih) // 2, (self.size_px - iw) // 2

    def cells_to_px(self, rc: np.ndarray) -> np.ndarray:
        """rc: (..., 2) cells (row, col), fractional allowed (cell centres are r + 0.5) -> (..., 2) float (u, v)."""
        rc = np.asarray(rc, np.float64)
        r0, r1, c0, c1 = self.crop
        sy, sx = self.scale
        ov, ou = self.offset
        u = ou + (rc[..., 1] - c0) * sx
        v = ov + (r1 - rc[..., 0]) * sy
        return np.stack([u, v], axis=-1)

    def cell_centres_px(self, rc: np.ndarray) -> np.ndarray:
        """rc: (..., 2) int cells -> (..., 2) float (u, v) of their centres."""
        return self.cells_to_px(np.asarray(rc, np.float64) + 0.5)

    def world_to_px(self, xy: np.ndarray) -> np.ndarray:
        """xy: (..., 2) world metres -> (..., 2) float (u, v)."""
        xy = np.asarray(xy, np.float64)
        half = self.size_cells // 2
        frac_rc = np.stack([xy[..., 1] / self.cell_size + half, xy[..., 0] / self.cell_size + half], axis=-1)
        return self.cells_to_px(frac_rc)


def _ipts(uv: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(uv)).astype(np.int32).reshape(-1, 1, 2)


def paint_cells(img: np.ndarray, view: MapView, rc: np.ndarray, colour: tuple[int, int, int]) -> None:
    """Fill whole cells ``rc`` (K, 2) int with ``colour``, at least one pixel each, in place."""
    rc = np.asarray(rc, np.int64).reshape(-1, 2)
    if not len(rc):
        return
    sy, sx = view.scale
    corner = view.cells_to_px(np.stack([rc[:, 0] + 1, rc[:, 1]], axis=-1))  # top-left: row + 1 is the upper edge
    qy, qx = max(1, int(math.ceil(sy))), max(1, int(math.ceil(sx)))
    u = np.floor(corner[:, 0]).astype(np.int64)[:, None, None] + np.arange(qx)[None, None, :]
    v = np.floor(corner[:, 1]).astype(np.int64)[:, None, None] + np.arange(qy)[None, :, None]
    u, v = np.broadcast_arrays(u, v)
    keep = (u >= 0) & (u < img.shape[1]) & (v >= 0) & (v < img.shape[0])
    img[v[keep], u[keep]] = colour


def _base_layer(rec: dict[str, Any]) -> np.ndarray:
    """(mh, mw, 3) uint8 at crop resolution, grid orientation: unknown, explored + value heat, obstacles."""
    obst = rec.get("map_obstacles")
    expl = rec.get("map_explored")
    if obst is None or expl is None:
        return np.zeros((1, 1, 3), np.uint8)
    img = np.empty(obst.shape + (3,), np.uint8)
    img[:] = P.UNKNOWN
    img[expl] = P.EXPLORED
    val, valued = rec.get("map_value"), rec.get("map_valued")
    if val is not None and valued is not None:
        # The lowest quarter of inferno is near black: start above it so explored never reads as unknown.
        heat = cv2.applyColorMap((64 + (val.astype(np.uint16) * 3) // 4).astype(np.uint8), P.VALUE_CMAP)[..., ::-1]
        sel = valued & expl
        img[sel] = (0.4 * img[sel] + 0.6 * heat[sel]).astype(np.uint8)
    img[obst] = P.OBSTACLE
    return img


def _rays(view: MapView, rec: dict[str, Any], header: dict[str, Any]) -> list[np.ndarray]:
    """Polylines (2, 2) of the info-gain rays from each viewpoint, clipped at the first obstacle."""
    vps = np.asarray(rec.get("viewpoints") or [], np.float64).reshape(-1, 3)
    obst = rec.get("map_obstacles")
    if not len(vps) or obst is None:
        return []
    fov = math.radians(float(header.get("ray_fov_deg", 79.0)))
    length = float(header.get("ray_range", 5.0)) / float(header["cell_size"])
    rel = np.linspace(-fov / 2, fov / 2, P.RAYS_PER_VIEWPOINT)
    ang = vps[:, 2:3] + rel[None, :]  # (V, R) world heading, CCW from +x; rows grow with +y
    t = np.arange(0.0, length, 0.5)  # (M,) half-cell steps
    rows = vps[:, 0, None, None] + 0.5 + np.sin(ang)[..., None] * t  # (V, R, M)
    cols = vps[:, 1, None, None] + 0.5 + np.cos(ang)[..., None] * t
    r0, r1, c0, c1 = view.crop
    ri, ci = np.floor(rows).astype(np.int64) - r0, np.floor(cols).astype(np.int64) - c0
    inside = (ri >= 0) & (ri < obst.shape[0]) & (ci >= 0) & (ci < obst.shape[1])
    hit = np.zeros(ri.shape, bool)
    hit[inside] = obst[ri[inside], ci[inside]]
    hit |= ~inside
    first = np.where(hit.any(-1), hit.argmax(-1), len(t) - 1)  # (V, R) index of the end sample
    end_r = np.take_along_axis(rows, first[..., None], -1)[..., 0]
    end_c = np.take_along_axis(cols, first[..., None], -1)[..., 0]
    start = view.cells_to_px(vps[:, None, :2] + 0.5)
    start = np.broadcast_to(start, end_r.shape + (2,))
    end = view.cells_to_px(np.stack([end_r, end_c], -1))
    return [np.stack([s, e]) for s, e in zip(start.reshape(-1, 2), end.reshape(-1, 2))]


def cluster_status(cluster: dict[str, Any], tau_stop: float) -> str:
    """'goal' (committed or belief > tau_stop), 'rejected' (belief < -tau_stop) or 'undecided'."""
    b = float(cluster.get("belief", 0.0))
    if cluster.get("committed") or b > tau_stop:
        return "goal"
    if b < -tau_stop:
        return "rejected"
    return "undecided"


def render_topdown(rec: dict[str, Any], header: dict[str, Any], size_px: int) -> np.ndarray:
    """The (size_px, size_px, 3) uint8 RGB map panel of one record."""
    panel = np.empty((size_px, size_px, 3), np.uint8)
    panel[:] = P.BACKGROUND
    m = rec.get("map") or {}
    if not m.get("crop"):
        P.text(panel, "no map yet", (8, 20), P.TEXT)
        return panel
    view = MapView(tuple(int(x) for x in m["crop"]), size_px, float(header["cell_size"]), int(header["size_cells"]))
    base = np.flipud(_base_layer(rec))
    ih, iw = view.image_size
    interp = cv2.INTER_NEAREST if ih >= base.shape[0] else cv2.INTER_AREA
    ov, ou = view.offset
    panel[ov : ov + ih, ou : ou + iw] = cv2.resize(np.ascontiguousarray(base), (iw, ih), interpolation=interp)

    # Frontiers: cells coloured by utility (normalised over this step's frontiers).
    fronts = rec.get("frontiers") or []
    utils = np.asarray([f.get("utility", 0.0) for f in fronts], np.float64)
    if len(utils):
        lo, hi = float(utils.min()), float(utils.max())
        levels = np.clip((utils - lo) / (hi - lo) if hi > lo else np.ones_like(utils), 0, 1)
        for f, lev in zip(fronts, levels):
            paint_cells(panel, view, np.asarray(f.get("cells") or [], np.int64), P.utility_colour(lev))

    # Paths: the chosen frontier's BFS path and the controller's current plan, then viewpoint rays.
    rays = _rays(view, rec, header)
    if rays:  # half-transparent: many rays would otherwise hide the map under them
        layer = panel.copy()
        cv2.polylines(layer, [_ipts(r) for r in rays], False, P.RAY, 1, cv2.LINE_AA)
        cv2.addWeighted(layer, 0.55, panel, 0.45, 0.0, dst=panel)
    for key, colour, width in (("frontier_path", P.FRONTIER_PATH, 1), ("plan_path", P.PLAN_PATH, 2)):
        path = np.asarray(rec.get(key) or [], np.float64).reshape(-1, 2)
        if len(path) > 1:
            cv2.polylines(panel, [_ipts(view.cell_centres_px(path))], False, colour, width, cv2.LINE_AA)
    for f in fronts:
        tgt = f.get("target")
        if tgt is not None:
            uv = tuple(int(x) for x in np.round(view.cell_centres_px(np.asarray(tgt))))
            if f.get("chosen"):
                cv2.circle(panel, uv, 7, P.CHOSEN, 2, cv2.LINE_AA)
                cv2.drawMarker(panel, uv, P.CHOSEN, cv2.MARKER_CROSS, 10, 1)
            else:
                cv2.circle(panel, uv, 2, P.CHOSEN, -1)

    # Clusters: their cells in the colour of their belief, a label at the centroid.
    tau_stop = float(header.get("tau_stop", 1.0))
    for c in rec.get("clusters") or []:
        colour = P.STATUS[cluster_status(c, tau_stop)]
        paint_cells(panel, view, np.asarray(c.get("cells") or [], np.int64), colour)
        if c.get("centroid_xy") is not None:
            u, v = (int(x) for x in np.round(view.world_to_px(np.asarray(c["centroid_xy"]))))
            if c.get("committed"):
                cv2.circle(panel, (u, v), 9, P.COMMITTED, 2, cv2.LINE_AA)
            word = P.STATUS_WORDS[cluster_status(c, tau_stop)]
            P.label_inside(panel, f"#{c['id']} {word} {float(c.get('belief', 0.0)):+.1f}", (u, v), colour)

    # Goal instances (ground truth) as rings, the trajectory, its start and the agent.
    for g in np.asarray(rec.get("goals_xy") or [], np.float64).reshape(-1, 2):
        u, v = (int(x) for x in np.round(view.world_to_px(g)))
        cv2.circle(panel, (u, v), 6, P.GOAL_TRUTH, 2, cv2.LINE_AA)
        cv2.drawMarker(panel, (u, v), P.GOAL_TRUTH, cv2.MARKER_TILTED_CROSS, 8, 1)
    traj = rec.get("trajectory_xy")
    if traj is not None and len(traj):
        uv = view.world_to_px(np.asarray(traj, np.float64))
        if len(uv) > 1:
            cv2.polylines(panel, [_ipts(uv)], False, P.TRAJECTORY, 2, cv2.LINE_AA)
        cv2.circle(panel, tuple(int(x) for x in np.round(uv[0])), P.START_RADIUS_PX, P.START, -1)
    pose = rec.get("pose")
    if pose is not None:
        uv = view.world_to_px(np.asarray(pose["xy"], np.float64))
        yaw = float(pose.get("yaw", 0.0))
        tip = uv + 12.0 * np.array([math.cos(yaw), -math.sin(yaw)])  # image v points to world -y
        a, b = tuple(int(x) for x in np.round(uv)), tuple(int(x) for x in np.round(tip))
        cv2.arrowedLine(panel, a, b, P.AGENT, 2, cv2.LINE_AA, tipLength=0.4)
        cv2.circle(panel, a, 4, P.AGENT, -1, cv2.LINE_AA)

    width_m = view.shape_cells[1] * view.cell_size
    P.label(panel, f"map {width_m:.1f} m wide", (8, size_px - 8), P.TEXT, scale=0.38)
    _compass(panel, header.get("plan_north_rad"))
    return panel


def _compass(panel: np.ndarray, north_rad: float | None) -> None:
    """Top right: the start heading (always +x, right) and, when known, the house plan's up ("N")."""
    size = panel.shape[1]
    c = np.array([size - 26.0, 26.0])
    cv2.circle(panel, (int(c[0]), int(c[1])), 19, (0, 0, 0), -1, cv2.LINE_AA)
    cv2.arrowedLine(panel, (int(c[0]) - 12, int(c[1])), (int(c[0]) + 14, int(c[1])), P.DIM, 1, cv2.LINE_AA, tipLength=0.3)
    if north_rad is None:
        return
    d = np.array([math.cos(north_rad), -math.sin(north_rad)])  # image v points to world -y
    tip = c + 13.0 * d
    cv2.arrowedLine(panel, tuple(int(x) for x in np.round(c - 8.0 * d)), tuple(int(x) for x in np.round(tip)),
                    P.TEXT, 2, cv2.LINE_AA, tipLength=0.35)
    lab = c + 22.0 * d
    P.text(panel, "N", (int(lab[0]) - 4, int(lab[1]) + 4), P.TEXT, scale=0.38)
