"""The end of an approach: facing the committed cluster before STOP (``look_at_target``) and stopping
at the reachable cell nearest a cluster that stands out of reach (``reach_stop_m``)."""

import math

import numpy as np
import pytest

from aecnav_cli.kinds import Action
from aecnav_cli.nav.agent import Agent
from aecnav_cli.nav.confusers import ConfuserEntry, ConfuserTable
from aecnav_cli.nav.params import ControlConfig, MapConfig, NavConfig

from .world import BoxWorld, FakeDetector, FakeEncoder

CHAIR = ((1.8, 1.2, 0.0), (2.2, 1.6, 0.9))
TABLE = ConfuserTable({"chair": ConfuserEntry(("bench", "stool", "sofa"))})
# a printer on a counter: the counter keeps the agent 0.6 m or more from the printer's nearest point
COUNTER = ((1.4, 0.8, 0.0), (2.6, 2.0, 0.9))
PRINTER = ((1.9, 1.2, 0.9), (2.3, 1.6, 1.25))


def _nav(**evidence) -> NavConfig:
    base = NavConfig(map=MapConfig(size_cells=200), control=ControlConfig(initial_spin=False))
    return base.model_copy(update={"evidence": base.evidence.model_copy(update=evidence)})


def _committed_beside_the_chair(nav: NavConfig):
    """An agent that committed to the chair from 2 m away, then set down 0.45 m from it facing away (-y)."""
    world = BoxWorld({"chair": CHAIR}, start_xy=(0.0, 1.4), start_yaw=0.0)
    agent = Agent(nav, FakeEncoder(world, {}), FakeDetector(world, {"chair": (0.8, 0.2)}), TABLE)
    agent.reset("chair", seed=0)
    obs = world.observe()
    for _ in range(2):  # two views of the chair: l = 2 x 1.127, committed and confident twice
        agent.evidence.update(agent.detector.detect(obs, None), obs, True)
    assert agent.evidence.committed() is not None
    world.xy, world.yaw = np.array([1.35, 1.4]), -math.pi / 2  # the chair is 90 deg to the left, out of view
    return world, agent


def _steps(world, agent, n):
    actions, obs = [], world.observe()
    for _ in range(n):
        actions.append(agent.step(obs))
        obs = world.act(actions[-1])
        if actions[-1] == Action.STOP:
            break
    return actions


def test_beside_a_committed_cluster_out_of_view_the_agent_turns_to_it_then_stops():
    world, agent = _committed_beside_the_chair(_nav())
    actions = _steps(world, agent, 10)
    assert actions == [Action.TURN_LEFT] * 3 + [Action.STOP], agent.last_reason
    assert agent.last_reason.startswith("target reached (cluster")
    assert abs(math.remainder(world.yaw, 2 * math.pi)) < math.radians(15)  # it stopped facing the chair (+x)
    assert (world.ids == world.object_id("chair")).sum() > 20  # and the last frame saw it


def test_without_the_rule_the_agent_stops_facing_away():
    world, agent = _committed_beside_the_chair(_nav(look_at_target=False))
    assert _steps(world, agent, 10) == [Action.STOP]
    assert (world.ids == world.object_id("chair")).sum() == 0


@pytest.mark.parametrize("reach_stop_m", [0.9, 0.0])
def test_an_object_on_a_counter_ends_in_stop_at_the_nearest_reachable_cell(reach_stop_m):
    world = BoxWorld({"counter": COUNTER, "printer": PRINTER}, start_xy=(-0.5, 1.4), start_yaw=0.0)
    agent = Agent(_nav(reach_stop_m=reach_stop_m), FakeEncoder(world, {}), FakeDetector(world, {"printer": (0.8, 0.2)}),
                  ConfuserTable({"printer": ConfuserEntry(("copier",))}))
    agent.reset("printer", seed=0)
    actions = _steps(world, agent, 40)
    c = agent.evidence.committed()
    assert c is not None and c.belief > agent.nav.evidence.tau_stop
    gap = c.distance_xy(world.xy)
    assert gap > agent.nav.evidence.stop_distance  # the paper's rule can never hold here
    if reach_stop_m:
        assert actions[-1] == Action.STOP and "nearest reachable" in agent.last_reason
        assert gap <= reach_stop_m and len(actions) < 30
    else:
        assert Action.STOP not in actions  # it stands at the counter, turning, to the end of the budget
        assert agent.last_reason.startswith("approach cluster")


TOILET = ((2.8, -0.25, 0.0), (3.2, 0.25, 0.8))
SINK = ((2.8, 0.32, 0.0), (3.2, 0.72, 0.9))  # 7 cm beside the toilet: its detections join the toilet's cluster


@pytest.mark.parametrize("approach_points", ["goal", "all"])
def test_a_cluster_that_absorbed_a_neighbour_is_approached_at_the_goal_side(approach_points):
    from aecnav_cli.nav.evidence import Evidence
    from aecnav_cli.nav.params import EvidenceConfig

    from .scene import det, frame, pose

    obs, ids = frame([TOILET, SINK], pose(0.0, 0.2))
    ev = Evidence(EvidenceConfig(approach_points=approach_points))
    for _ in range(2):
        ev.update([det(ids, 1, 0.8, 0.2), det(ids, 2, 0.45, 0.75, "sink")], obs, True)
    assert len(ev.clusters) == 1  # one cluster holds both objects (r_assoc = 0.75 m)
    c = ev.clusters[0]
    assert c.n_goal == 2 and c.n_confuser == 2
    north = np.array([3.0, 1.3])  # an agent beyond the sink
    y_goal = c.nearest_point_xy(north)[1]
    if approach_points == "goal":
        assert y_goal <= TOILET[1][1] + 0.05  # a toilet point: the agent walks round to the toilet
        assert c.distance_xy(north) > 1.3 - TOILET[1][1] - 0.1
    else:
        assert y_goal >= SINK[0][1] - 0.05  # a sink point: the agent stops by the sink
        assert c.distance_xy(north) < 1.3 - SINK[0][1] + 0.1
