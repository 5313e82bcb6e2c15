"""The habitat backend inside the real runner and agent (on the habitat-sim STAND-IN), and against the
real habitat-sim where it is installed (skipped here, with the reason)."""

from __future__ import annotations

import importlib.util
import os

import pytest

from aecnav_cli.config import build_config
from tests.habitat.conftest import SID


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


HAVE_HABITAT = importlib.util.find_spec("habitat_sim") is not None
needs_habitat = pytest.mark.skipif(not HAVE_HABITAT, reason="habitat-sim is not importable here (it ships through conda; "
                                   "docs/benchmarks.md); the backend's logic is tested on the stand-in")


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
