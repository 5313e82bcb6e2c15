"""A default-set episode whose coffee machine stands on a counter: the nearest reachable cell lies
beyond the paper's 0.5 m stop distance, so the episode ends in STOP only with ``reach_stop_m``."""

from pathlib import Path

import pytest

from aecnav_cli.config import load_config

ROOT = Path(__file__).resolve().parents[2]
EPISODE = "007_005"  # coffee_machine; at 160x120 the agent arrives at the counter at step 98
BUDGET = 110  # (without the rule the agent turns there and gets within 0.5 m only at step 123)


@pytest.mark.parametrize("reach_stop_m", [0.9, pytest.param(0.0, marks=pytest.mark.slow)])  # (the control: slow job)
def test_the_goal_on_a_counter_ends_in_stop_with_the_rule_and_not_without(reach_stop_m):
    from aecnav_cli.episode.runner import EpisodeRunner

    cfg = load_config(ROOT / "configs" / "default.yaml", ["sim.width=160", "sim.height=120",
                                                         f"nav.control.max_steps={BUDGET}",
                                                         f"nav.evidence.reach_stop_m={reach_stop_m}"])
    with EpisodeRunner(cfg) as runner:
        spec = next(s for s in runner.episodes() if s.episode_id == EPISODE)
        result = runner.run(spec)
    assert result["error"] is None, result["error"]
    assert result["distance_to_goal"] < 0.1  # it stands at a view point of the goal either way
    if reach_stop_m:
        assert result["success"] and result["stopped"] and result["steps"] < BUDGET
        assert "nearest reachable" in result["last_reason"]
    else:
        assert not result["stopped"] and result["steps"] == BUDGET
        assert result["last_reason"].startswith("approach cluster")
