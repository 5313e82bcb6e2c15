"""Record the golden decision trace of the decision-replay test (run once, from the repository root).

    python tests/nav_maps/golden/make_decision_trace.py [--episodes 000_000 007_003 004_007 008_003]

Runs the given episodes of the default procedural set at 160x120 with the default config (the same
recorder as ``aecnav run --record-frames``), then replays their frames through
``tests/nav_maps/replay.py`` with the rule the test replays with (``test_decision_replay.old_rule``:
the pre-issue-14 selection, viewpoints counted from the agent, every frontier scored) and writes
``tests/nav_maps/golden/decisions.npz``: per episode ``<id>/depth_mm`` (N, H, W) uint16 millimetres
(the replay reads these, so the quantisation is part of the fixture), ``<id>/pose`` (N, 4, 4),
``<id>/scene_score`` (N,), the intrinsics, and the decisions of `replay.replay` (``<id>/target``,
``<id>/action``, ``<id>/n_frontiers``, ``<id>/frontiers``). Rerunning it with newer planner code
overwrites the golden: only do that on purpose, and say why in the commit.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from tests.nav_maps.replay import camera_of, replay  # noqa: E402
from tests.nav_maps.test_decision_replay import old_rule  # noqa: E402  (the rule the test replays with)

OUT = Path(__file__).with_name("decisions.npz")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", nargs="+", default=["000_000", "007_003", "004_007", "008_003"])
    args = ap.parse_args()
    from aecnav_cli.episode.runner import EpisodeRunner
    from aecnav_cli.config import load_config

    cfg = load_config(ROOT / "configs/default.yaml", ["sim.width=160", "sim.height=120", "run.workers=1"])
    arrays: dict[str, np.ndarray] = {"episodes": np.array(args.episodes)}
    with EpisodeRunner(cfg) as runner, tempfile.TemporaryDirectory() as tmp:
        specs = {s.episode_id: s for s in runner.world.episodes()}
        for eid in args.episodes:
            path = Path(tmp) / f"{eid}.npz"
            res = runner.run(specs[eid], record_frames=path)
            z = dict(np.load(path))
            depth_mm = np.round(z["depth"] * 1000.0).astype(np.uint16)
            cam = camera_of({"width": z["width"], "height": z["height"], "fx": z["fx"], "fy": z["fy"], "cx": z["cx"],
                             "cy": z["cy"], "depth_min": z["depth_min_m"], "depth_max": z["depth_max_m"]})
            score = z["scene_score"].astype(np.float64)
            dec = replay(depth_mm.astype(np.float32) / 1000.0, z["pose"], score, cam, old_rule())
            p = f"{eid}/"
            arrays.update({p + "depth_mm": depth_mm, p + "pose": z["pose"], p + "scene_score": score,
                           p + "width": z["width"], p + "height": z["height"], p + "fx": z["fx"], p + "fy": z["fy"],
                           p + "cx": z["cx"], p + "cy": z["cy"], p + "depth_min": z["depth_min_m"],
                           p + "depth_max": z["depth_max_m"]})
            arrays.update({p + k: v for k, v in dec.items()})
            print(f"{eid}: {len(depth_mm)} frames, success={res.get('success')}, "
                  f"mean frontiers {dec['n_frontiers'].mean():.1f}, max {dec['n_frontiers'].max()}", flush=True)
    tmp_out = OUT.with_suffix(".tmp.npz")
    np.savez_compressed(tmp_out, **arrays)
    tmp_out.replace(OUT)
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
