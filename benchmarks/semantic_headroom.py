"""How many steps could a semantic prior save in the embedded world, and how many does the value map save?

    python benchmarks/semantic_headroom.py [--config configs/default.yaml] [--episodes 100] [--size 160x120] [--workers 2]

Runs the same episodes four ways and compares each with geometric exploration (U = G~ - C~):

- ``geometric``: ``nav.explore.use_semantic=false``.
- ``value map``: the method as configured (S(f) from the VLFM value map of the oracle scene scores).
- ``true S, Eq. 8``: S(f) replaced by minus the true geodesic distance from the frontier's target
  cell to the goal (a perfect prior), combined with G and C exactly as Eq. 8 does.
- ``true S only``: the same perfect S with lambda_info = lambda_dist = 0.

``--variants`` picks others, the first being the reference of the differences; two more are known:
``nearest`` (nearest frontier, no S) and ``value map only`` (S alone, as VLFM chooses frontiers).

The two ``true S`` rows bound what any semantic prior can do through frontier choice in this world;
the ``value map`` row is what the method's prior does. Steps are per episode (STOP or the budget);
"first seen" is the step at which the goal first covers enough of the image (the runner's
``first_seen_step``; an episode that never sees it counts the step budget). Differences are paired
over episodes, with a 95 % bootstrap interval. Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from aecnav_cli.bench.stats import paired_bootstrap
from aecnav_cli.config import load_config
from aecnav_cli.errors import AecnavError

VARIANTS = {
    "geometric": (["nav.explore.use_semantic=false"], False),
    "value map": ([], False),
    "true S, Eq. 8": ([], True),
    "true S only": (["nav.explore.lambda_info=0.0", "nav.explore.lambda_dist=0.0"], True),
    "nearest": (["nav.explore.selection=nearest"], False),
    "value map only": (["nav.explore.lambda_info=0.0", "nav.explore.lambda_dist=0.0"], False),
}
DEFAULT_VARIANTS = ("geometric", "value map", "true S, Eq. 8", "true S only")
UNREACHABLE_M = 100.0
"""S(f) of a frontier whose target has no path to the goal: farther than any house."""


def _true_semantic_explorer(nav, world):
    """An Explorer whose S(f) is minus the true geodesic distance from the frontier target to the goal."""
    from aecnav_cli.nav.explore import Explorer

    class TrueSemanticExplorer(Explorer):
        def _semantic(self, maps, cell):
            d = world.geodesic_to_goal(maps.cell_to_world(cell))
            return -d if math.isfinite(d) else -UNREACHABLE_M

    return TrueSemanticExplorer(nav.explore, nav.map)


def _run_chunk(task: tuple) -> list[dict]:
    config, overrides, true_s, ids = task
    from aecnav_cli.bench.runner import EpisodeRunner

    cfg = load_config(config, overrides)
    with EpisodeRunner(cfg) as runner:
        if true_s:
            runner.agent.explorer = _true_semantic_explorer(cfg.nav, runner.world)
        by_id = {e.episode_id: e for e in runner.episodes()}
        budget = int(cfg.nav.control.max_steps)
        out = []
        for i in ids:
            r = runner.run(by_id[i])
            if r.get("error"):
                raise RuntimeError(f"episode {i}: {r['error']}")
            seen = r["first_seen_step"]
            out.append({"episode_id": i, "success": float(r["success"]), "steps": float(r["steps"]),
                        "first_seen": float(seen if seen is not None else budget)})
        return out


def _parse_variants(text: str) -> list[str]:
    """Split on commas, rejoining pieces that only make a known name together ("true S, Eq. 8")."""
    names, buf = [], ""
    for piece in text.split(","):
        buf = f"{buf},{piece}" if buf else piece
        if buf.strip() in VARIANTS:
            names.append(buf.strip())
            buf = ""
    if buf.strip() or not names:
        raise SystemExit(f"error: unknown variant {buf.strip()!r} in --variants; known: {', '.join(VARIANTS)}")
    return names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/default.yaml")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--size", default="160x120", help="render size WxH (the 640x480 default takes about 4x longer)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", default=",".join(DEFAULT_VARIANTS),
                    help=f"comma-separated, the first is the reference; known: {', '.join(VARIANTS)} (a comma inside a name stays: 'true S, Eq. 8')")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="extra config override, repeatable")
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    chosen = _parse_variants(args.variants)
    base = [f"run.episodes={args.episodes}", f"sim.width={width}", f"sim.height={height}", *args.sets]
    cfg = load_config(args.config, base)
    from aecnav_cli.bench.runner import EpisodeRunner

    with EpisodeRunner(cfg) as runner:
        ids = [e.episode_id for e in runner.episodes()]
        if any(VARIANTS[name][1] for name in chosen) and not hasattr(runner.world, "geodesic_to_goal"):
            raise SystemExit(f"error: sim {cfg.sim.type!r} has no geodesic_to_goal, which the 'true S' variants need; "
                             "use the procedural sim or leave those variants out with --variants")
    n_chunks = max(1, args.workers) * 2
    chunks = [ids[k::n_chunks] for k in range(n_chunks)]
    tasks, owners = [], []
    for name in chosen:
        sets, true_s = VARIANTS[name]
        for ch in chunks:
            if ch:
                tasks.append((args.config, base + sets, true_s, ch))
                owners.append(name)
    results: dict[str, dict[str, dict]] = {name: {} for name in chosen}
    with ProcessPoolExecutor(max_workers=max(1, args.workers), mp_context=mp.get_context("spawn")) as pool:
        for name, rows in zip(owners, pool.map(_run_chunk, tasks)):
            results[name].update({r["episode_id"]: r for r in rows})

    def col(name, key):
        return np.array([results[name][i][key] for i in ids])

    ref = chosen[0]
    print(f"{len(ids)} episodes at {width}x{height}, differences against {ref} (95 % bootstrap CI)")
    print(f"{'variant':16s} {'SR':>5s} {'steps':>7s} {'first seen':>11s}   {'d steps':>22s}   {'d first seen':>22s}")
    summary = {}
    for name in chosen:
        row = {"sr": 100 * col(name, "success").mean(), "steps": col(name, "steps").mean(), "first_seen": col(name, "first_seen").mean()}
        text = f"{name:16s} {row['sr']:5.1f} {row['steps']:7.1f} {row['first_seen']:11.1f}"
        if name != ref:
            for key in ("steps", "first_seen"):
                d = paired_bootstrap(col(ref, key), col(name, key))
                row[f"d_{key}"], row[f"d_{key}_ci"] = d.diff, [d.lo, d.hi]
                text += f"   {d.diff:+7.1f} [{d.lo:+6.1f}, {d.hi:+6.1f}]"
        print(text)
        summary[name] = row
    print(json.dumps({"benchmark": "semantic_headroom", "episodes": len(ids), "size": f"{width}x{height}", "reference": ref,
                      "variants": summary}))


if __name__ == "__main__":
    try:
        main()
    except AecnavError as exc:  # a bad config or override: one line, no traceback
        raise SystemExit(f"error: {exc}") from None
