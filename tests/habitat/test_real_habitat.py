"""The habitat backend on the REAL habitat-sim (the wheel CI installs), on an embedded house exported in
Habitat's format: the export reads back (ours, habitat-lab's field rules, habitat-sim's loaders), the
two worlds see the same geometry, and collisions, depth clipping and view-point scoring are habitat-lab's."""

from __future__ import annotations

import gzip
import json
import math

import numpy as np
import pytest

from aecnav_cli.datasets.frames import world_to_habitat
from aecnav_cli.kinds import Action
from tests.habitat.conftest import REAL_H, REAL_W, needs_habitat

pytestmark = needs_habitat

# habitat-lab v0.3.3 builds these with ``Cls(**record)`` (object_nav_dataset.py from_json / __deserialize_goal):
# a key outside them is a TypeError there. Fields of core/dataset.py Episode, tasks/nav/nav.py NavigationEpisode,
# object_nav_task.py ObjectGoalNavEpisode / ObjectGoal / ObjectViewLocation, core/simulator.py AgentState.
EPISODE_FIELDS = {"episode_id", "scene_id", "scene_dataset_config", "additional_obj_config_paths", "start_position",
                  "start_rotation", "info", "goals", "start_room", "shortest_paths", "object_category"}
GOAL_FIELDS = {"position", "radius", "object_id", "object_name", "object_name_id", "object_category", "room_id", "room_name",
               "view_points"}
VIEW_FIELDS, STATE_FIELDS = {"agent_state", "iou"}, {"position", "rotation"}


def _load(path):
    with gzip.open(path, "rt") as f:
        return json.load(f)


def test_the_export_is_what_habitat_lab_reads(exported):
    shell = _load(exported.episodes_file)
    assert shell["episodes"] == []  # a shell, shards in content/ (habitat-lab's layout)
    assert set(shell["category_to_task_category_id"]) == set(shell["category_to_scene_annotation_category_id"])
    (shard,) = sorted((exported.episodes_file.parent / "content").glob("*.json.gz"))
    data = _load(shard)
    assert len(data["episodes"]) == 5
    for ep in data["episodes"]:
        assert set(ep) <= EPISODE_FIELDS, set(ep) - EPISODE_FIELDS
        key = f"{ep['scene_id'].rsplit('/', 1)[-1]}_{ep['object_category']}"  # ObjectGoalNavEpisode.goals_key
        goals = data["goals_by_category"][key]
        assert goals and ep["goals"] == []
        assert (exported.out / ep["scene_dataset_config"]).is_file()
        assert ep["info"]["geodesic_distance"] > 0  # the navmesh's, the grid's kept beside it
        assert abs(ep["info"]["geodesic_distance"] - ep["info"]["aecnav_grid_geodesic_distance"]) < 0.1 * ep["info"]["geodesic_distance"]
        for g in goals:
            assert set(g) <= GOAL_FIELDS and g["view_points"]
            for v in g["view_points"]:
                assert set(v) <= VIEW_FIELDS and set(v["agent_state"]) <= STATE_FIELDS and len(v["agent_state"]["rotation"]) == 4


def test_aecnav_datasets_inspect_passes_on_it(exported):
    from typer.testing import CliRunner

    from aecnav_cli.commands.cli import app

    res = CliRunner().invoke(app, ["datasets", "inspect", str(exported.episodes_file.parent.parent), "--json"])
    assert res.exit_code == 0, res.output
    (split,) = json.loads(res.output)["splits"]
    assert split["episodes"] == 5 and split["missing_scenes"] == [] and split["shards"] == 1


def test_export_refuses_a_used_folder_and_leaves_it_alone(exported, tmp_path):
    from aecnav_cli.errors import AecnavError
    from aecnav_plugins.sims.procedural.habitat_export import export_habitat

    (tmp_path / "mine.txt").write_text("keep")
    with pytest.raises(AecnavError, match="not an empty folder"):
        export_habitat(exported.settings, tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


def _embedded_at(exported, episode, x, y, yaw, **changes):
    from aecnav_plugins.sims.procedural.world import ProceduralWorld

    # the ray caster: habitat-sim's frames in this process go wrong once the rasteriser's EGL context has been
    # current in it (a limit of running both in one process; the two renderers agree: tests/sims/test_renderers_agree.py)
    world = ProceduralWorld(exported.settings.model_copy(update={"renderer": "raycast", **changes}))
    spec = next(e for e in world.episodes() if e.episode_id == episode.episode_id)
    world.reset(spec, 0)
    return world, world.set_agent_pose(x, y, yaw)


def test_both_worlds_see_the_same_house(real_world, exported):
    ep = real_world.episodes()[0]
    obs = real_world.reset(ep, 0)
    assert real_world._sim.semantic_scene is not None
    emb_world, emb = _embedded_at(exported, ep, ep.start_position[0], ep.start_position[1], ep.start_yaw_rad)
    try:
        a, b = obs.depth_m, emb.depth_m
        both = (a > 0.5) & (a < 5.0) & (b > 0.5) & (b < 5.0)
        assert both.mean() > 0.3
        assert np.mean(np.abs(a - b)[both] < 0.02) > 0.95  # the same triangles, two rasterisers
        ids_h, ids_e = obs.truth.instance_ids, emb.truth.instance_ids
        assert np.mean(ids_h == ids_e) > 0.95  # semantic ids are the embedded instance ids
        shown = [i for i in np.unique(ids_e) if i > 0]
        assert shown and all(obs.truth.categories[i] == emb.truth.categories[i] for i in shown)
        assert set(obs.truth.extra["goal_instance_ids"]) == {g.object_id for g in real_world.goals(ep)}
    finally:
        emb_world.close()


def _near_a_wall(exported, episode):
    """(x, y, yaw) house frame: a navigable spot facing a wall less than 0.45 m away (found in the embedded world)."""
    from scipy import ndimage

    # depth_min lowered: a wall nearer than 0.5 m reads its distance instead of 0, which a view into the
    # distance (past depth_max, also 0) would be mistaken for
    world, _ = _embedded_at(exported, episode, episode.start_position[0], episode.start_position[1], 0.0, depth_min=0.05)
    try:
        nav = world.scene(world._ep["spec"].scene_id).nav
        clearance = ndimage.distance_transform_edt(nav.free) * nav.cell_m
        cells = np.argwhere(nav.navigable & (clearance < 0.3))
        for rc in cells[:: max(1, len(cells) // 60)]:
            x, y = nav.to_xy(rc)
            for yaw in (0.0, math.pi / 2, math.pi, -math.pi / 2):
                obs = world.set_agent_pose(x, y, yaw)
                c = (REAL_H // 2, REAL_W // 2)
                if obs.truth.instance_ids[c] == 0 and 0 < obs.depth_m[c] < 0.45:
                    return float(x), float(y), yaw
    finally:
        world.close()
    raise AssertionError("no spot near a wall")


def test_collisions_come_from_what_step_returns_and_near_walls_are_clipped_not_dropped(real_world, exported):
    from aecnav_cli.datasets.frames import habitat_quat_from_yaw

    ep = real_world.episodes()[1]
    x, y, yaw = _near_a_wall(exported, ep)
    real_world.reset(ep, 0)
    state = real_world._hsim.AgentState()
    state.position = np.asarray(real_world._sim.pathfinder.snap_point(np.asarray(world_to_habitat([x, y, 0.0]), np.float32)))
    state.rotation = real_world._common.quat_from_coeffs(habitat_quat_from_yaw(yaw))
    real_world._agent.set_state(state)
    obs = real_world.act(Action.MOVE_FORWARD)
    m = real_world.metrics()
    assert m["collisions"] == 1  # a wall ahead, within a step: habitat-sim's step() says so in its observations
    # the wall ahead is nearer than depth_min: habitat-lab clips it to 0.5 m, it does not become "invalid"
    raw = real_world._sim.get_sensor_observations()["depth"]
    centre = (slice(REAL_H // 2 - 2, REAL_H // 2 + 2), slice(REAL_W // 2 - 2, REAL_W // 2 + 2))
    assert float(np.max(raw[centre])) < 0.5
    assert np.all(obs.depth_m[centre] == pytest.approx(0.5)) and obs.depth_m.min() >= 0.5
    real_world.act(Action.MOVE_FORWARD)
    real_world.act(Action.TURN_LEFT)
    assert real_world.metrics()["collisions"] == 2  # still facing it; a turn never collides


def test_success_is_scored_on_view_points_only(real_world, exported):
    from aecnav_cli.datasets import read_objectnav

    ep = real_world.episodes()[2]
    goals = real_world.goals(ep)
    vp = goals[0].view_points[0]
    real_world.reset(ep, 0)
    state = real_world._hsim.AgentState()
    state.position = np.asarray(world_to_habitat(vp), np.float32)
    real_world._agent.set_state(state)
    real_world.act(Action.STOP)
    m = real_world.metrics()
    assert m["success"] and m["distance_to_goal"] < 0.1
    # the same set with every view point removed: nothing is left to reach (habitat-lab: inf), even at the centre
    saved = {id(g): g.view_points for g in goals}
    try:
        for g in goals:
            g.view_points = np.zeros((0, 3))
        real_world.reset(ep, 0)
        assert math.isinf(real_world.metrics()["distance_to_goal"])
        state.position = np.asarray(world_to_habitat(goals[0].position * [1, 1, 0]), np.float32)
        real_world._agent.set_state(state)
        real_world.act(Action.STOP)
        assert not real_world.metrics()["success"]
    finally:
        for g in goals:
            g.view_points = saved[id(g)]
    assert len(read_objectnav(exported.episodes_file).goals_for(ep)[0].view_points) > 0


def test_the_standin_moves_as_the_real_habitat_sim(real_world, monkeypatch):
    """The calls the stand-in fakes (agent state, quaternion coefficients, move / turn amounts and directions,
    the ``collided`` flag of step()) against the real habitat-sim, on a free stretch of the exported house."""
    from tests.habitat import habitat_sim_standin as standin
    from aecnav_plugins.sims.habitat import rig

    common = real_world._common
    plan = ["turn_left", "move_forward", "turn_right", "turn_right", "move_forward", "turn_left"]
    for ep in real_world.episodes():  # the first start with a free stretch for the plan
        real_world.reset(ep, 0)
        start = real_world._agent.get_state()
        real = []
        for a in plan:
            out = real_world._sim.step(a)
            s = real_world._agent.get_state()
            real.append((bool(out["collided"]), np.asarray(s.position, float), np.asarray(common.quat_to_coeffs(s.rotation))))
        if not any(c for c, _, _ in real):
            break
    else:
        pytest.fail("no episode start has a free stretch for the plan")
    sim = standin.Simulator(rig.configuration(standin, real_world.settings, "x.glb"))
    agent = sim.initialize_agent(0)
    st = standin.AgentState()
    origin = np.array([3.0, 0.0, 4.5], np.float32)  # open floor of the stand-in's toy scene: compare displacements
    st.position = origin
    st.rotation = standin.quat_from_coeffs(common.quat_to_coeffs(start.rotation))
    agent.set_state(st)
    for a, (collided, pos, quat) in zip(plan, real):
        out = sim.step(a)
        s = agent.get_state()
        assert out["collided"] is collided
        np.testing.assert_allclose((s.position - origin)[[0, 2]], (pos - np.asarray(start.position))[[0, 2]], atol=1e-4)
        q = standin.quat_to_coeffs(s.rotation)
        assert min(np.abs(q - quat).max(), np.abs(q + quat).max()) < 1e-4  # q and -q are one rotation
