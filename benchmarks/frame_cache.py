"""How often the embedded world sees a pose again, and what the frame cache (``frame_cache_mb``) saves.

    python benchmarks/frame_cache.py [--config configs/default.yaml] [--episodes 10] [--size 160x120]
                                     [--variant nav.explore.use_semantic=false] [--cache-mb 90]

Runs the first ``--episodes`` of the config's episode set in this process, once per variant (the
base config, then each ``--variant`` override), and logs every frame the world renders by its exact
cache key (scene, pose bytes). Reports per variant: the cache's measured hit rate (the cache is
emptied at the start of each episode, so this counts repeats within an episode), the share of
frames whose exact pose already appeared earlier in the same episode (an unbounded cache), the
share that would repeat if poses were rounded to 1 mm and 1e-6 rad (what exact keys lose to
floating-point drift of the yaw), and, for each later variant, the share of its frames whose
pose the base variant's run of the same episode already rendered (what a cache shared across
the variants of an ablation could serve; the runner builds a new world per variant, so the
in-memory cache does not), and the hit rate an LRU of 1 to 256 frames would reach on the same
poses. Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import time

LRU_FRAMES = (1, 2, 4, 8, 16, 32, 64, 256)
"""Capacities (frames) at which the logged poses are replayed through an LRU (a 640 x 480 frame is 5.5 MB in the cache)."""

def _rounded(key: tuple) -> tuple:
    """(scene, x mm, y mm, yaw 1e-6 rad) of a cache key: the pose, rounded."""
    import math

    pose = struct.unpack("16d", key[1])
    yaw = math.atan2(pose[6], pose[2])  # the camera z axis (column 2) is (cos yaw, sin yaw, 0)
    return key[0], round(pose[3] * 1e3), round(pose[7] * 1e3), round(yaw * 1e6)


def lru_hit_rate(keys: dict[str, list], capacity: int) -> float:
    """Hit rate of an LRU of ``capacity`` frames, emptied at each episode, on the logged keys."""
    from collections import OrderedDict

    hits = n = 0
    for ks in keys.values():
        lru: OrderedDict = OrderedDict()
        for k in ks:
            n += 1
            if k in lru:
                hits += 1
                lru.move_to_end(k)
            else:
                lru[k] = True
                if len(lru) > capacity:
                    lru.popitem(last=False)
    return hits / max(n, 1)


def run_variant(config: str, overrides: list[str], episodes: int, cache_mb: float) -> dict:
    """Run the episodes; returns {"keys": {episode_id: [key, ...]}, "hits", "misses", "render_s"}."""
    from aecnav_cli.episode.runner import EpisodeRunner
    from aecnav_cli.config import load_config

    cfg = load_config(config, [f"run.episodes={episodes}", f"sim.frame_cache_mb={cache_mb}", *overrides])
    keys: dict[str, list] = {}
    with EpisodeRunner(cfg) as runner:
        cache = runner.world.frame_cache
        inner, current, render_s = cache.get, [None], [0.0]

        def logged(key, render, _inner=inner):
            keys.setdefault(current[0], []).append(key)

            def timed():
                t = time.process_time()
                out = render()
                render_s[0] += time.process_time() - t
                return out

            return _inner(key, timed)

        cache.get = logged
        for spec in runner.episodes():
            current[0] = spec.episode_id
            cache.clear()  # per-episode hit rate: nothing carried over from the previous episode
            result = runner.run(spec)
            if result.get("error"):
                raise SystemExit(f"episode {spec.episode_id} failed: {result['error']}")
        return {"keys": keys, "hits": cache.hits, "misses": cache.misses, "render_s": render_s[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/default.yaml")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--size", default="160x120", help="WIDTHxHEIGHT of the camera (the pose statistics barely depend on it)")
    ap.add_argument("--variant", action="append", default=[], help="an override (key=value) giving a second run to compare")
    ap.add_argument("--cache-mb", type=float, default=90.0, help="the frame cache of each run, MB (the setting's default: 90)")
    args = ap.parse_args()
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise SystemExit(f"--size {args.size!r}: expected WIDTHxHEIGHT, for example 640x480") from None
    base = [f"sim.width={w}", f"sim.height={h}"]
    runs = {"base": run_variant(args.config, base, args.episodes, args.cache_mb)}
    for v in args.variant:
        runs[v] = run_variant(args.config, base + [v], args.episodes, args.cache_mb)
    out = {}
    for name, r in runs.items():
        n = exact = near = shared = 0
        for ep, ks in r["keys"].items():
            seen, seen_r = set(), set()
            base_keys = set(runs["base"]["keys"].get(ep, ())) if name != "base" else set()
            for k in ks:
                exact += k in seen
                near += _rounded(k) in seen_r
                shared += k in base_keys
                seen.add(k)
                seen_r.add(_rounded(k))
            n += len(ks)
        lookups = r["hits"] + r["misses"]
        out[name] = {"frames": n, "cache_hit_rate": round(r["hits"] / max(lookups, 1), 4),
                     "repeat_exact": round(exact / max(n, 1), 4), "repeat_rounded": round(near / max(n, 1), 4),
                     "render_cpu_s": round(r["render_s"], 2),
                     "lru_hit_rate_by_frames": {c: round(lru_hit_rate(r["keys"], c), 4) for c in LRU_FRAMES}}
        if name != "base":
            out[name]["shared_with_base"] = round(shared / max(n, 1), 4)
    print(f"{'run':<40} {'frames':>7} {'cache hits':>10} {'exact repeats':>13} {'rounded':>8} {'shared w/ base':>14}")
    for name, o in out.items():
        by = ", ".join(f"{c}: {100 * v:.1f}%" for c, v in o["lru_hit_rate_by_frames"].items())
        print(f"{name:<40} LRU hit rate by capacity in frames: {by}")
    for name, o in out.items():
        print(f"{name:<40} {o['frames']:>7} {100 * o['cache_hit_rate']:>9.1f}% {100 * o['repeat_exact']:>12.1f}% "
              f"{100 * o['repeat_rounded']:>7.1f}% {100 * o.get('shared_with_base', 0):>13.1f}%")
    print(json.dumps({"benchmark": "frame_cache", "config": args.config, "episodes": args.episodes, "size": args.size,
                      "cache_mb": args.cache_mb, "runs": out, "load_avg_1min": round(os.getloadavg()[0], 2)}))


if __name__ == "__main__":
    main()
