"""Per-step latency of the AECNav map, evidence and planning stages on a replayed frames file.

Usage:
    python benchmarks/step_latency.py FRAMES.npz
    python benchmarks/step_latency.py --synthetic 200 [--save walk.npz]
    python benchmarks/step_latency.py --synthetic 600 --building 40 [--width 160 --height 120]
    python benchmarks/step_latency.py --scaling [--plot scaling.png] [--scaling-steps 30]

The frames file is an ``.npz`` with
    depth        (N, H, W) float32, planar depth in metres, 0 = invalid
    pose         (N, 4, 4) float, world-from-camera; camera OpenCV axes (x right, y down,
                 z forward); world z up, the floor at camera z minus MapConfig.camera_height
    fx, fy, cx, cy  scalars, pinhole intrinsics in pixels
    rgb          optional (N, H, W, 3) uint8
    scene_score  optional (N,) float (0 when absent; NaN: no value-map update that frame)
    depth_min, depth_max  optional scalars, metres (0.5 and 5.0 when absent; depth_min_m and
                 depth_max_m are read too, so the episode runner's --record-frames files replay)
    camera_height optional scalar, metres over the floor (0.88 when absent)
(`aecnav_cli.nav._grid_frames.load_frames` reads and validates it.) ``--synthetic N`` renders a
camera walking through a made-up box house instead (a 12 x 30 deg spin, then 0.25 m steps); with
``--building SIDE`` through a SIDE x SIDE m grid of 5 m rooms (a serpentine through every room,
benchmarks/_scaling.py), rendered at ``--width`` x ``--height`` (default 160 x 120 there).

Stages, each timed per frame with perf_counter (``--clock cpu``: process CPU time instead):
    mapping   TopDownMaps.integrate
    evidence  Evidence.update with no detections (gate closed: the miss path)
    planning  Explorer.best_frontier + Controller.toward (toward the chosen frontier)
The camera follows the recorded poses, not the controller (whose collision memory is cleared
before each frame, untimed). Prints a table, then one JSON line:
``{"frames", "stages": {name: {"median_ms", "p95_ms", "p99_ms"}}, "total_median_ms", "total_p95_ms", "total_p99_ms", ...}``
with total = evidence + mapping + planning per frame. The first ``--warmup`` frames (default 3;
they include numba's compile or cache load) are left out of the statistics.

``--scaling`` instead times each stage on synthetic buildings of 10 x 10 m up to 60 x 60 m (a grid
of 5 m rooms, a quarter of them unexplored) and on a fully explored 30 x 30 m map with 169
frontiers (benchmarks/_scaling.py), prints a table, saves a plot of the median cost per stage
against explored area (``--plot``, default step_latency_scaling.png) and ends with one JSON line.

Reference (2026-12-12, the 2-core shared dev machine, 1000 x 1000 cells, 640 x 480 depth, stride 2):
    python benchmarks/step_latency.py --synthetic 200
    mapping 1.49 / 1.73, planning 4.19 / 5.47, total 5.67 / 6.99 ms (median / p95, wall clock;
    evidence ~0.01 ms: no clusters without detections). A 500-step procedural-world episode
    recorded with --record-frames: total 4.58 / 8.48 ms.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np


def _percentiles(ms: np.ndarray) -> dict:
    return {"median_ms": round(float(np.median(ms)), 3), "p95_ms": round(float(np.percentile(ms, 95)), 3),
            "p99_ms": round(float(np.percentile(ms, 99)), 3)}


def run(frames: dict, size_cells: int = 1000, warmup: int = 3, clock: str = "wall", max_candidates: int | None = None) -> dict:
    """Replay ``frames`` (the dict of load_frames) and return the JSON summary.

    clock: "wall" (perf_counter) or "cpu" (this process's CPU time, steadier on a shared machine);
    max_candidates: ``nav.explore.max_candidates`` (None: the default; 0: every frontier is scored).
    """
    now = time.perf_counter if clock == "wall" else time.process_time
    from aecnav_cli.kinds import Observation
    from aecnav_cli.nav.control import Controller
    from aecnav_cli.nav.explore import Explorer
    from aecnav_cli.nav.maps import TopDownMaps
    from aecnav_cli.nav.params import ControlConfig, EvidenceConfig, ExploreConfig, MapConfig

    map_cfg = MapConfig(size_cells=size_cells, camera_height=float(frames.get("camera_height", MapConfig().camera_height)))
    explore_cfg = ExploreConfig() if max_candidates is None else ExploreConfig(max_candidates=max_candidates)
    maps, explorer = TopDownMaps(map_cfg), Explorer(explore_cfg, map_cfg)
    controller = Controller(ControlConfig(initial_spin=False), map_cfg)
    note = None
    try:
        from aecnav_cli.nav.evidence import Evidence

        evidence = Evidence(EvidenceConfig())
        evidence.reset()
    except ImportError as e:
        evidence, note = None, f"evidence not timed (aecnav_cli.nav.evidence unavailable: {e})"
    cam = frames["camera"]
    n = frames["depth"].shape[0]
    rgb0 = np.zeros((cam.height, cam.width, 3), np.uint8)
    times = {"evidence": [], "mapping": [], "planning": []}
    n_frontiers = []
    for i in range(n):
        pose = frames["pose"][i]
        obs = Observation(
            rgb=frames["rgb"][i] if frames.get("rgb") is not None else rgb0,
            depth_m=frames["depth"][i], camera=cam, pose_world_from_cam=pose, stamp_s=float(i),
        )
        xy, yaw = obs.position_xy, obs.yaw_rad
        # The recorded camera does not follow the controller's actions, which the controller would
        # read as collisions; forget them (untimed) so that it plans as on a free run.
        controller.reset()
        t0 = now()
        if evidence is not None:
            evidence.update([], obs, gate_open=False)
        t1 = now()
        maps.integrate(obs.depth_m, cam, pose, float(frames["scene_score"][i]))
        t2 = now()
        f = explorer.best_frontier(maps, xy, yaw)
        controller.toward(None if f is None else maps.cell_to_world(f.target_cell), maps, xy, yaw)
        t3 = now()
        times["evidence"].append(t1 - t0)
        times["mapping"].append(t2 - t1)
        times["planning"].append(t3 - t2)
        n_frontiers.append(len(explorer.frontiers))
    keep = slice(min(warmup, n - 1), n)
    ms = {k: np.asarray(v)[keep] * 1e3 for k, v in times.items()}
    total = ms["evidence"] + ms["mapping"] + ms["planning"]
    out = {
        "frames": int(n),
        "stages": {k: _percentiles(v) for k, v in ms.items()},
        "total_median_ms": round(float(np.median(total)), 3),
        "total_p95_ms": round(float(np.percentile(total, 95)), 3),
        "total_p99_ms": round(float(np.percentile(total, 99)), 3),
        "image": [int(cam.height), int(cam.width)],
        "size_cells": int(size_cells),
        "clock": clock,
        "mean_frontiers": round(float(np.mean(n_frontiers)), 2),
        "max_candidates": explorer.cfg.max_candidates,
    }
    if note:
        out["note"] = note
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("frames", nargs="?", help="a frames .npz (format in this script's docstring)")
    ap.add_argument("--synthetic", type=int, metavar="N", help="render N frames of a synthetic box-house walk instead")
    ap.add_argument("--save", help="with --synthetic: also write the rendered frames file here")
    ap.add_argument("--size-cells", type=int, default=1000, help="grid side in cells (default 1000)")
    ap.add_argument("--warmup", type=int, default=3, help="leading frames left out of the statistics")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="wall: perf_counter (default); cpu: process CPU time, steadier when the machine is shared")
    ap.add_argument("--building", type=float, metavar="SIDE", help="with --synthetic: walk a SIDE x SIDE m grid of 5 m rooms instead")
    ap.add_argument("--width", type=int, default=None, help="with --synthetic: image width (640, or 160 with --building)")
    ap.add_argument("--height", type=int, default=None, help="with --synthetic: image height (480, or 120 with --building)")
    ap.add_argument("--scaling", action="store_true", help="time each stage against explored area (10 x 10 m to 60 x 60 m) and frontier count")
    ap.add_argument("--plot", default="step_latency_scaling.png", help="with --scaling: where to save the plot")
    ap.add_argument("--scaling-steps", type=int, default=30, help="with --scaling: frames timed per building")
    ap.add_argument("--max-candidates", type=int, default=None, metavar="K",
                    help="score only the K frontiers nearest by path (nav.explore.max_candidates, default 12; 0 = all, as the paper)")
    args = ap.parse_args(argv)
    sys.path.insert(0, ".")
    if args.max_candidates is not None and args.max_candidates < 0:
        print("error: --max-candidates needs K >= 0 (0 = every frontier)", file=sys.stderr)
        return 2
    if args.scaling:
        if args.scaling_steps < 1:
            print("error: --scaling-steps needs N >= 1", file=sys.stderr)
            return 2
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _scaling import plot, print_table, run_scaling

        out = run_scaling(steps=args.scaling_steps, clock=args.clock, max_candidates=args.max_candidates)
        print_table(out)
        try:
            plot(out, args.plot)
            out["plot"] = args.plot
        except ImportError as e:
            out["plot"] = None
            print(f"note: no plot ({e}; pip install matplotlib)")
        print(json.dumps(out))
        return 0
    from aecnav_cli.nav._grid_frames import load_frames, save_frames, synthetic_walk

    try:
        if args.synthetic:
            if args.synthetic < 1:
                raise ValueError("--synthetic needs N >= 1 frames")
            if args.building is not None:
                if not 5.0 <= args.building <= 60.0:
                    raise ValueError("--building needs a side of 5 to 60 m")
                sys.path.insert(0, str(Path(__file__).resolve().parent))
                from _scaling import building_walk

                frames = building_walk(args.synthetic, args.building, args.width or 160, args.height or 120)
                if args.size_cells * 0.05 < args.building + 2.0:  # the grid must hold the building
                    args.size_cells = int(math.ceil((args.building + 10.0) / 0.05 / 100.0)) * 100
            else:
                frames = synthetic_walk(args.synthetic, args.width or 640, args.height or 480)
            if args.save:
                save_frames(args.save, frames["depth"], frames["pose"], frames["camera"], frames["scene_score"],
                            camera_height=frames["camera_height"])
        elif args.frames:
            frames = load_frames(args.frames)
        else:
            raise ValueError("give a frames file or --synthetic N")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = run(frames, size_cells=args.size_cells, warmup=args.warmup, clock=args.clock, max_candidates=args.max_candidates)
    print(f"{'stage':<10} {'median ms':>10} {'p95 ms':>10} {'p99 ms':>10}   ({out['frames']} frames, {out['image'][1]}x{out['image'][0]}, "
          f"{out['size_cells']}^2 cells, {out['clock']} clock)")
    for k, v in out["stages"].items():
        print(f"{k:<10} {v['median_ms']:>10.2f} {v['p95_ms']:>10.2f} {v['p99_ms']:>10.2f}")
    print(f"{'total':<10} {out['total_median_ms']:>10.2f} {out['total_p95_ms']:>10.2f} {out['total_p99_ms']:>10.2f}")
    if "note" in out:
        print(f"note: {out['note']}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
