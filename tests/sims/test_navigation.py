"""Collisions, geodesic distances on known layouts, actions and the velocity command."""

import math

import numpy as np
import pytest

from aecnav_cli.kinds import Action, VelocityCommand
from aecnav_plugins.sims.procedural.navgrid import NavGrid
from aecnav_plugins.sims.procedural.placement import WALL_HALF_M
from tests.sims.layouts import empty_room, two_rooms


def test_navigable_keeps_the_agent_radius_from_walls():
    nav = NavGrid(empty_room(4, 4), 0.05, 0.18)
    xy = nav.to_xy(np.argwhere(nav.navigable))
    inner = WALL_HALF_M
    assert xy[:, 0].min() >= inner + 0.18 - 0.05 and xy[:, 0].max() <= 4 - inner - 0.18 + 0.05
    assert nav.is_navigable(np.array([2.0, 2.0])) and not nav.is_navigable(np.array([0.1, 2.0]))


def test_geodesic_in_an_open_room_is_the_straight_distance():
    nav = NavGrid(empty_room(4, 4), 0.05, 0.18)
    field = nav.distance_field(nav.to_cell(np.array([[1.0, 2.0]])))
    assert abs(nav.lookup(field, np.array([3.0, 2.0])) - 2.0) < 0.03
    # diagonal: exact on the 45-degree line; any direction within 3 %
    assert abs(nav.lookup(field, np.array([2.5, 3.5])) - math.hypot(1.5, 1.5)) < 0.05
    assert abs(nav.lookup(field, np.array([3.2, 3.0])) / math.hypot(2.2, 1.0) - 1) < 0.03


def test_geodesic_goes_through_the_door_and_is_inf_without_one():
    a, b = np.array([1.5, 0.5]), np.array([4.5, 0.5])
    nav = NavGrid(two_rooms(door=True), 0.05, 0.18)
    d = nav.lookup(nav.distance_field(nav.to_cell(a[None])), b)
    # lower bound: via the lower door jamb (3, 1.0) pushed out by the agent radius, as straight segments
    jamb = np.array([3.0, 1.0 + 0.18])
    lower = np.linalg.norm(jamb - a) + np.linalg.norm(b - jamb)
    assert lower - 0.05 <= d <= lower * 1.03 + 0.1  # 16-connected grids overestimate by under 3 %
    closed = NavGrid(two_rooms(door=False), 0.05, 0.18)
    assert not closed.is_navigable(b) or math.isinf(closed.lookup(closed.distance_field(closed.to_cell(a[None])), b))


def test_move_forward_stops_at_walls_and_counts_collisions(small_world):
    ep = small_world.episodes()[0]
    small_world.reset(ep, 0)
    x, y, yaw = small_world.agent_pose_house()
    for _ in range(200):
        small_world.act(Action.MOVE_FORWARD)
    m = small_world.metrics()
    assert m["collisions"] > 0
    x1, y1, _ = small_world.agent_pose_house()
    scene = small_world.scene(ep.scene_id)
    assert scene.nav.is_navigable(np.array([x1, y1]))
    # the agent is blocked, not beyond: the next step would leave the navigable space
    ahead = np.array([x1 + 0.25 * math.cos(yaw), y1 + 0.25 * math.sin(yaw)])
    assert not scene.nav.segment_free(np.array([x1, y1]), ahead)
    assert abs(m["path_length"] - 0.25 * (200 - m["collisions"])) < 1e-6
    assert m["steps"] == 200


def test_turns_change_the_observed_heading_by_thirty_degrees(small_world):
    ep = small_world.episodes()[0]
    obs0 = small_world.reset(ep, 0)
    assert abs(obs0.yaw_rad) < 1e-9 and np.allclose(obs0.position_xy, 0.0)  # the episode frame starts at the agent
    obs1 = small_world.act(Action.TURN_LEFT)
    assert abs(obs1.yaw_rad - math.radians(30)) < 1e-9
    obs2 = small_world.act(Action.TURN_RIGHT)
    obs3 = small_world.act(Action.TURN_RIGHT)
    assert abs(obs2.yaw_rad) < 1e-9 and abs(obs3.yaw_rad + math.radians(30)) < 1e-9
    assert obs3.pose_world_from_cam[2, 3] == pytest.approx(0.88)


def test_forward_moves_along_the_optical_axis_in_the_episode_frame(small_world):
    ep = small_world.episodes()[1]
    obs = small_world.reset(ep, 0)
    scene = small_world.scene(ep.scene_id)
    for _ in range(12):  # turn until the step ahead is free
        x, y, yaw = small_world.agent_pose_house()
        if scene.nav.segment_free(np.array([x, y]), np.array([x + 0.25 * math.cos(yaw), y + 0.25 * math.sin(yaw)])):
            break
        obs = small_world.act(Action.TURN_LEFT)
    before = obs.position_xy
    fwd = obs.pose_world_from_cam[:2, 2]
    after = small_world.act(Action.MOVE_FORWARD).position_xy
    np.testing.assert_allclose(after - before, 0.25 * fwd, atol=1e-9)


def test_velocity_command_integrates_and_collides(small_world):
    ep = small_world.episodes()[0]
    small_world.reset(ep, 0)
    scene = small_world.scene(ep.scene_id)
    x, y, yaw = small_world.agent_pose_house()
    obs = small_world.act(VelocityCommand(0.0, 0.0, math.pi / 2, 1.0))  # turn in place
    assert abs(math.remainder(obs.yaw_rad - math.pi / 2, 2 * math.pi)) < 1e-6
    small_world.set_agent_pose(x, y, yaw)
    blocked = 0
    for _ in range(40):
        before = small_world.agent_pose_house()
        small_world.act(VelocityCommand(0.5, 0.0, 0.0, 0.5))
        after = small_world.agent_pose_house()
        moved = math.hypot(after[0] - before[0], after[1] - before[1])
        assert moved <= 0.25 + 1e-6
        assert scene.nav.is_navigable(np.array(after[:2]))
        blocked += moved < 0.25 - 1e-6
    assert blocked > 0 and small_world.metrics()["collisions"] > 0
