"""The habitat backend inside the real runner and agent: on the habitat-sim STAND-IN, and on the real habitat-sim
(installed in CI from ../shared/wheels) with an exported embedded house; real HM3D only with AECNAV_HABITAT_DATA."""

from __future__ import annotations

import os

import pytest

from aecnav_cli.config import build_config
from tests.habitat.conftest import SID, needs_habitat


def test_one_episode_through_the_runner_with_the_oracle_perception(standin, metric_root):
    from aecnav_cli.episode.runner import EpisodeRunner

    cfg = build_config({
        "sim": {"type": "habitat", "data_root": str(metric_root), "width": 64, "height": 48, "goal_categories": ["chair"]},
        "encoder": {"type": "oracle"}, "detector": {"type": "oracle"},
        "nav": {"control": {"max_steps": 25}}, "run": {"workers": 1},
    })
    with EpisodeRunner(cfg) as runner:
        (spec,) = runner.episodes()
        result = runner.run(spec)
    assert result["error"] is None, result.get("traceback")
    assert 0 < result["steps"] <= 25 and result["stage_ms"]["sensing"]["n"] == result["steps"] + 1
    assert result["saw_target"]  # the semantic sensor's goal pixels reached the runner's ground-truth check
    assert result["distance_to_goal"] is not None and result["path_length"] is not None




@needs_habitat
def test_the_real_habitat_sim_has_every_call_the_backend_makes():
    import habitat_sim
    import habitat_sim.utils.common as common

    for name in ("SimulatorConfiguration", "CameraSensorSpec", "SensorType", "SensorSubType", "Configuration", "Simulator",
                 "AgentState", "MultiGoalShortestPath"):
        assert hasattr(habitat_sim, name), name
    assert hasattr(habitat_sim.agent, "AgentConfiguration") and hasattr(habitat_sim.agent, "ActionSpec")
    assert hasattr(habitat_sim.nav, "NavMeshSettings")
    q = common.quat_from_coeffs([0.0, 0.5, 0.0, 0.8660254])
    assert list(common.quat_to_coeffs(q)) == pytest.approx([0.0, 0.5, 0.0, 0.8660254])


@needs_habitat
@pytest.mark.skipif(not os.environ.get("AECNAV_HABITAT_DATA"), reason="set AECNAV_HABITAT_DATA to a folder holding data/ "
                    "(HM3D-v2 val episodes and scenes) to run a real episode")
def test_a_real_hm3d_episode_resets_and_scores():
    from aecnav_cli.kinds import Action
    from aecnav_plugins.sims.habitat import HabitatSettings
    from aecnav_plugins.sims.habitat.world import HabitatWorld

    world = HabitatWorld(HabitatSettings(data_root=os.environ["AECNAV_HABITAT_DATA"], episodes="0:1", width=160, height=120,
                                         gpu_device_id=int(os.environ.get("AECNAV_HABITAT_GPU", "0"))))
    try:
        ep = world.episodes()[0]
        obs = world.reset(ep, 0)
        assert obs.depth_m.shape == (120, 160) and obs.truth is not None
        start = world.metrics()["distance_to_goal"]
        assert 0 < start < 100  # the episode file's own geodesic_distance is close to this
        assert abs(start - float(ep.info.get("geodesic_distance", start))) < 1.0
        world.act(Action.STOP)
        assert world.metrics()["stopped"]
    finally:
        world.close()


def test_the_standin_is_named_as_such():
    from tests.habitat import habitat_sim_standin

    assert "STAND-IN" in habitat_sim_standin.__doc__ and habitat_sim_standin.__version__.startswith("standin")
    assert SID.endswith(".basis.glb")


@needs_habitat
def test_aecnav_run_on_the_real_habitat_sim_on_an_exported_house(exported, tmp_path):
    """The issue's end-to-end check: `aecnav run` with sim.type=habitat on the exported episodes (oracle perception)."""
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from aecnav_cli.commands.cli import app

    config = Path(__file__).resolve().parents[2] / "configs" / "default.yaml"
    out = tmp_path / "run"
    res = CliRunner().invoke(app, ["run", "-c", str(config), "-n", "5", "-w", "1", "-o", str(out), "--set", "sim.type=habitat",
                                   "--set", "sim.dataset=aecnav_procedural", "--set", f"sim.data_root={exported.out}",
                                   "--set", "sim.width=80", "--set", "sim.height=60", "--set", "nav.control.max_steps=150"])
    assert res.exit_code == 0, res.output[-3000:]
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(recs) == 5 and all(r["error"] is None for r in recs)
    assert any(r["success"] for r in recs), [(r["episode_id"], r["failure_cause"]) for r in recs]
    assert sum(r["collisions"] for r in recs) > 0  # paths touch walls, and habitat-sim's step() says so
    assert all(0 < r["steps"] <= 150 for r in recs)
