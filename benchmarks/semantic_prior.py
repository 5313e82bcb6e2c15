"""How informative is the oracle encoder's scene score about where the goal is?

    python benchmarks/semantic_prior.py [--episodes 30] [--poses 60] [--size 160x120]

For each of the first episodes of the default set, samples navigable poses with random headings,
and reports the Spearman correlation between the scene score at a pose and the geodesic distance
from it to the goal (negative = the score rises near the goal, as a semantic prior should). Ends
with one JSON line. This measures the world's prior, not the method's use of it.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from scipy.stats import spearmanr

from aecnav_plugins.encoders.oracle.encoder import OracleEncoder
from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings
from aecnav_plugins.sims.procedural.settings import ProceduralSettings
from aecnav_plugins.sims.procedural.world import ProceduralWorld


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--poses", type=int, default=60, help="poses sampled per episode")
    ap.add_argument("--size", default="160x120", help="render size WxH (the score depends little on it)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    world = ProceduralWorld(ProceduralSettings(width=width, height=height))
    encoder = OracleEncoder(OracleEncoderSettings())
    rng = np.random.default_rng(args.seed)
    rhos = []
    for ep in world.episodes()[: args.episodes]:
        world.reset(ep, 0)
        encoder.reset(ep.object_category, [], 0)
        scene = world.scene(ep.scene_id)
        lo, hi = np.zeros(2), np.asarray(scene.house.size_m, float)  # the house frame starts at its corner
        scores, dists = [], []
        for _ in range(50 * args.poses):
            if len(scores) >= args.poses:
                break
            xy = rng.uniform(lo, hi)
            if not scene.nav.is_navigable(xy):
                continue
            d = scene.geodesic(ep.object_category, xy)
            if not np.isfinite(d):
                continue
            obs = world.set_agent_pose(float(xy[0]), float(xy[1]), float(rng.uniform(-np.pi, np.pi)))
            scores.append(encoder.encode(obs).scene_score)
            dists.append(d)
        if len(scores) > 10:
            rhos.append(float(spearmanr(scores, dists).statistic))
    world.close()
    q25, med, q75 = np.percentile(rhos, [25, 50, 75])
    print(f"{len(rhos)} episodes: Spearman(scene score, geodesic distance to goal) median {med:.2f} (IQR {q25:.2f} .. {q75:.2f})")
    print(json.dumps({"benchmark": "semantic_prior", "episodes": len(rhos), "spearman_median": med,
                      "spearman_q25": q25, "spearman_q75": q75}))


if __name__ == "__main__":
    main()
