"""Side by side: the same embedded houses in the embedded world and in the real habitat-sim.

    python benchmarks/sim_agreement.py [--houses 5 --episodes 20 --width 160 --height 120 --poses 5
                                        --max-steps 500 --seed 0 --out DIR]

Exports ``--houses`` houses of the default set (``aecnav sim export --format habitat``; the episodes
are the embedded world's own, ``--episodes`` in all), then measures:

- depth at the same camera poses (each episode's start and ``--poses`` seeded navigable poses of its
  house): the median absolute difference and the share of pixels within 2 cm, over pixels both worlds
  read inside (depth_min, depth_max); habitat-sim's raw depth, before the backend's clip;
- instance masks at those poses: the share of pixels with equal instance ids, and the IoU of the goal
  pixels (pixels of any goal instance of the episode);
- geodesic start-to-goal distance: habitat-sim's navmesh (MultiGoalShortestPath to the view points)
  against the embedded world's grid (16-connected Dijkstra), relative difference;
- AECNav's SR and SPL on the same episodes in each world (oracle perception, the paper's parameters),
  with 95 % house-clustered intervals (``aecnav_cli.bench.stats``), the collisions in each, and how far
  habitat-sim moved the agent on the steps that collided (the embedded world never moves it then).

CPU-heavy: habitat-sim renders on llvmpipe (``gpu_device_id: -1``). Prints a table, then one JSON line.
docs/benchmarks.md ("The embedded houses in habitat-sim") explains every gap it shows.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("HABITAT_SIM_LOG", "quiet")
os.environ.setdefault("MAGNUM_LOG", "quiet")


def _poses(world, spec, n: int, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """The start and ``n`` seeded navigable poses (house frame x, y, yaw) of ``spec``'s house."""
    nav = world.scene(spec.scene_id).nav
    cells = np.argwhere(nav.navigable)
    pick = cells[rng.choice(len(cells), size=min(n, len(cells)), replace=False)]
    xy = nav.to_xy(pick)
    out = [(float(spec.start_position[0]), float(spec.start_position[1]), float(spec.start_yaw_rad))]
    return out + [(float(x), float(y), float(rng.uniform(-math.pi, math.pi))) for x, y in xy]


def compare_frames(emb_world, hab_world, emb_specs, hab_specs, n_poses: int, seed: int) -> dict:
    """Depth and instance agreement at the same poses (module docstring)."""
    from aecnav_cli.datasets.frames import habitat_quat_from_yaw, world_to_habitat

    rng = np.random.default_rng(seed)
    diffs, valid_share, same_ids, goal_iou = [], [], [], []
    s = hab_world.settings
    for es, hs in zip(emb_specs, hab_specs):
        emb_world.reset(es, 0)
        hab_world.reset(hs, 0)
        goal_ids = np.array(emb_world._ep["goal_ids"], np.int64)
        for x, y, yaw in _poses(emb_world, es, n_poses, rng):
            eo = emb_world.set_agent_pose(x, y, yaw)
            state = hab_world._hsim.AgentState()
            state.position = np.asarray(world_to_habitat([x, y, 0.0]), np.float32)  # on the floor: the same camera height
            state.rotation = hab_world._common.quat_from_coeffs(habitat_quat_from_yaw(yaw))
            hab_world._agent.set_state(state)
            raw = hab_world._sim.get_sensor_observations()
            dh = np.asarray(raw["depth"], np.float32)
            de = eo.depth_m
            both = (de > s.depth_min) & (de < s.depth_max) & (dh > s.depth_min) & (dh < s.depth_max)
            valid_share.append(float(both.mean()))
            diffs.append(np.abs(dh - de)[both])
            ih, ie = np.asarray(raw["semantic"]).astype(np.int64), eo.truth.instance_ids.astype(np.int64)
            same_ids.append(float(np.mean(ih == ie)))
            gh, ge = np.isin(ih, goal_ids), np.isin(ie, goal_ids)
            if gh.any() or ge.any():
                goal_iou.append(float((gh & ge).sum() / (gh | ge).sum()))
    d = np.concatenate(diffs) if diffs else np.zeros(0)
    return {"frames": len(valid_share), "depth_pixels": int(d.size),
            "depth_median_abs_diff_m": round(float(np.median(d)), 5) if d.size else None,
            "depth_within_2cm": round(float(np.mean(d < 0.02)), 4) if d.size else None,
            "depth_p99_abs_diff_m": round(float(np.percentile(d, 99)), 4) if d.size else None,
            "depth_valid_share": round(float(np.mean(valid_share)), 4),
            "instance_pixels_equal": round(float(np.mean(same_ids)), 4),
            "goal_mask_iou_median": round(float(np.median(goal_iou)), 4) if goal_iou else None,
            "goal_mask_frames": len(goal_iou)}


def _watch_collisions(world) -> list[float]:
    """Wrap ``world.act`` (habitat backend): the planar metres the agent moved on every step that collided."""
    moved: list[float] = []
    inner = world.act

    def act(command):
        before = np.asarray(world._agent.get_state().position, float)
        n = world._ep["collisions"]
        obs = inner(command)
        if world._ep["collisions"] > n:
            moved.append(float(np.hypot(*(np.asarray(world._agent.get_state().position, float) - before)[[0, 2]])))
        return obs

    world.act = act
    return moved


def run_both(emb_cfg, hab_cfg) -> tuple[list[dict], list[dict], object, object, list[float]]:
    """AECNav on every episode in each world (in this process); the runners stay open for the frame comparison.
    Also returns how far habitat-sim moved the agent on each step that collided."""
    from aecnav_cli.episode.runner import EpisodeRunner

    out, runners, moved = [], [], []
    for cfg in (emb_cfg, hab_cfg):
        runner = EpisodeRunner(cfg)
        runners.append(runner)
        if cfg is hab_cfg:
            moved = _watch_collisions(runner.world)
        out.append([runner.run(spec) for spec in runner.episodes()])
    return out[0], out[1], runners[0], runners[1], moved


def _rate(recs, key, clusters):
    from aecnav_cli.bench.stats import clustered_interval

    v = np.array([float(r[key] or 0.0) for r in recs])
    lo, hi = clustered_interval(v, clusters)
    return round(float(v.mean()), 4), [round(lo, 4), round(hi, 4)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--houses", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=20, help="episodes in all (spread evenly over the houses)")
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--poses", type=int, default=5, help="extra seeded poses per episode for the frame comparison")
    ap.add_argument("--max-steps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0, help="house set seed")
    ap.add_argument("--out", type=Path, help="export folder (default: a temporary one)")
    args = ap.parse_args()
    if args.houses < 1 or args.episodes < args.houses:
        raise SystemExit("--episodes must be at least --houses (one episode per house at least)")

    from aecnav_cli.bench.stats import clustered_bootstrap
    from aecnav_cli.config import build_config
    from aecnav_plugins.sims.procedural import ProceduralSettings
    from aecnav_plugins.sims.procedural.habitat_export import export_habitat

    t0 = time.perf_counter()
    per_house = math.ceil(args.episodes / args.houses)
    psettings = ProceduralSettings(seed=args.seed, num_scenes=args.houses, episodes_per_scene=per_house, width=args.width,
                                   height=args.height)
    out = args.out or Path(tempfile.mkdtemp(prefix="aecnav-sim-agreement-")) / "export"
    report = export_habitat(psettings, out, navmesh=True)
    export_s = time.perf_counter() - t0
    common = {"encoder": {"type": "oracle"}, "detector": {"type": "oracle"}, "nav": {"control": {"max_steps": args.max_steps}},
              "run": {"workers": 1, "episodes": args.episodes, "seed": 0}}
    # the ray caster: both worlds run in this process, and habitat-sim's frames go wrong once the rasteriser's EGL
    # context has been current in it (tests/habitat/test_real_habitat.py); the two renderers agree (docs/houses.md)
    emb_cfg = build_config({"sim": {"type": "procedural", "renderer": "raycast",
                                    **psettings.model_dump(include={"seed", "num_scenes", "episodes_per_scene", "width", "height"})},
                            **common})
    hab_cfg = build_config({"sim": {"type": "habitat", "dataset": "aecnav_procedural", "data_root": str(report.out),
                                    "width": args.width, "height": args.height}, **common})
    t1 = time.perf_counter()
    emb, hab, emb_runner, hab_runner, moved = run_both(emb_cfg, hab_cfg)
    runs_s = time.perf_counter() - t1
    assert [r["episode_id"] for r in emb] == [r["episode_id"] for r in hab], "the two worlds list different episodes"
    emb_specs, hab_specs = emb_runner.episodes(), hab_runner.episodes()
    frames = compare_frames(emb_runner.world, hab_runner.world, emb_specs, hab_specs, args.poses, args.seed)
    geo_h = np.array([s.info["geodesic_distance"] or np.nan for s in hab_specs], float)
    geo_e = np.array([s.info["aecnav_grid_geodesic_distance"] for s in hab_specs], float)
    rel = (geo_e - geo_h) / geo_h
    clusters = [r["scene_id"] for r in hab]
    sr_e, sr_e_ci = _rate(emb, "success", clusters)
    sr_h, sr_h_ci = _rate(hab, "success", clusters)
    spl_e, spl_e_ci = _rate(emb, "spl", clusters)
    spl_h, spl_h_ci = _rate(hab, "spl", clusters)
    d_sr = clustered_bootstrap([float(r["success"]) for r in emb], [float(r["success"]) for r in hab], clusters)
    result = {
        "benchmark": "sim_agreement", "episodes": len(hab), "houses": args.houses, "width": args.width, "height": args.height,
        **frames,
        "geodesic_median_rel_diff": round(float(np.nanmedian(np.abs(rel))), 4),
        "geodesic_median_signed_rel_diff": round(float(np.nanmedian(rel)), 4),
        "geodesic_max_rel_diff": round(float(np.nanmax(np.abs(rel))), 4),
        "sr_embedded": sr_e, "sr_embedded_ci95": sr_e_ci, "sr_habitat": sr_h, "sr_habitat_ci95": sr_h_ci,
        "sr_diff_habitat_minus_embedded": round(d_sr.diff, 4), "sr_diff_ci95": [round(d_sr.lo, 4), round(d_sr.hi, 4)],
        "spl_embedded": spl_e, "spl_embedded_ci95": spl_e_ci, "spl_habitat": spl_h, "spl_habitat_ci95": spl_h_ci,
        "collisions_embedded": int(sum(r["collisions"] for r in emb)), "collisions_habitat": int(sum(r["collisions"] for r in hab)),
        # a blocked step: habitat-sim moves the agent to the contact point, the embedded world not at all
        "habitat_collided_steps_moved_2cm_share": round(float(np.mean(np.asarray(moved) >= 0.02)), 4) if moved else None,
        "habitat_collided_step_moved_median_m": round(float(np.median(moved)), 4) if moved else None,
        "same_outcome_share": round(float(np.mean([a["success"] == b["success"] for a, b in zip(emb, hab)])), 4),
        "errors": int(sum(r["error"] is not None for r in emb + hab)),
        "export_s": round(export_s, 1), "runs_s": round(runs_s, 1), "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    emb_runner.close()
    hab_runner.close()
    print(f"{'episode':>9} {'category':>16} {'geo navmesh':>11} {'geo grid':>9} {'emb':>4} {'hab':>4} {'coll e/h':>9}")
    for s, a, b, gh, ge in zip(hab_specs, emb, hab, geo_h, geo_e):
        print(f"{s.episode_id:>9} {s.object_category:>16} {gh:11.2f} {ge:9.2f} {int(a['success']):4d} {int(b['success']):4d} "
              f"{a['collisions']:4d}/{b['collisions']:<4d}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
