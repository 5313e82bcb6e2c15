"""Does S(f) point at the goal? Per-decision statistics of the frontier terms against the truth.

    python benchmarks/frontier_trace.py [--config configs/default.yaml] [--episodes 60] [--size 160x120] [--set K=V ...]

Runs the episodes with the method as configured and, at every frontier decision with at least
three candidates, records S(f), G(f), C(f) of each candidate and the true geodesic distance from
its target cell to the goal. Reports, over decisions: the median span of S (max - min, in scene
score units: min-max normalisation stretches it to [0, 1]), the median Spearman correlation of
each term with the true distance (negative = the term rises toward the goal), and the median regret
(true distance of the chosen-by-that-term frontier minus the best candidate's). Decisions of one
house are not independent, so each median Spearman comes with a 95 % house-clustered bootstrap
interval (resample houses, then decisions within them) and the range of the per-house medians. Ends
with one JSON line. Needs a sim with ``geodesic_to_goal`` (the procedural one).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from scipy.stats import spearmanr

from aecnav_cli.bench.stats import INTERVAL_NOTE, clustered_interval
from aecnav_cli.config import load_config
from aecnav_cli.errors import AecnavError

MIN_CANDIDATES = 3


def _recording_explorer(nav, world, maps, rows: list):
    """An Explorer that appends (S, G, C, true distance) of every scored candidate set to ``rows``;
    ``maps``: the agent's maps (one object for the whole run), to place the target cells."""
    from aecnav_cli.nav.explore import Explorer

    class RecordingExplorer(Explorer):
        def _score(self, cands):
            super()._score(cands)
            if len(cands) < MIN_CANDIDATES:
                return
            d = [world.geodesic_to_goal(maps.cell_to_world(f.target_cell)) for f in cands]
            rows.append(np.array([[f.semantic, f.info_gain, f.cost_m, x] for f, x in zip(cands, d)]))

    return RecordingExplorer(nav.explore, nav.map)


def _stats(rows: list[np.ndarray], houses: list[str] | None = None) -> dict:
    """Per-decision statistics; ``houses``: the house of each row (for the clustered intervals)."""
    houses = houses if houses is not None else ["?"] * len(rows)
    spans, rho = [], {"S": [], "G": [], "C": []}
    rho_house: dict[str, list[str]] = {"S": [], "G": [], "C": []}
    regret = {"S": [], "G": [], "C": [], "random": []}
    for r, house in zip(rows, houses):
        r = r[np.isfinite(r[:, 3])]
        if len(r) < MIN_CANDIDATES or np.ptp(r[:, 3]) == 0:
            continue
        dist = r[:, 3]
        spans.append(float(np.ptp(r[:, 0])))
        for k, col, best in (("S", 0, np.argmax), ("G", 1, np.argmax), ("C", 2, np.argmin)):
            if np.ptp(r[:, col]) > 0:
                rho[k].append(spearmanr(r[:, col], dist).statistic)
                rho_house[k].append(house)
                regret[k].append(dist[best(r[:, col])] - dist.min())
        regret["random"].append(dist.mean() - dist.min())
    ci, per_house = {}, {}
    for k, v in rho.items():
        v_arr, h_arr = np.asarray(v, float), np.asarray(rho_house[k])
        ok = np.isfinite(v_arr)
        ci[k] = list(clustered_interval(v_arr[ok], list(h_arr[ok]), np.median)) if ok.any() else [math.nan, math.nan]
        meds = [float(np.median(v_arr[ok & (h_arr == h)])) for h in sorted(set(h_arr[ok]))]
        per_house[k] = [min(meds), max(meds)] if meds else [math.nan, math.nan]
    return {
        "decisions": len(spans),
        "houses": len(set(houses)),
        "spearman_median_ci": ci,
        "spearman_per_house_median_range": per_house,
        "s_span_median": float(np.median(spans)) if spans else math.nan,
        "spearman_median": {k: float(np.nanmedian(v)) if v else math.nan for k, v in rho.items()},
        "regret_median_m": {k: float(np.median(v)) if v else math.nan for k, v in regret.items()},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/default.yaml")
    ap.add_argument("--episodes", type=int, default=60)
    ap.add_argument("--size", default="160x120", help="render size WxH")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="config override, repeatable")
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    cfg = load_config(args.config, [f"run.episodes={args.episodes}", f"sim.width={width}", f"sim.height={height}", *args.sets])
    from aecnav_cli.episode.runner import EpisodeRunner

    rows: list[np.ndarray] = []
    houses: list[str] = []
    with EpisodeRunner(cfg) as runner:
        if not hasattr(runner.world, "geodesic_to_goal"):
            raise SystemExit(f"error: sim {cfg.sim.type!r} has no geodesic_to_goal; use the procedural sim")
        runner.agent.explorer = _recording_explorer(cfg.nav, runner.world, runner.agent.maps, rows)
        for spec in runner.episodes():
            r = runner.run(spec)
            if r.get("error"):
                raise SystemExit(f"error: episode {spec.episode_id}: {r['error']}")
            houses += [spec.scene_id] * (len(rows) - len(houses))
    st = _stats(rows, houses)
    print(f"{st['decisions']} decisions over {args.episodes} episodes in {st['houses']} house{'' if st['houses'] == 1 else 's'} at {width}x{height} "
          f"(intervals: {INTERVAL_NOTE})")
    print(f"S span per decision (max - min): median {st['s_span_median']:.3f}")
    for k in ("S", "G", "C"):
        lo, hi = st["spearman_median_ci"][k]
        a, b = st["spearman_per_house_median_range"][k]
        print(f"{k}: Spearman with the true distance to the goal, median {st['spearman_median'][k]:+.2f} [{lo:+.2f}, {hi:+.2f}] "
              f"(per house {a:+.2f} to {b:+.2f}); regret of choosing by {k} alone, median {st['regret_median_m'][k]:.2f} m")
    print(f"a random candidate: regret median {st['regret_median_m']['random']:.2f} m")
    print(json.dumps({"benchmark": "frontier_trace", "episodes": args.episodes, "size": f"{width}x{height}", **st}))


if __name__ == "__main__":
    try:
        main()
    except AecnavError as exc:  # a bad config or override: one line, no traceback
        raise SystemExit(f"error: {exc}") from None
