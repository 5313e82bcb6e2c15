"""The episode runner: seeds, failure causes, per-stage timing, backends built once."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from aecnav_cli.episode.runner import CLOCK_FIELDS, STUCK_WINDOW_STEPS, episode_seed, failure_cause, stage_stats

from . import bench_fakes as F


def test_episode_seed_is_stable_across_processes_and_hash_seeds():
    code = "from aecnav_cli.episode.runner import episode_seed; print(episode_seed(7, 'scene-3/ep12'))"
    outs = {
        subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONHASHSEED": h},
                       capture_output=True, text=True, check=True).stdout.strip()
        for h in ("1", "2")
    }
    assert outs == {str(episode_seed(7, "scene-3/ep12"))}
    assert episode_seed(7, "a") != episode_seed(8, "a") != episode_seed(7, "b")
    assert 0 <= episode_seed(123, "x") < 2**31


def test_stage_stats_are_median_p95_sum_and_count():
    st = stage_stats([1.0, 2.0, 3.0, 4.0, 100.0])
    assert st["median"] == 3.0 and st["sum"] == 110.0 and st["n"] == 5
    assert 4.0 < st["p95"] <= 100.0
    assert stage_stats([]) == {"median": 0.0, "p95": 0.0, "sum": 0.0, "n": 0}


_MOVING = [np.array([0.1 * i, 0.0]) for i in range(STUCK_WINDOW_STEPS)]
_STILL = [np.array([0.0, 0.01 * (i % 2)]) for i in range(STUCK_WINDOW_STEPS)]


@pytest.mark.parametrize("kw, cause", [
    (dict(success=True, stopped=True), None),
    (dict(stopped=True, last_reason="no frontiers"), "no_frontiers"),
    (dict(stopped=True, last_reason="target reached (cluster 2)"), "stopped_at_distractor"),
    (dict(positions=_STILL, saw_target=True), "stuck"),
    (dict(last_reason="stuck recovery"), "stuck"),
    (dict(), "never_saw_target"),
    (dict(saw_target=True), "saw_but_did_not_stop"),
    (dict(saw_target=True, committed=True), "budget_exhausted"),
])
def test_failure_cause_rule(kw, cause):
    args = dict(success=False, stopped=False, saw_target=False, committed=False, positions=_MOVING, last_reason="explore")
    args.update(kw)
    assert failure_cause(**args) == cause


def test_runner_builds_backends_once_and_times_every_stage():
    cfg = F.fake_config()
    runner = F.make_runner(cfg)
    world = runner.world
    specs = runner.episodes()
    results = [runner.run(s) for s in specs[:3]]
    assert runner.world is world  # reused
    for r in results:
        assert r["error"] is None
        sm = r["stage_ms"]
        assert sm["steps"] == r["steps"]
        assert sm["sensing"]["n"] == r["steps"] + 1  # reset + one act per step
        for stage in ("perception", "evidence", "mapping", "planning", "scheduling"):
            assert sm[stage]["n"] == r["steps"]
        assert r["gate_calls"] == r["steps"] and 0 <= r["gate_skips"] <= r["gate_calls"]
    runner.close()
    assert world.closed


def test_runner_respects_the_step_budget_and_the_episode_count():
    cfg = F.fake_config(max_steps=4, episodes=2)
    runner = F.make_runner(cfg)
    assert [s.episode_id for s in runner.episodes()] == ["ep000", "ep001"]
    assert all(runner.run(s)["steps"] <= 4 for s in runner.episodes())


def test_an_episode_does_not_depend_on_what_the_runner_ran_before():
    runner = F.make_runner(F.fake_config())
    spec = runner.episodes()[4]
    first = runner.run(spec)
    runner.run(runner.episodes()[1])
    again = runner.run(spec)
    drop = CLOCK_FIELDS
    assert {k: v for k, v in first.items() if k not in drop} == {k: v for k, v in again.items() if k not in drop}
