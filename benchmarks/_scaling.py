"""`step_latency.py --scaling`: per-step cost of each stage against explored area and frontier count.

Each row is a synthetic building of side x side metres: a grid of 5 m rooms (walls 0.1 m thick,
one 1 m door in each wall between neighbours), all explored except a seeded quarter of the rooms
(their doors make the frontiers), as the maps would hold it after a long walk. The camera then
turns and steps in the central room for ``steps`` frames, rendered from the same walls (the render
is not timed), and each frame is timed as in `step_latency.run`: mapping (TopDownMaps.integrate),
evidence (no detections) and planning (Explorer.best_frontier + Controller.toward). One more row
is the 30 x 30 m fully explored map with 13 x 13 unknown pockets of 1.2 m (169 frontiers), timed
cold (a fresh explorer on a map of unknown changes: everything computed) and repeated (map
versions that changed no cell of any map, the value map included: the paths, G and the value map's
spread are reused, S and the choice recomputed). Each row also gives the area the explorer's path
search reached (median over the steps): under ``max_candidates`` it stops past the frontiers it
scores, so planning follows that area rather than the explored one.
"""

from __future__ import annotations

import math
import time

import numpy as np

ROOM_M = 5.0
WALL_M = 0.1
DOOR_M = 1.0
UNEXPLORED_SHARE = 0.25


def building_walls(side_m: float) -> np.ndarray:
    """(B, 6) wall boxes of a side x side m grid of ROOM_M rooms centred on the origin, with a door
    in the middle of every inner wall."""
    n = max(int(round(side_m / ROOM_M)), 1)
    h = n * ROOM_M / 2.0
    t, hgt = WALL_M, 2.6
    boxes = [(-h - t, h + t, -h - t, -h, 0, hgt), (-h - t, h + t, h, h + t, 0, hgt),
             (-h - t, -h, -h, h, 0, hgt), (h, h + t, -h, h, 0, hgt)]
    for i in range(1, n):
        x = -h + i * ROOM_M
        for j in range(n):
            y0, y1 = -h + j * ROOM_M, -h + (j + 1) * ROOM_M
            ym = (y0 + y1) / 2.0
            boxes += [(x, x + t, y0, ym - DOOR_M / 2, 0, hgt), (x, x + t, ym + DOOR_M / 2, y1, 0, hgt)]  # x = const
            boxes += [(y0, ym - DOOR_M / 2, x, x + t, 0, hgt), (ym + DOOR_M / 2, y1, x, x + t, 0, hgt)]  # y = const
    return np.array(boxes, dtype=np.float64)


def building_maps(side_m: float, size_cells: int, seed: int = 0):
    """TopDownMaps of the building explored but for a seeded quarter of its rooms (never the centre)."""
    from aecnav_cli.nav.maps import TopDownMaps
    from aecnav_cli.nav.params import MapConfig

    maps = TopDownMaps(MapConfig(size_cells=size_cells))
    cs, n = maps.cfg.cell_size, size_cells
    centres = maps.cell_to_world(np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), axis=-1))
    x, y = centres[..., 0], centres[..., 1]
    obst = np.zeros((n, n), bool)
    for b in building_walls(side_m):
        obst |= (x >= b[0] - cs / 2) & (x <= b[1] + cs / 2) & (y >= b[2] - cs / 2) & (y <= b[3] + cs / 2)
    k = max(int(round(side_m / ROOM_M)), 1)
    h = k * ROOM_M / 2.0
    inside = (np.abs(x) <= h + WALL_M) & (np.abs(y) <= h + WALL_M)
    rng = np.random.default_rng(seed)
    rooms = [(i, j) for i in range(k) for j in range(k) if (i, j) != (k // 2, k // 2)]
    hidden = [rooms[q] for q in rng.permutation(len(rooms))[: int(round(UNEXPLORED_SHARE * len(rooms)))]]
    explored = inside.copy()
    for i, j in hidden:
        explored &= ~((x > -h + i * ROOM_M + WALL_M) & (x < -h + (i + 1) * ROOM_M) & (y > -h + j * ROOM_M + WALL_M)
                      & (y < -h + (j + 1) * ROOM_M))
    maps.explored[:] = explored | obst
    maps.obstacles[:] = obst
    maps.navigable[:] = maps.recompute_navigable()
    rows, cols = np.nonzero(maps.explored)
    maps.bounds = (int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1)
    maps.frames = 1
    maps.touch()
    return maps


def pocket_maps(size_cells: int = 1000, side_m: float = 30.0, k: int = 13, pocket_m: float = 1.2):
    """A fully explored side x side m walled square with k x k unknown pockets of pocket_m (k^2 frontiers)."""
    from aecnav_cli.nav.maps import TopDownMaps
    from aecnav_cli.nav.params import MapConfig

    maps = TopDownMaps(MapConfig(size_cells=size_cells))
    cs, n = maps.cfg.cell_size, size_cells
    s = int(round(side_m / cs))
    a = (n - s) // 2
    e, o = np.zeros((n, n), bool), np.zeros((n, n), bool)
    e[a : a + s, a : a + s] = True
    o[a - 1, a - 1 : a + s + 1] = o[a + s, a - 1 : a + s + 1] = True
    o[a - 1 : a + s + 1, a - 1] = o[a - 1 : a + s + 1, a + s] = True
    pitch, p = s / k, int(round(pocket_m / cs))
    for i in range(k):
        for j in range(k):
            r, c = int(a + (i + 0.5) * pitch - p / 2), int(a + (j + 0.5) * pitch - p / 2)
            e[r : r + p, c : c + p] = False
    maps.explored[:] = e | o
    maps.obstacles[:] = o
    maps.navigable[:] = maps.recompute_navigable()
    maps.bounds = (a - 2, a + s + 2, a - 2, a + s + 2)
    maps.frames = 1
    maps.touch()
    # the agent between the pockets, near the middle
    agent = maps.cell_to_world(np.array([int(a + 6 * pitch), int(a + 6 * pitch)]))
    return maps, agent


def _walk(steps: int, x0: float, y0: float):
    """Poses (x, y, yaw) of a camera turning and stepping in a 5 m room around (x0, y0)."""
    out, x, y, yaw = [], x0 - 1.0, y0 - 1.0, 0.0
    for i in range(steps):
        out.append((x, y, yaw))
        if i % 3 == 2:
            yaw += math.radians(30)
        else:
            nx, ny = x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)
            if abs(nx - x0) < 1.8 and abs(ny - y0) < 1.8:
                x, y = nx, ny
            else:
                yaw += math.radians(90)
    return out


def _stats(ms) -> dict:
    ms = np.asarray(ms, dtype=np.float64)
    return {"median_ms": round(float(np.median(ms)), 3), "p99_ms": round(float(np.percentile(ms, 99)), 3)}


def run_scaling(sides=(10, 20, 30, 40, 50, 60), steps: int = 30, width: int = 160, height: int = 120, clock: str = "wall",
                max_candidates: int | None = None) -> dict:
    """Time the stages on each building and on the pocket map; returns the JSON summary.

    max_candidates: ``nav.explore.max_candidates`` (None: the default; 0: every frontier is scored)."""
    from aecnav_cli.kinds import CameraIntrinsics, Observation
    from aecnav_cli.nav._grid_frames import pose_from_xy_yaw, render_depth
    from aecnav_cli.nav.control import Controller
    from aecnav_cli.nav.evidence import Evidence
    from aecnav_cli.nav.explore import Explorer
    from aecnav_cli.nav.params import ControlConfig, EvidenceConfig, ExploreConfig

    now = time.perf_counter if clock == "wall" else time.process_time
    explore_cfg = ExploreConfig() if max_candidates is None else ExploreConfig(max_candidates=max_candidates)
    cam = CameraIntrinsics.from_hfov(width, height, 79.0)
    rgb0 = np.zeros((height, width, 3), np.uint8)
    rows = []
    for side in sides:
        size = 1000 if side <= 40 else int(math.ceil((side + 12) / 0.05 / 100.0)) * 100
        maps = building_maps(float(side), size)
        walls = building_walls(float(side))
        explorer, controller = Explorer(explore_cfg, maps.cfg), Controller(ControlConfig(initial_spin=False), maps.cfg)
        evidence = Evidence(EvidenceConfig())
        evidence.reset()
        k = max(int(round(side / ROOM_M)), 1)
        c0 = -k * ROOM_M / 2.0 + (k // 2 + 0.5) * ROOM_M  # the central room's centre
        area_m2 = float(maps.explored.sum()) * maps.cfg.cell_size**2
        t = {"mapping": [], "evidence": [], "planning": []}
        n_front, searched = [], []
        for i, (x, y, yaw) in enumerate(_walk(steps + 2, c0, c0)):
            T = pose_from_xy_yaw(x, y, yaw)
            obs = Observation(rgb=rgb0, depth_m=render_depth(walls, cam, T), camera=cam, pose_world_from_cam=T, stamp_s=float(i))
            controller.reset()
            a = now()
            evidence.update([], obs, gate_open=False)
            b = now()
            maps.integrate(obs.depth_m, cam, T, 0.2)
            c = now()
            f = explorer.best_frontier(maps, obs.position_xy, obs.yaw_rad)
            controller.toward(None if f is None else maps.cell_to_world(f.target_cell), maps, obs.position_xy, obs.yaw_rad)
            d = now()
            if i >= 2:  # the first calls load numba's cache
                t["evidence"].append((b - a) * 1e3)
                t["mapping"].append((c - b) * 1e3)
                t["planning"].append((d - c) * 1e3)
                n_front.append(len(explorer.frontiers))
                searched.append(_searched_cells(explorer))
        total = np.add(np.add(t["mapping"], t["evidence"]), t["planning"])
        rows.append({"map": f"{side}x{side} m rooms", "explored_m2": round(area_m2, 1), "frontiers": round(float(np.mean(n_front)), 1),
                     "searched_m2": round(float(np.median(searched)) * maps.cfg.cell_size**2, 1),
                     **{k: _stats(v) for k, v in t.items()}, "total": _stats(total)})
    maps, agent = pocket_maps()
    explorer = Explorer(explore_cfg, maps.cfg)
    cold = []
    for _ in range(11):  # cold: a fresh explorer on a changed map each time (the first is left out)
        explorer.reset()
        maps.touch()
        a = now()
        explorer.best_frontier(maps, agent, 0.0)
        cold.append((now() - a) * 1e3)
    warm = []
    for _ in range(10):
        maps.touch((), ())  # a new map version that changed no cell of any map (the value map included)
        a = now()
        explorer.best_frontier(maps, agent, 0.0)
        warm.append((now() - a) * 1e3)
    area_m2 = float(maps.explored.sum()) * maps.cfg.cell_size**2
    searched_m2 = round(_searched_cells(explorer) * maps.cfg.cell_size**2, 1)  # every call searches the same map
    for name, v in (("30x30 m, 169 pockets, cold", cold[1:]), ("30x30 m, 169 pockets, repeated", warm)):
        rows.append({"map": name, "explored_m2": round(area_m2, 1), "frontiers": len(explorer.frontiers), "searched_m2": searched_m2,
                     "planning": _stats(v), "total": _stats(v)})
    return {"rows": rows, "steps": steps, "image": [height, width], "clock": clock, "max_candidates": explore_cfg.max_candidates}


def _searched_cells(explorer) -> int:
    """Cells the explorer's last path search reached (its field; the search stops past the frontiers it scores)."""
    memo = explorer._geometry
    return 0 if memo is None else int(np.count_nonzero(memo[0].dist >= 0))


def print_table(out: dict) -> None:
    print(f"{'map':<32} {'explored m2':>11} {'searched m2':>11} {'frontiers':>9} {'mapping':>15} {'evidence':>15} {'planning':>15} {'total':>15}")
    print(f"{'':<32} {'':>11} {'(median)':>11} {'':>9}" + "   median / p99" * 4 + "   (ms)")
    for r in out["rows"]:
        cell = lambda k: f"{r[k]['median_ms']:>7.2f} /{r[k]['p99_ms']:>6.2f}" if k in r else f"{'-':>15}"  # noqa: E731
        print(f"{r['map']:<32} {r['explored_m2']:>11.0f} {r['searched_m2']:>11.0f} {r['frontiers']:>9} {cell('mapping')} {cell('evidence')} "
              f"{cell('planning')} {cell('total')}")


def plot(out: dict, path: str) -> None:
    """Median ms per stage against explored area (the building rows), saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in out["rows"] if "mapping" in r]
    area = [r["explored_m2"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    for k in ("mapping", "evidence", "planning", "total"):
        ax.plot(area, [r[k]["median_ms"] for r in rows], marker="o", label=k)
    for r in rows:
        ax.annotate(f"{r['frontiers']:.0f} f", (r["explored_m2"], r["planning"]["median_ms"]), fontsize=7,
                    textcoords="offset points", xytext=(3, 3))
    ax.set_xlabel("explored area, m$^2$")
    ax.set_ylabel("median ms per step")
    ax.set_title("AECNav step cost against explored area")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def building_walk(n_frames: int, side_m: float = 40.0, width: int = 160, height: int = 120, seed: int = 0) -> dict:
    """A camera that spins 12 x 30 deg, then walks a serpentine through the room centres of the
    side x side m `building_walls` (every straight leg passes a door), 0.25 m / 30 deg steps.

    Returns the dict of `load_frames` (``--synthetic N --building SIDE`` of step_latency.py).
    """
    from aecnav_cli.kinds import CameraIntrinsics
    from aecnav_cli.nav._grid_frames import render_depth, walk_poses

    rng = np.random.default_rng(seed)
    camera = CameraIntrinsics.from_hfov(width, height, 79.0)
    walls = building_walls(side_m)
    k = max(int(round(side_m / ROOM_M)), 1)
    h = k * ROOM_M / 2.0
    centre = lambda i, j: (-h + (i + 0.5) * ROOM_M, -h + (j + 0.5) * ROOM_M)  # noqa: E731
    waypoints = [centre(i if j % 2 == 0 else k - 1 - i, j) for j in range(k) for i in range(k)]
    poses = walk_poses(*waypoints[0], waypoints[1:], n_frames, reach_m=0.2, cyclic=False, clamp_step=True)
    depth = np.stack([render_depth(walls, camera, p) for p in poses])
    score = 0.2 + 0.01 * rng.standard_normal(len(poses))
    return {"depth": depth, "pose": poses, "camera": camera, "scene_score": score, "rgb": None, "camera_height": 0.88}
