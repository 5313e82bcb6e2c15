"""Speed of the embedded world: simulator steps per second (render + collision) and the share in ray casting.

    python benchmarks/sim_speed.py [--width 640 --height 480 --threads 1 --steps 200 --scenes 3 --full-rays]
                                   [--renderer raster|raycast] [--compare raster,raycast,naive | --compare none]
                                   [--frame-cache-mb MB] [--against REF]

Runs a fixed action sequence (forward, forward, left, forward, right, ...) through ``--scenes``
houses of the default episode set and times each ``world.act`` with the read of its ``obs.rgb``
(the world shades the colour on that read, or, after a read frame, with the next frame's geometry); the
same actions are then stepped again with no colour read, for the step of a run whose colour nobody reads
(oracle perception); ``--threads 1`` pins open3d's ray casting to one core (the target:
100 steps/s at 640x480 on one core). Also times the oracle encoder and detector on the same frames,
and the generation of the default 100-episode set.
The world's frame cache is off (``--frame-cache-mb 0``) unless asked for: this measures rendering,
and the fixed sequence, which repeats a pose whenever a move is blocked, would time cache hits
instead (``benchmarks/frame_cache.py`` measures the hit rate on real episodes). Step times are wall clock and, in
``*_cpu_*`` fields, this process's CPU time, which other load on the machine inflates less.
``--against REF`` (a git ref, e.g. ``main``) also renders every pose of the run with the ray caster of
that commit (``render.py`` and ``adaptive.py`` as they were there) and today's, alternating old and new per pose,
checks that both give identical frames, and prints the same-run CPU-time ratio old / new.
``--against habitat`` instead times the real habitat-sim (``benchmarks/_habitat_speed.py``) on the same
houses, exported in Habitat's format, with the same action sequence, rendering on this CPU.

``--renderer`` picks the world's renderer for the main measurement (default: the setting's default,
the OpenGL rasteriser; ``--threads 1`` then holds llvmpipe to one thread, LP_NUM_THREADS=1). Then
``--compare`` steps one world per renderer through the same actions in lockstep, each step's order
rotated, and reports them side by side: ``raster``, ``raycast`` (the ray caster's adaptive rays) and
``naive`` (the ray caster with one open3d ray per pixel, the plain full-frame cast); the JSON line's
``compare`` holds their medians and ``step_over_naive`` the first one's step over the naive one's.
Pin the process to one core for the one-core figures: ``taskset -c 0 python benchmarks/sim_speed.py``.
Prints medians, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _renderer_at(ref: str):
    """The ``Renderer`` class of ``plugins/sims/procedural/render.py`` at git ref ``ref`` (with that ref's adaptive.py)."""
    import importlib.util

    def show(path: str) -> str:
        try:
            out = subprocess.run(["git", "show", f"{ref}:{path}"], capture_output=True, text=True, cwd=Path(__file__).parent)
        except FileNotFoundError:
            raise SystemExit("--against needs git on the PATH and a git checkout of the project") from None
        if out.returncode:
            raise SystemExit(f"--against {ref}: git cannot show {path} ({out.stderr.strip()}); name a commit of this repository")
        return out.stdout

    tmp = Path(tempfile.mkdtemp(prefix="aecnav-sim-speed-"))
    (tmp / "adaptive_at_ref.py").write_text(show("plugins/sims/procedural/adaptive.py"))
    src = show("plugins/sims/procedural/render.py").replace("from aecnav_plugins.sims.procedural.adaptive import", "from adaptive_at_ref import")
    (tmp / "render_at_ref.py").write_text(src)
    sys.path.insert(0, str(tmp))
    spec = importlib.util.spec_from_file_location("render_at_ref", tmp / "render_at_ref.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.Renderer


def _against(ref: str, world, poses: list) -> dict:
    """Render every (scene_id, pose) with the renderer at ``ref`` and the current one, alternating; CPU ms medians."""
    from aecnav_plugins.sims.procedural.render import Renderer

    Old = _renderer_at(ref)
    old_r, new_r, new_ms, old_ms, same = {}, {}, [], [], True
    for k, (scene_id, T) in enumerate(poses):
        scene = world.scene(scene_id)
        if scene_id not in old_r:
            r = scene.renderer
            old_r[scene_id] = Old(r.mesh, r.room_grid, r.nthreads, r.adaptive)
            old_r[scene_id].render(world.camera, T)  # compile and build buffers outside the timing
            # the ray caster of today against the one at REF, whichever renderer the run's world uses
            new_r[scene_id] = r if type(r) is Renderer else Renderer(r.mesh, r.room_grid, r.nthreads, r.adaptive)
            new_r[scene_id].render(world.camera, T)
        pair = [(old_r[scene_id], old_ms), (new_r[scene_id], new_ms)]
        frames = []
        for r, acc in pair if k % 2 else pair[::-1]:
            t = time.process_time()
            frames.append(r.render(world.camera, T))
            acc.append((time.process_time() - t) * 1e3)
        same &= all(np.array_equal(frames[0][c], frames[1][c]) for c in frames[0])
    old, new = float(np.median(old_ms)), float(np.median(new_ms))
    return {"ref": ref, "renders": len(poses), "old_cpu_ms_median": round(old, 2), "new_cpu_ms_median": round(new, 2),
            "old_over_new": round(old / new, 3), "identical_frames": bool(same)}


COMPARE_KINDS = {"raster": {"renderer": "raster"}, "raycast": {"renderer": "raycast", "adaptive_rays": True},
                 "naive": {"renderer": "raycast", "adaptive_rays": False}}
"""The renderers ``--compare`` can put side by side: sim settings of each."""


def compare_renderers(kinds: list[str], settings, steps: int, pattern: list) -> dict:
    """Step one world per renderer of ``kinds`` through the same actions in lockstep (the order rotated each step);
    per renderer the median wall and CPU ms of a step with its colour read, and of a step in a run that reads no
    colour (the same actions again: the rasteriser draws a read frame's successor with its colour, so a step whose
    colour nobody reads is timed in a run of such steps)."""
    from aecnav_plugins.sims.procedural.world import ProceduralWorld

    worlds = {k: ProceduralWorld(settings.model_copy(update=COMPARE_KINDS[k])) for k in kinds}
    times = {k: {"step": [], "cpu": [], "bare": []} for k in kinds}
    episodes = next(iter(worlds.values())).episodes()
    for read in (True, False):
        for e in episodes:
            for w in worlds.values():
                obs = w.reset(e, 0)
                if read:
                    obs.rgb  # compile, build buffers and the house outside the timing
            for i in range(steps):
                order = kinds[i % len(kinds):] + kinds[:i % len(kinds)]
                for k in order:
                    t, tc = time.perf_counter(), time.process_time()
                    obs = worlds[k].act(pattern[i % len(pattern)])
                    if read:
                        obs.rgb
                        times[k]["step"].append((time.perf_counter() - t) * 1e3)
                        times[k]["cpu"].append((time.process_time() - tc) * 1e3)
                    else:
                        times[k]["bare"].append((time.perf_counter() - t) * 1e3)
    kind_of = {k: type(w.scene(episodes[0].scene_id).renderer).__name__ for k, w in worlds.items()}
    for w in worlds.values():
        w.close()
    out = {k: {"renderer_class": kind_of[k], "step_ms_median": round(float(np.median(v["step"])), 2),
               "step_cpu_ms_median": round(float(np.median(v["cpu"])), 2),
               "steps_per_s": round(1e3 / float(np.median(v["step"])), 1),
               "step_without_colour_ms_median": round(float(np.median(v["bare"])), 2)} for k, v in times.items()}
    if "naive" in out and kinds[0] != "naive":
        out["step_over_naive"] = round(out[kinds[0]]["step_ms_median"] / out["naive"]["step_ms_median"], 3)
        out["step_cpu_over_naive"] = round(out[kinds[0]]["step_cpu_ms_median"] / out["naive"]["step_cpu_ms_median"], 3)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--threads", type=int, default=1, help="ray-casting threads (0 = all cores)")
    ap.add_argument("--steps", type=int, default=200, help="steps per scene")
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--full-rays", action="store_true", help="one ray per pixel (adaptive_rays=False) for comparison")
    ap.add_argument("--renderer", choices=["raster", "raycast"], help="the world's renderer (default: the setting's, raster)")
    ap.add_argument("--compare", default="raster,raycast,naive",
                    help="renderers to step side by side in lockstep after the main measurement (comma-separated of "
                    f"{', '.join(COMPARE_KINDS)}; 'none' skips)")
    ap.add_argument("--frame-cache-mb", type=float, default=0.0, help="the world's frame cache, MB (default 0: off, every step renders)")
    ap.add_argument("--against", metavar="REF", help="also time the renderer of git ref REF on the same poses (same run); "
                    "'habitat': time habitat-sim on the same houses and actions")
    args = ap.parse_args()
    kinds = [] if args.compare.strip().lower() == "none" else [k.strip() for k in args.compare.split(",") if k.strip()]
    if unknown := [k for k in kinds if k not in COMPARE_KINDS]:
        ap.error(f"--compare: unknown renderer(s) {unknown}; choose from {', '.join(COMPARE_KINDS)} or 'none'")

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

    chosen = {"renderer": args.renderer} if args.renderer else {}
    settings = ProceduralSettings(num_scenes=args.scenes, episodes_per_scene=1, width=args.width, height=args.height,
                                  render_threads=args.threads, adaptive_rays=not args.full_rays, frame_cache_mb=args.frame_cache_mb,
                                  **chosen)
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
    from aecnav_cli.datasets.frames import level_camera_pose

    step_ms, step_cpu_ms, cast_ms, colour_ms, enc_ms, det_ms, poses = [], [], [], [], [], [], []
    for e in episodes:
        obs = world.reset(e, 0)
        enc.reset(e.object_category, [], 0)
        det.reset(e.object_category, [], 0)
        for k in range(args.steps):
            c0, t, tc = cast_total[0], time.perf_counter(), time.process_time()
            obs = world.act(pattern[k % len(pattern)])
            t1 = time.perf_counter()
            obs.rgb  # the whole frame: the world shades the colour when it is first read
            step_ms.append((time.perf_counter() - t) * 1e3)
            step_cpu_ms.append((time.process_time() - tc) * 1e3)
            colour_ms.append((time.perf_counter() - t1) * 1e3)
            cast_ms.append(cast_total[0] - c0)
            if args.against and args.against != "habitat":
                x, y, yaw = world.agent_pose_house()
                poses.append((e.scene_id, level_camera_pose(x, y, settings.camera_height, yaw)))
            t = time.perf_counter()
            f = enc.encode(obs)
            enc_ms.append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            det.detect(obs, f)
            det_ms.append((time.perf_counter() - t) * 1e3)
    bare_ms, bare_cpu_ms = [], []  # the same actions in a run that reads no colour (oracle perception)
    for e in episodes:
        world.reset(e, 0)
        for k in range(args.steps):
            t, tc = time.perf_counter(), time.process_time()
            world.act(pattern[k % len(pattern)])
            bare_ms.append((time.perf_counter() - t) * 1e3)
            bare_cpu_ms.append((time.process_time() - tc) * 1e3)
    step = float(np.median(step_ms))
    step_cpu = float(np.median(step_cpu_ms))
    cast = float(np.median(cast_ms))
    bare = float(np.median(bare_ms))
    fc = world.frame_cache
    result = {
        "benchmark": "sim_speed", "renderer": settings.renderer,
        "renderer_class": type(world.scene(episodes[0].scene_id).renderer).__name__, "width": args.width, "height": args.height, "threads": args.threads, "adaptive_rays": not args.full_rays,
        "steps": len(step_ms), "step_ms_median": round(step, 2), "steps_per_s": round(1e3 / step, 1),
        "step_cpu_ms_median": round(step_cpu, 2), "steps_per_cpu_s": round(1e3 / step_cpu, 1),
        "frame_cache_mb": settings.frame_cache_mb, "frame_cache_hit_rate": round(fc.hit_rate, 4),
        "raycast_ms_median": round(cast, 2), "raycast_share": round(cast / step, 3),
        "colour_ms_median": round(float(np.median(colour_ms)), 2), "step_without_colour_ms_median": round(bare, 2),
        "step_without_colour_cpu_ms_median": round(float(np.median(bare_cpu_ms)), 2),
        "oracle_encoder_ms_median": round(float(np.median(enc_ms)), 2), "oracle_detector_ms_median": round(float(np.median(det_ms)), 2),
        "episode_set_generation_s": round(gen_s, 2), "episode_set_size": n_eps,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cpus", "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    print(f"render + collision ({result['renderer_class']}): {step:.1f} ms/step median -> {1e3 / step:.1f} steps/s at "
          f"{args.width}x{args.height}, {args.threads or 'all'} rendering thread(s)")
    print(f"CPU time: {step_cpu:.1f} ms/step median -> {1e3 / step_cpu:.1f} steps per CPU second; "
          f"frame cache ({settings.frame_cache_mb:g} MB) hit rate {100 * fc.hit_rate:.1f} %")
    print(f"ray casting: {cast:.1f} ms median ({100 * cast / step:.0f} % of a step); colour read {result['colour_ms_median']} ms")
    print(f"a step whose colour nobody reads (oracle perception): {bare:.1f} ms median -> {1e3 / bare:.1f} steps/s")
    print(f"oracle encoder {result['oracle_encoder_ms_median']} ms, detector {result['oracle_detector_ms_median']} ms per frame")
    print(f"default episode set ({n_eps} episodes, {ProceduralSettings().num_scenes} houses) generated in {gen_s:.1f} s")
    if args.against == "habitat":
        import multiprocessing

        from _habitat_speed import habitat_speed

        # a process of its own: habitat-sim and the rasteriser both draw through EGL, and habitat-sim's frames go
        # wrong once another context has been current in its process (tests/habitat/test_real_habitat.py)
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            result["against"] = a = pool.apply(habitat_speed, (settings, pattern, args.steps))
        print(f"habitat-sim {a['habitat_sim']} on the same houses and actions ({a['sensors']}, gpu_device_id {a['gpu_device_id']}): "
              f"{a['step_ms_median']} ms/step median -> {a['steps_per_s']} steps/s; renderer start-up {a['startup_s']} s")
    elif args.against:
        result["against"] = _against(args.against, world, poses)
        a = result["against"]
        print(f"same run, renderer at {a['ref']} vs now on {a['renders']} poses: {a['old_cpu_ms_median']} vs {a['new_cpu_ms_median']} "
              f"CPU ms median per render, {a['old_over_new']}x; identical frames: {a['identical_frames']}")
    if kinds:
        base = settings.model_copy(update={"frame_cache_mb": 0.0})
        result["compare"] = c = compare_renderers(kinds, base, args.steps, pattern)
        print(f"side by side in lockstep ({args.steps} steps x {len(episodes)} houses each, colour read):")
        for k in kinds:
            print(f"  {k:8s} ({c[k]['renderer_class']}): {c[k]['step_ms_median']:.2f} ms/step ({c[k]['steps_per_s']} steps/s), "
                  f"CPU {c[k]['step_cpu_ms_median']:.2f} ms; without the colour {c[k]['step_without_colour_ms_median']:.2f} ms")
        if "step_over_naive" in c:
            print(f"  {kinds[0]} / naive full-frame cast: {c['step_over_naive']} (wall), {c['step_cpu_over_naive']} (CPU)")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
