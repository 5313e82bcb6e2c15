"""Controller: initial spin, turning toward and advancing to a goal, blocked goals, stuck recovery."""

from __future__ import annotations

import numpy as np

from aecnav_cli.kinds import Action
from aecnav_cli.nav.control import Controller
from aecnav_cli.nav.params import ControlConfig, MapConfig

from .grids import hand_maps, step

N = 120


def open_room() -> tuple[np.ndarray, np.ndarray]:
    """A walled, fully explored 5 m x 5 m room (cells 10..110) around the grid centre."""
    explored = np.zeros((N, N), bool)
    explored[10:111, 10:111] = True
    obstacles = np.zeros((N, N), bool)
    obstacles[10, 10:111] = obstacles[110, 10:111] = obstacles[10:111, 10] = obstacles[10:111, 110] = True
    return explored, obstacles


def controller(**kw) -> Controller:
    return Controller(ControlConfig(**kw), MapConfig(size_cells=N))


def test_initial_spin_is_twelve_left_turns():
    maps = hand_maps(*open_room())
    c = controller()
    xy = np.zeros(2)
    actions = []
    while c.spinning():
        actions.append(c.toward(np.array([1.0, 0.0]), maps, xy, 0.0))
    assert actions == [Action.TURN_LEFT] * 12
    assert c.toward(np.array([1.0, 0.0]), maps, xy, 0.0) == Action.MOVE_FORWARD


def test_controller_turns_toward_and_advances_to_a_goal():
    maps = hand_maps(*open_room())
    c = controller(initial_spin=False)
    xy, yaw = np.array([-1.0, -1.0]), 0.0
    goal = np.array([-1.0, 1.5])  # to the left: +90 deg
    first = c.toward(goal, maps, xy, yaw)
    assert first == Action.TURN_LEFT and not c.blocked and c.path_cells is not None
    seen = []
    for _ in range(30):
        a = c.toward(goal, maps, xy, yaw)
        seen.append(a)
        assert a != Action.STOP
        xy, yaw = step(xy, yaw, a)
        if np.hypot(*(xy - goal)) < 0.2:
            break
    assert np.hypot(*(xy - goal)) < 0.2
    assert seen.count(Action.MOVE_FORWARD) >= 9  # 2.5 m at 0.25 m a step


def test_goal_on_an_obstacle_plans_to_the_nearest_navigable_cell():
    explored, obstacles = open_room()
    obstacles[60:64, 80:84] = True  # an object
    maps = hand_maps(explored, obstacles)
    c = controller(initial_spin=False)
    goal = maps.cell_to_world(np.array([62, 82]))
    c.toward(goal, maps, np.zeros(2), 0.0)
    assert not c.blocked
    end = c.path_cells[-1]
    assert maps.navigable[end[0], end[1]]
    assert np.hypot(*(maps.cell_to_world(end) - goal)) < 0.4


def test_enclosed_goal_is_reported_blocked():
    explored, obstacles = open_room()
    obstacles[35, 60:106] = obstacles[105, 60:106] = obstacles[35:106, 60] = obstacles[35:106, 105] = True  # a closed box
    maps = hand_maps(explored, obstacles)
    c = controller(initial_spin=False)
    goal = maps.cell_to_world(np.array([70, 85]))  # 1.45 m from the nearest reachable cell
    a = c.toward(goal, maps, maps.cell_to_world(np.array([25, 25])), 0.0)
    assert c.blocked and a != Action.STOP
    c.toward(maps.cell_to_world(np.array([25, 50])), maps, maps.cell_to_world(np.array([25, 25])), 0.0)
    assert not c.blocked  # a reachable goal clears it


def test_stuck_recovery_blocks_the_cells_ahead_and_turns_away():
    maps = hand_maps(*open_room())
    c = controller(initial_spin=False, stuck_steps=6)
    xy, yaw = np.array([-1.0, 0.0]), 0.0
    goal = np.array([1.5, 0.0])
    actions = [c.toward(goal, maps, xy, yaw) for _ in range(8)]  # an invisible wall: nothing moves
    assert actions[0] == Action.MOVE_FORWARD
    ahead = maps.world_to_cell(xy + np.array([0.25, 0.0]))
    assert c.overlay[ahead[0], ahead[1]]  # the bump marked the cells ahead
    assert actions[1] in (Action.TURN_LEFT, Action.TURN_RIGHT)  # it no longer drives straight into it
    # the re-plan goes around the blocked cells instead of straight ahead
    assert not c.overlay[c.path_cells[:, 0], c.path_cells[:, 1]].any()


def test_no_progress_over_the_window_triggers_the_recovery_sequence():
    maps = hand_maps(*open_room())
    c = controller(initial_spin=False, stuck_steps=4, stuck_progress=0.1)
    goal = np.array([1.5, 0.0])
    xy, yaw = np.array([-1.0, 0.0]), 0.0
    actions = []
    for k in range(10):  # jitter by 1 cm a step: past the bump test, no real progress
        actions.append(c.toward(goal, maps, xy + 0.03 * (k % 2) * np.array([1.0, 0.0]), yaw))
    assert c.stuck_count >= 1
    ahead = maps.world_to_cell(xy + np.array([0.23, 0.0]))
    assert c.overlay[ahead[0], ahead[1]] and not c.overlay[tuple(maps.world_to_cell(xy))]
    first = actions.index(Action.TURN_RIGHT)
    assert actions[first : first + 3] == [Action.TURN_RIGHT] * 3


def test_collision_memory_that_walls_the_agent_in_is_forgotten():
    maps = hand_maps(*open_room())
    c = controller(initial_spin=False)
    xy = np.zeros(2)
    rc = maps.world_to_cell(xy)
    ring = np.zeros_like(c.overlay)
    ring[rc[0] - 8 : rc[0] + 9, rc[1] - 8 : rc[1] + 9] = True
    ring[rc[0] - 5 : rc[0] + 6, rc[1] - 5 : rc[1] + 6] = False
    c.overlay[:] = ring
    a = c.toward(np.array([1.5, 0.0]), maps, xy, 0.0)
    assert not c.blocked and a == Action.MOVE_FORWARD and not c.overlay.any()


def test_explorer_ignores_a_blocking_overlay_rather_than_giving_up():
    from aecnav_cli.nav.explore import Explorer
    from aecnav_cli.nav.params import ExploreConfig

    explored = np.zeros((N, N), bool)
    explored[40:81, 40:81] = True  # open to unknown all around
    maps = hand_maps(explored, np.zeros((N, N), bool))
    ex = Explorer(ExploreConfig(), MapConfig(size_cells=N))
    walls = np.zeros((N, N), bool)
    walls[52:69, 52:69] = True
    walls[55:66, 55:66] = False
    assert ex.best_frontier(maps, maps.cell_to_world(np.array([60, 60])), 0.0, blocked=walls) is not None


def test_after_a_collision_the_next_forward_move_tries_another_heading():
    maps = hand_maps(*open_room())
    c = controller(initial_spin=False)
    c._paint = lambda rc: None  # no overlay: the plan keeps pointing straight into the obstacle
    xy, yaw, goal = np.array([-1.0, 0.0]), 0.0, np.array([1.5, 0.0])
    assert c.toward(goal, maps, xy, yaw) == Action.MOVE_FORWARD
    turn = c.toward(goal, maps, xy, yaw)  # it did not move: a collision straight ahead
    assert turn in (Action.TURN_LEFT, Action.TURN_RIGHT)
    xy, yaw = step(xy, yaw, turn)
    assert c.toward(goal, maps, xy, yaw) == Action.MOVE_FORWARD  # along the new heading (+-30 deg)
    xy2, _ = step(xy, yaw, Action.MOVE_FORWARD)
    assert c.toward(goal, maps, xy2, yaw) != Action.STOP and c._bump_yaws == []  # moved: forgotten
