"""Small real episodes with forced outcomes, run once per session, for the diagnostics and the failure report.

- ``stuck``: the agent starts on the goal's nearest view point, facing it, with a stop distance it can
  never reach (``nav.evidence.stop_distance=0.01``, and no stop at its path's end: ``reach_stop_m=0``): it commits to the goal and stands beside it until
  the budget runs out.
- ``distractor``: the oracle detector returns, every frame, a false positive on an unrelated object
  scored as the goal (``detector.fp_*``): the agent commits to it and stops there, far from the goal.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.bench import results as R

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["sim.width=160", "sim.height=120", "run.workers=1", "sim.num_scenes=2"]
STUCK = SMALL + ["nav.evidence.stop_distance=0.01", "nav.evidence.reach_stop_m=0", "nav.control.max_steps=80"]
DISTRACTOR = SMALL + ["detector.fp_rate=1.0", "detector.fp_object_share=1.0", "detector.fp_goal_score_low=0.97",
                      "detector.fp_goal_score_high=0.99", "detector.fp_confuser_score_max=0.0", "nav.control.max_steps=60"]
STUCK_EPISODE, DISTRACTOR_EPISODE = 2, 2  # indices into the two-house set whose forced outcome these give


def _runner(overrides: list[str]):
    from aecnav_cli.config import load_config
    from aecnav_cli.episode.runner import EpisodeRunner

    return load_config(ROOT / "configs" / "default.yaml", overrides), EpisodeRunner


def at_goal(runner, spec):
    """``spec`` started on the view point nearest to its first goal instance, facing the instance."""
    g = runner.world.scene(spec.scene_id).goals(spec.object_category)[0]
    vps = np.asarray(g.view_points)
    vp = vps[np.argmin(np.linalg.norm(vps[:, :2] - np.asarray(g.position)[:2], axis=1))]
    to = np.asarray(g.position)[:2] - vp[:2]
    return dataclasses.replace(spec, episode_id=f"{spec.episode_id}_at_goal", start_position=(float(vp[0]), float(vp[1]), 0.0),
                               start_yaw_rad=float(np.arctan2(to[1], to[0])))


@pytest.fixture(scope="session")
def forced_results(tmp_path_factory) -> dict:
    """``{"stuck": record, "distractor": record, "distractor_again": record, "dir": results folder}``; the
    folder holds both records, a config.yaml, and the distractor episode's recording."""
    out = tmp_path_factory.mktemp("forced") / "run"
    out.mkdir()
    found: dict = {"dir": out}
    cfg, Runner = _runner(STUCK)
    with Runner(cfg) as r:
        found["stuck"] = r.run(at_goal(r, r.episodes()[STUCK_EPISODE]))
    R.atomic_write_text(out / R.CONFIG_FILE, __import__("yaml").safe_dump(cfg.to_data()))
    cfg, Runner = _runner(DISTRACTOR)
    with Runner(cfg) as r:
        spec = r.episodes()[DISTRACTOR_EPISODE]
        found["distractor"] = r.run(spec, recording_dir=out / R.RECORDINGS)
        found["distractor_again"] = r.run(spec)
    for rec in (found["stuck"], found["distractor"]):
        R.append_jsonl(out / R.EPISODES_FILE, rec)
    return found
