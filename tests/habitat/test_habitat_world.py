"""The habitat backend's logic against the habitat-sim STAND-IN (tests/habitat/habitat_sim_standin.py):
rig, frame conversion, observation mapping, ground truth, scoring, episode selection."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from aecnav_cli.datasets.frames import habitat_to_world
from aecnav_cli.errors import AecnavError, BackendUnavailable, ConfigError, EpisodeFileError
from aecnav_cli.kinds import Action, VelocityCommand
from aecnav_plugins.sims.habitat import HabitatSettings
from aecnav_plugins.sims.habitat.world import HabitatWorld


def world_at(root, **kw) -> HabitatWorld:
    return HabitatWorld(HabitatSettings(data_root=str(root), width=64, height=48, **kw))


def by_id(world, eid):
    return next(e for e in world.episodes() if e.episode_id == eid)


def test_defaults_are_the_papers_objectnav_rig():
    s = HabitatSettings()
    assert (s.width, s.height, s.hfov_deg, s.camera_height) == (640, 480, 79.0, 0.88)
    assert (s.depth_min, s.depth_max, s.agent_radius, s.agent_height) == (0.5, 5.0, 0.18, 0.88)
    assert (s.forward_step_m, s.turn_deg, s.max_episode_steps, s.allow_sliding) == (0.25, 30.0, 500, False)
    assert s.resolved_success_distance() == 0.1 and HabitatSettings(dataset="ovon").resolved_success_distance() == 0.25
    for name, f in HabitatSettings.model_fields.items():
        assert f.description, name


@pytest.mark.parametrize("bad", [{"depth_min": 6.0}, {"hfov_deg": float("nan")}, {"agent_radius": float("inf")},
                                 {"episodes": "first ten"}, {"camera_height": 1.2}, {"gpu_device_id": -2},
                                 {"scenes": [""]}, {"split": "../etc"}, {"success_distance": 0.0}])
def test_bad_settings_are_refused(bad):
    with pytest.raises(ValueError):
        HabitatSettings(**bad)


def test_gpu_device_is_the_cpu_without_an_nvidia_device(monkeypatch):
    import os

    real = os.path.exists
    monkeypatch.setattr(os.path, "exists", lambda p: False if p == "/dev/nvidia0" else real(p))
    assert HabitatSettings().resolved_gpu_device_id() == -1
    monkeypatch.setattr(os.path, "exists", lambda p: True if p == "/dev/nvidia0" else real(p))
    assert HabitatSettings().resolved_gpu_device_id() == 0
    assert HabitatSettings(gpu_device_id=2).resolved_gpu_device_id() == 2


def test_episode_ranges_survive_yaml():
    from aecnav_cli.config import parse_override

    assert HabitatSettings(episodes=parse_override("e=0:10")[1]).episodes == "0:10"
    assert HabitatSettings(episodes=parse_override("e=5:")[1]).episodes == "5:"  # YAML: {5: None}
    assert HabitatSettings(episodes=[10, 20]).episodes == "10:20" and HabitatSettings(episodes=[None, 3]).episodes == ":3"
    with pytest.raises(ValueError, match="base-60"):
        HabitatSettings(episodes=parse_override("e=10:20")[1])  # YAML 1.1: 620
    assert HabitatSettings(episodes=parse_override("e='10:20'")[1]).episodes == "10:20"


def test_a_missing_habitat_sim_is_one_line_with_the_conda_command(metric_root, monkeypatch):
    monkeypatch.setitem(sys.modules, "habitat_sim", None)  # import habitat_sim -> ImportError
    world = world_at(metric_root)
    assert len(world.episodes()) == 4  # reading episodes needs no habitat-sim
    with pytest.raises(BackendUnavailable) as info:
        world.reset(world.episodes()[0], 0)
    msg = str(info.value)
    assert "\n" not in msg and "conda install" in msg and "habitat-sim=0.3.4" in msg and "0.2.4" in msg


def test_rig_reaches_habitat_sim_as_configured(standin, metric_root):
    world = world_at(metric_root)
    world.reset(by_id(world, "near"), 0)
    cfg = world._sim.config
    assert cfg.sim_cfg.scene_id == str(metric_root / "data/scene_datasets" / by_id(world, "near").scene_id)
    assert cfg.sim_cfg.scene_dataset_config_file.endswith("hm3d_annotated_basis.scene_dataset_config.json")
    assert cfg.sim_cfg.allow_sliding is False and cfg.sim_cfg.gpu_device_id == HabitatSettings().resolved_gpu_device_id()
    agent = cfg.agents[0]
    assert (agent.height, agent.radius) == (0.88, 0.18)
    assert {k: v.actuation.amount for k, v in agent.action_space.items()} == {"move_forward": 0.25, "turn_left": 30.0, "turn_right": 30.0}
    specs = {s.uuid: s for s in agent.sensor_specifications}
    assert set(specs) == {"rgb", "depth", "semantic"}
    assert all(s.resolution == [48, 64] and s.position == [0.0, 0.88, 0.0] and s.hfov == 79.0 for s in specs.values())
    assert standin.CALLS["Simulator"] == 1 and standin.CALLS["recompute_navmesh"] == 0
    world.reset(by_id(world, "line"), 0)  # same scene: the simulator is reused, not reconfigured
    assert standin.CALLS["Simulator"] == 1 and standin.CALLS["reconfigure"] == 0
    world.close()
    assert standin.CALLS["close"] == 1


def test_frames_episode_origin_heading_and_moves(standin, metric_root):
    standin.SCENES["TEEsavR23oF.basis.glb"].floor_y = 0.0
    world = world_at(metric_root)
    ep = by_id(world, "line")
    assert ep.start_yaw_rad == pytest.approx(math.pi / 2)  # Habitat's identity rotation faces -z = AECNav +y
    np.testing.assert_allclose(ep.start_position, habitat_to_world([2.0, 0.0, 2.0]))
    obs = world.reset(ep, 0)
    np.testing.assert_allclose(obs.pose_world_from_cam[:3, 3], [0.0, 0.0, 0.88], atol=1e-6)  # episode frame
    assert obs.yaw_rad == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(obs.pose_world_from_cam[:3, 1], [0, 0, -1], atol=1e-9)  # image y points down
    obs = world.act(Action.MOVE_FORWARD)
    np.testing.assert_allclose(obs.pose_world_from_cam[:3, 3], [0.25, 0.0, 0.88], atol=1e-6)
    obs = world.act(Action.TURN_LEFT)
    assert obs.yaw_rad == pytest.approx(math.radians(30))  # left = counter-clockwise seen from above
    obs = world.act(Action.MOVE_FORWARD)
    np.testing.assert_allclose(obs.pose_world_from_cam[:2, 3], [0.25 + 0.25 * math.cos(math.pi / 6), 0.25 * math.sin(math.pi / 6)],
                               atol=1e-6)
    # the same point in Habitat's frame: 0.25 along -z then 0.25 at 30 deg to the left (towards -x)
    h = world._agent.get_state().position
    np.testing.assert_allclose(h, [2.0 - 0.125, 0.0, 2.0 - 0.25 - 0.25 * math.cos(math.pi / 6)], atol=1e-6)
    obs = world.act(Action.TURN_RIGHT)
    assert obs.yaw_rad == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="discrete actions"):
        world.act(VelocityCommand(0.1, 0.0, 0.0, 1.0))


def test_observation_mapping_depth_rgb_and_truth(standin, metric_root):
    world = world_at(metric_root)
    obs = world.reset(by_id(world, "near"), 0)  # facing -z from (2, 0.05): the chair at z = -0.8 is ahead
    assert obs.rgb.shape == (48, 64, 3) and obs.rgb.dtype == np.uint8
    d = obs.depth_m
    assert d.shape == (48, 64) and d.dtype == np.float32
    raw = np.linspace(0.1, 8.0, 64, dtype=np.float32)
    np.testing.assert_allclose(d[0], np.clip(raw, 0.5, 5.0))  # habitat-lab clips, it does not drop near readings
    assert obs.camera.width == 64 and obs.camera.hfov_deg == pytest.approx(79.0)
    t = obs.truth
    assert t is not None and t.instance_ids.dtype == np.int32
    # pixel values are semantic ids; the dataset's goal (object_id 7 = "chair_7") is named by its category
    assert t.categories[107] == "chair" and t.categories[103] == "lamp"
    assert 107 in np.unique(t.instance_ids) and t.extra["goal_instance_ids"] == [107]
    assert t.extra["episode_from_world"].shape == (4, 4)
    no_sem = world_at(metric_root, semantic_sensor=False)
    assert no_sem.reset(by_id(no_sem, "near"), 0).truth is None


def test_success_spl_soft_spl_and_distance_as_habitat_lab(standin, metric_root):
    world = world_at(metric_root)
    world.reset(by_id(world, "near"), 0)
    world.act(Action.STOP)
    m = world.metrics()
    assert m["success"] and m["spl"] == pytest.approx(1.0) and m["distance_to_goal"] == pytest.approx(0.05, abs=1e-6)
    assert m["steps"] == 1 and m["stopped"]

    world.reset(by_id(world, "line"), 0)  # L = 2: forward, about-turn, forward, about-turn, 8 forward -> P = 2.5
    plan = [Action.MOVE_FORWARD] + [Action.TURN_LEFT] * 6 + [Action.MOVE_FORWARD] + [Action.TURN_LEFT] * 6 + [Action.MOVE_FORWARD] * 8
    for a in plan:
        world.act(a)
    assert world.metrics()["success"] is False  # there, but no STOP yet
    world.act(Action.STOP)
    m = world.metrics()
    assert m["geodesic_start_to_goal"] == pytest.approx(2.0) and m["path_length"] == pytest.approx(2.5)
    assert m["success"] and m["spl"] == pytest.approx(2.0 / 2.5) and m["soft_spl"] == pytest.approx(2.0 / 2.5)

    world.reset(by_id(world, "line"), 0)  # stop halfway: a failure, soft SPL = (1 - 1/2) * 1
    for _ in range(4):
        world.act(Action.MOVE_FORWARD)
    world.act(Action.STOP)
    m = world.metrics()
    assert not m["success"] and m["spl"] == 0.0 and m["soft_spl"] == pytest.approx(0.5) and m["distance_to_goal"] == pytest.approx(1.0)


def test_distance_is_the_geodesic_to_the_nearest_view_point(standin, metric_root):
    world = world_at(metric_root)
    world.reset(by_id(world, "wall"), 0)  # behind the wall: around its end at (0, 3), not straight (4 m)
    assert world.metrics()["distance_to_goal"] == pytest.approx(2 * math.sqrt(13))
    world.reset(by_id(world, "sofa"), 0)  # two instances; the nearer view point counts
    assert world.metrics()["distance_to_goal"] == pytest.approx(1.0)
    world.reset(by_id(world, "wall"), 0)  # facing +y (Habitat -z) at x=-2: 24 steps reach the bound -> collisions
    for _ in range(30):
        world.act(Action.MOVE_FORWARD)
    m = world.metrics()
    assert m["collisions"] == 30 - 24 and m["path_length"] == pytest.approx(6.0)


def test_the_step_limit_ends_the_episode_without_a_stop(standin, metric_root):
    world = world_at(metric_root, max_episode_steps=3)
    world.reset(by_id(world, "near"), 0)
    for _ in range(5):
        world.act(Action.TURN_LEFT)
    world.act(Action.STOP)  # after the limit: ignored
    m = world.metrics()
    assert m["steps"] == 3 and not m["stopped"] and not m["success"]


def test_selection_by_range_scene_and_category(metric_root):
    ids = lambda **kw: [e.episode_id for e in world_at(metric_root, **kw).episodes()]  # noqa: E731
    assert ids() == ["near", "line", "wall", "sofa"]
    assert ids(episodes="1:3") == ["line", "wall"] and ids(episodes="-1:") == ["sofa"]
    assert ids(goal_categories=["Toilet", "sofa"]) == ["wall", "sofa"]
    assert ids(scenes=["TEEsavR23oF"], goal_categories=["bed"], episodes=":5") == ["line"]
    assert ids(scenes=["00800-TEEsavR23oF"]) == ids()
    for kw, words in (({"scenes": ["nowhere"]}, "sim.scenes"), ({"goal_categories": ["unicorn"]}, "sim.goal_categories"),
                      ({"episodes": "10:20"}, "leaves no episode")):
        with pytest.raises(ConfigError, match=words):
            world_at(metric_root, **kw).episodes()


def test_missing_scene_file_and_dataset_config_are_one_line(standin, metric_root):
    world = world_at(metric_root, scenes_dir=str(metric_root / "elsewhere"))
    with pytest.raises(EpisodeFileError, match="scene file .* does not exist"):
        world.reset(world.episodes()[0], 0)
    (metric_root / "data/scene_datasets/hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json").unlink()
    world = world_at(metric_root)
    with pytest.raises(AecnavError, match="scene_dataset_config .* does not exist"):
        world.reset(world.episodes()[0], 0)


def test_recompute_navmesh_calls_habitat_sim(standin, metric_root):
    world = world_at(metric_root, recompute_navmesh=True)
    world.reset(world.episodes()[0], 0)
    assert standin.CALLS["recompute_navmesh"] == 1


def test_target_categories_for_aecnav_run_target(tmp_path):
    from tests.datasets import official

    assert HabitatSettings().target_categories() == ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")
    assert len(HabitatSettings(dataset="mp3d").target_categories()) == 21
    assert HabitatSettings(dataset="ovon", data_root=str(tmp_path)).target_categories() == ()  # no file yet
    official.write_ovon(tmp_path, split="val_unseen_hard")
    assert HabitatSettings(dataset="ovon", data_root=str(tmp_path)).target_categories() == ("armchair", "espresso machine")
    assert HabitatSettings(goal_categories=["bed"]).goal_categories == ("bed",)


def test_ovon_children_count_as_goals_with_its_success_distance(standin, tmp_path):
    from tests.datasets import official
    from tests.habitat.conftest import scene_files

    shell = official.write_ovon(tmp_path, split="val_unseen_hard")
    standin.SCENES["TEEsavR23oF.basis.glb"] = standin.StandinScene(objects=[
        standin.StandinObject("armchair_12", 112, "armchair", (3.0, 0.6, 1.0)),
        standin.StandinObject("rocking chair_31", 131, "rocking chair", (-1.0, 0.6, 2.0))])
    world = HabitatWorld(HabitatSettings(dataset="ovon", data_root=str(tmp_path), width=64, height=48))
    assert world.episodes_path() == shell  # the paper's val_unseen found as val_unseen_hard
    ep = world.episodes()[0]
    scene_files(tmp_path, [ep.scene_id])
    (tmp_path / "data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json").write_text("{}")
    obs = world.reset(ep, 0)
    assert [g.object_id for g in world.goals(ep)] == ["armchair_12", "rocking chair_31"]
    assert obs.truth.categories[112] == "armchair" and obs.truth.categories[131] == "armchair"  # the child names the goal
    assert obs.truth.extra["goal_instance_ids"] == [112, 131]
    # nearest view point: the armchair's (3, 1.5) in a straight line; the child's lies behind the wall
    assert world.metrics()["distance_to_goal"] == pytest.approx(math.hypot(3 - 1, 1.5 + 2))
    state = standin.AgentState()
    state.position = np.array([-1.0, 0.0, 2.7], np.float32)  # 0.2 m from the child's first view point
    world._agent.set_state(state)
    world.act(Action.STOP)
    m = world.metrics()
    assert m["distance_to_goal"] == pytest.approx(0.2, abs=1e-6) and m["success"]  # 0.2 < OVON's 0.25 (ObjectNav: 0.1)
