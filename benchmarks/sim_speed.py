"""Speed of the embedded world: simulator steps per second (render + collision) and the share in ray casting.

    python benchmarks/sim_speed.py [--width 640 --height 480 --threads 1 --steps 200 --scenes 3 --full-rays]

Runs a fixed action sequence (forward, forward, left, forward, right, ...) through ``--scenes``
houses of the default episode set and times each ``world.act``; ``--threads 1`` pins open3d's ray
casting to one core (the issue's target: 40 steps/s at 640x480 on one core). Also times the oracle
encoder and detector on the same frames, and the generation of the default 100-episode set.
Prints medians, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--threads", type=int, default=1, help="ray-casting threads (0 = all cores)")
    ap.add_argument("--steps", type=int, default=200, help="steps per scene")
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--full-rays", action="store_true", help="one ray per pixel (adaptive_rays=False) for comparison")
    args = ap.parse_args()

    from aecnav_cli.kinds import Action
    from aecnav_plugins.detectors.oracle.detector import OracleDetector
    from aecnav_plugins.encoders.oracle.encoder import OracleEncoder
    from aecnav_plugins.sims.procedural import ProceduralSettings
    from aecnav_plugins.sims.procedural.world import ProceduralWorld

    t0 = time.perf_counter()
    gen_world = ProceduralWorld(ProceduralSettings(width=64, height=48))
    n_eps = len(gen_world.episodes())
    gen_s = time.perf_counter() - t0
    gen_world.close()

    settings = ProceduralSettings(num_scenes=args.scenes, episodes_per_scene=1, width=args.width, height=args.height,
                                  render_threads=args.threads, adaptive_rays=not args.full_rays)
    world = ProceduralWorld(settings)
    episodes = world.episodes()
    cast_total = [0.0]  # ms spent in RaycastingScene.cast_rays, accumulated
    for e in episodes:
        renderer = world.scene(e.scene_id).renderer
        inner = renderer.cast

        def timed(rays, _inner=inner):
            t = time.perf_counter()
            out = _inner(rays)
            cast_total[0] += (time.perf_counter() - t) * 1e3
            return out

        renderer.cast = timed
    enc, det = OracleEncoder(), OracleDetector()
    pattern = [Action.MOVE_FORWARD, Action.MOVE_FORWARD, Action.TURN_LEFT, Action.MOVE_FORWARD, Action.TURN_RIGHT,
               Action.MOVE_FORWARD, Action.TURN_LEFT, Action.TURN_LEFT]
    step_ms, cast_ms, enc_ms, det_ms = [], [], [], []
    for e in episodes:
        obs = world.reset(e, 0)
        enc.reset(e.object_category, [], 0)
        det.reset(e.object_category, [], 0)
        for k in range(args.steps):
            c0, t = cast_total[0], time.perf_counter()
            obs = world.act(pattern[k % len(pattern)])
            step_ms.append((time.perf_counter() - t) * 1e3)
            cast_ms.append(cast_total[0] - c0)
            t = time.perf_counter()
            f = enc.encode(obs)
            enc_ms.append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            det.detect(obs, f)
            det_ms.append((time.perf_counter() - t) * 1e3)
    step = float(np.median(step_ms))
    cast = float(np.median(cast_ms))
    result = {
        "benchmark": "sim_speed", "width": args.width, "height": args.height, "threads": args.threads, "adaptive_rays": not args.full_rays,
        "steps": len(step_ms), "step_ms_median": round(step, 2), "steps_per_s": round(1e3 / step, 1),
        "raycast_ms_median": round(cast, 2), "raycast_share": round(cast / step, 3),
        "oracle_encoder_ms_median": round(float(np.median(enc_ms)), 2), "oracle_detector_ms_median": round(float(np.median(det_ms)), 2),
        "episode_set_generation_s": round(gen_s, 2), "episode_set_size": n_eps,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cpus", "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    print(f"render + collision: {step:.1f} ms/step median -> {1e3 / step:.1f} steps/s at {args.width}x{args.height}, "
          f"{args.threads or 'all'} ray-casting thread(s)")
    print(f"ray casting: {cast:.1f} ms median ({100 * cast / step:.0f} % of a step)")
    print(f"oracle encoder {result['oracle_encoder_ms_median']} ms, detector {result['oracle_detector_ms_median']} ms per frame")
    print(f"default episode set ({n_eps} episodes, {ProceduralSettings().num_scenes} houses) generated in {gen_s:.1f} s")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
