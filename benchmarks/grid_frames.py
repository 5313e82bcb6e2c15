"""How many of an ablation's frames repeat a pose already rendered: within a row, and across rows.

    python benchmarks/grid_frames.py [--grid configs/ablations/paper.yaml] [--rows 8] [--episodes 6]
                                     [--size 640x480]

Runs ``--episodes`` episodes (spread over the default set) of the grid's first ``--rows`` rows that
differ in ``nav`` alone, in this process with the world's frame cache off, and records the key
(house, exact camera pose) of every frame the world renders. Then it replays those keys through an
LRU of 16, 64, 256 frames and an unbounded one, in two orders: row after row, each row its own
cache (``aecnav ablate`` before commit 65522b3, and still with ``share_frames=False``), and
episode by episode, the rows of an episode in turn on one cache (what a grid worker does,
`aecnav_cli.bench.gridrun`). Prints the share of renders each saves and one JSON line. The counts
do not depend on the machine or its load.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import OrderedDict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def lru_renders(keys: list, cap: int) -> int:
    """Renders an LRU of ``cap`` frames needs for the lookups ``keys``."""
    cache: OrderedDict = OrderedDict()
    renders = 0
    for k in keys:
        if k in cache:
            cache.move_to_end(k)
            continue
        renders += 1
        cache[k] = None
        if len(cache) > cap:
            cache.popitem(last=False)
    return renders


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--grid", default=str(ROOT / "configs" / "ablations" / "paper.yaml"))
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.yaml"))
    ap.add_argument("--rows", type=int, default=8, help="rows of the grid to run (the first that differ in nav alone)")
    ap.add_argument("--episodes", type=int, default=6, help="episodes, spread evenly over the first 100")
    ap.add_argument("--size", default="640x480", help="image size WxH")
    args = ap.parse_args(argv)
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        print(f"error: --size {args.size!r}: give WIDTHxHEIGHT, e.g. 640x480", file=sys.stderr)
        return 2
    if args.rows < 1 or args.episodes < 1:
        print("error: --rows and --episodes need at least 1", file=sys.stderr)
        return 2

    from aecnav_cli.bench.ablate import _overrides, expand, load_grid
    from aecnav_cli.bench.gridrun import group_key
    from aecnav_cli.episode.runner import EpisodeRunner
    from aecnav_cli.config import apply_overrides, load_config
    from aecnav_plugins.sims.procedural import world as W

    base = load_config(args.config, ["run.episodes=100", f"sim.width={w}", f"sim.height={h}", "sim.frame_cache_mb=0"])
    grid_path = Path(args.grid)
    rows, cfgs = [], []
    for variant in expand(load_grid(grid_path)):
        cfg = apply_overrides(base, _overrides(variant, grid_path)) if (variant.set or variant.config) else base
        if group_key(cfg) == group_key(base) and all(cfg != c for c in cfgs):
            rows.append(variant.name)
            cfgs.append(cfg)
        if len(rows) == args.rows:
            break

    keys: list = []
    key = W.FrameCache.key

    def spy(scene_id, pose):
        k = key(scene_id, pose)
        keys.append(k)
        return k

    W.FrameCache.key = staticmethod(spy)
    seqs: dict[tuple[int, str], list] = {}
    for i, (name, cfg) in enumerate(zip(rows, cfgs)):
        with EpisodeRunner(cfg) as runner:
            specs = runner.episodes()
            specs = specs[:: max(1, len(specs) // args.episodes)][: args.episodes]
            for spec in specs:
                keys.clear()
                runner.run(spec)
                seqs[(i, spec.episode_id)] = list(keys)
        print(f"{name}: {sum(len(seqs[(i, s.episode_id)]) for s in specs)} frames", flush=True)
    W.FrameCache.key = staticmethod(key)

    episodes = sorted({e for _, e in seqs})
    total = sum(len(v) for v in seqs.values())
    out = {"benchmark": "grid_frames", "grid": str(grid_path), "rows": rows, "episodes": len(episodes), "size": [w, h],
           "frames": total, "saved": {}}
    print(f"{total} frames of {len(rows)} rows x {len(episodes)} episodes at {w}x{h}; renders saved:")
    for cap in (16, 64, 256, None):
        c = cap or 10**12
        row_after_row = sum(lru_renders(v, c) for v in seqs.values())
        by_episode = sum(lru_renders([k for i in range(len(rows)) for k in seqs.get((i, e), [])], c) for e in episodes)
        label = f"{cap} frames" if cap else "unbounded"
        out["saved"][label] = {"row_after_row": round(1 - row_after_row / total, 4), "episode_by_episode": round(1 - by_episode / total, 4)}
        print(f"  cache of {label:>10}: row after row {100 * (1 - row_after_row / total):5.1f} %, "
              f"episode by episode {100 * (1 - by_episode / total):5.1f} %")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
