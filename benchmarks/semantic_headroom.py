"""How many steps could a semantic prior save in the embedded world, and how many does the value map save?

    python benchmarks/semantic_headroom.py [--config configs/default.yaml] [--episodes 100] [--size 160x120] [--workers 2]

Runs the same episodes four ways and compares each with geometric exploration (U = G~ - C~):

- ``geometric``: ``nav.explore.use_semantic=false``.
- ``value map``: the method as configured (S(f) from the VLFM value map of the oracle scene scores).
- ``true S, Eq. 8``: S(f) replaced by minus the true geodesic distance from the frontier's target
  cell to the goal (a perfect prior), combined with G and C exactly as Eq. 8 does.
- ``true S only``: the same perfect S with lambda_info = lambda_dist = 0.
- ``room prior, Eq. 8``: the bound of a perfect, noise-free *adjacent-room* prior: S(f) = 1 when
  the frontier's target cell lies in a room that holds a goal instance, 0.5 in a room one door
  away from one, 0 otherwise (the world's ``goal_room_hops``), through Eq. 8. It is what a prior
  that knew every room's contents exactly, and looked no further than the next door, could give;
  "true S" uses the exact geodesic distance, which no prior can know.

``--variants`` picks others, the first being the reference of the differences; two more are known:
``nearest`` (nearest frontier, no S), ``value map only`` (S alone, as VLFM chooses frontiers) and
``room prior only`` (the adjacent-room S alone).

The two ``true S`` rows bound what any semantic prior can do through frontier choice in this world;
the ``room prior`` rows bound what a room-level prior can; the ``value map`` row is what the
method's prior does. Steps are per episode (STOP or the budget); "first seen" is the step of the
first sighting of the goal (the world's ``first_sighting_step``: enough goal pixels inside the depth
range; the runner's ``first_seen_step`` for a world without it; an episode that never sights it
counts the step budget). Differences are paired over episodes, with a 95 % house-clustered
bootstrap interval (resample houses, then episodes within them). Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from aecnav_cli.bench.stats import INTERVAL_NOTE, clustered_bootstrap
from aecnav_cli.config import load_config
from aecnav_cli.errors import AecnavError

ALONE = ["nav.explore.lambda_info=0.0", "nav.explore.lambda_dist=0.0"]
VARIANTS = {  # name: (overrides, S(f) source: None = the method's value map, "true" = geodesic, "room" = adjacent rooms)
    "geometric": (["nav.explore.use_semantic=false"], None),
    "value map": ([], None),
    "true S, Eq. 8": ([], "true"),
    "true S only": (ALONE, "true"),
    "room prior, Eq. 8": ([], "room"),
    "room prior only": (ALONE, "room"),
    "nearest": (["nav.explore.selection=nearest"], None),
    "value map only": (ALONE, None),
}
DEFAULT_VARIANTS = ("geometric", "value map", "true S, Eq. 8", "true S only", "room prior, Eq. 8")
ROOM_PRIOR_S = {0: 1.0, 1: 0.5}
"""S(f) of the perfect adjacent-room prior by doors to the nearest goal room; farther (or off the rooms): 0."""
GROUND_TRUTH = {"true": "geodesic_to_goal", "room": "goal_room_hops"}
"""The world method each S(f) source needs."""
UNREACHABLE_M = 100.0
"""S(f) of a frontier whose target has no path to the goal: farther than any house."""


def _true_semantic_explorer(nav, world):
    """An Explorer whose S(f) is minus the true geodesic distance from the frontier target to the goal."""
    from aecnav_cli.nav.explore import Explorer

    class TrueSemanticExplorer(Explorer):
        def semantic_values(self, maps, targets):
            d = np.array([world.geodesic_to_goal(maps.cell_to_world(cell)) for cell in targets], dtype=np.float64)
            return np.where(np.isfinite(d), -d, -UNREACHABLE_M)

    return TrueSemanticExplorer(nav.explore, nav.map)


def _room_prior_explorer(nav, world):
    """An Explorer whose S(f) is a perfect adjacent-room prior (``ROOM_PRIOR_S`` of the doors to the nearest goal room)."""
    from aecnav_cli.nav.explore import Explorer

    class RoomPriorExplorer(Explorer):
        def semantic_values(self, maps, targets):
            return np.array([ROOM_PRIOR_S.get(world.goal_room_hops(maps.cell_to_world(cell)), 0.0) for cell in targets],
                            dtype=np.float64)

    return RoomPriorExplorer(nav.explore, nav.map)


def _run_chunk(task: tuple) -> list[dict]:
    config, overrides, source, ids = task
    from aecnav_cli.episode.runner import EpisodeRunner

    cfg = load_config(config, overrides)
    with EpisodeRunner(cfg) as runner:
        if source == "true":
            runner.agent.explorer = _true_semantic_explorer(cfg.nav, runner.world)
        elif source == "room":
            runner.agent.explorer = _room_prior_explorer(cfg.nav, runner.world)
        by_id = {e.episode_id: e for e in runner.episodes()}
        budget = int(cfg.nav.control.max_steps)
        out = []
        for i in ids:
            r = runner.run(by_id[i])
            if r.get("error"):
                raise RuntimeError(f"episode {i}: {r['error']}")
            seen = r["first_sighting_step"] if "first_sighting_step" in r else r["first_seen_step"]
            out.append({"episode_id": i, "scene_id": r["scene_id"], "success": float(r["success"]), "steps": float(r["steps"]),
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
    from aecnav_cli.episode.runner import EpisodeRunner

    with EpisodeRunner(cfg) as runner:
        ids = [e.episode_id for e in runner.episodes()]
        for name in chosen:
            need = GROUND_TRUTH.get(VARIANTS[name][1])
            if need and not hasattr(runner.world, need):
                raise SystemExit(f"error: sim {cfg.sim.type!r} has no {need}, which the variant {name!r} needs; "
                                 "use the procedural sim or leave that variant out with --variants")
    n_chunks = max(1, args.workers) * 2
    chunks = [ids[k::n_chunks] for k in range(n_chunks)]
    tasks, owners = [], []
    for name in chosen:
        sets, source = VARIANTS[name]
        for ch in chunks:
            if ch:
                tasks.append((args.config, base + sets, source, ch))
                owners.append(name)
    results: dict[str, dict[str, dict]] = {name: {} for name in chosen}
    with ProcessPoolExecutor(max_workers=max(1, args.workers), mp_context=mp.get_context("spawn")) as pool:
        for name, rows in zip(owners, pool.map(_run_chunk, tasks)):
            results[name].update({r["episode_id"]: r for r in rows})

    def col(name, key):
        return np.array([results[name][i][key] for i in ids])

    ref = chosen[0]
    houses = [results[ref][i]["scene_id"] for i in ids]
    n_h = len(set(houses))
    print(f"{len(ids)} episodes in {n_h} house{'' if n_h == 1 else 's'} at {width}x{height}, differences against {ref} ({INTERVAL_NOTE})")
    print(f"{'variant':18s} {'SR':>5s} {'steps':>7s} {'first seen':>11s}   {'d steps':>22s}   {'d first seen':>22s}")
    summary = {}
    for name in chosen:
        row = {"sr": 100 * col(name, "success").mean(), "steps": col(name, "steps").mean(), "first_seen": col(name, "first_seen").mean()}
        text = f"{name:18s} {row['sr']:5.1f} {row['steps']:7.1f} {row['first_seen']:11.1f}"
        if name != ref:
            for key in ("steps", "first_seen"):
                d = clustered_bootstrap(col(ref, key), col(name, key), houses)
                row[f"d_{key}"], row[f"d_{key}_ci"] = d.diff, [d.lo, d.hi]
                text += f"   {d.diff:+7.1f} [{d.lo:+6.1f}, {d.hi:+6.1f}]"
        print(text)
        summary[name] = row
    print(json.dumps({"benchmark": "semantic_headroom", "episodes": len(ids), "houses": len(set(houses)),
                      "size": f"{width}x{height}", "reference": ref, "interval": INTERVAL_NOTE, "variants": summary}))


if __name__ == "__main__":
    try:
        main()
    except AecnavError as exc:  # a bad config or override: one line, no traceback
        raise SystemExit(f"error: {exc}") from None
