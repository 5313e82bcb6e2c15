"""The agent step end to end with stand-ins for the world and the perception backends."""

import ast
import inspect

import pytest

import aecnav_cli.nav.agent as agent_module
import aecnav_cli.nav.evidence as evidence_module
import aecnav_cli.nav.perception as perception_module
from aecnav_cli.kinds import Action
from aecnav_cli.nav.agent import STAGES, Agent
from aecnav_cli.nav.confusers import ConfuserEntry, ConfuserTable
from aecnav_cli.nav.params import MapConfig, NavConfig

from .world import BoxWorld, FakeDetector, FakeEncoder

CHAIR = ((1.8, 1.2, 0.0), (2.2, 1.6, 0.9))
SOFA = ((-2.0, -2.2, 0.0), (-1.0, -1.4, 0.8))
NAV = NavConfig(map=MapConfig(size_cells=200))  # a 10 m grid is enough for the 6 m room
TABLE = ConfuserTable({"chair": ConfuserEntry(("bench", "stool", "sofa"))})


def _run(world, agent, max_steps):
    obs = world.observe()
    for _ in range(max_steps):
        action = agent.step(obs)
        obs = world.act(action)
        if action == Action.STOP:
            break
    return agent


@pytest.mark.parametrize("fusion", ["logodds", "average", "none"])
def test_agent_finds_the_chair_and_stops_next_to_it(fusion):
    world = BoxWorld({"chair": CHAIR})
    enc, det = FakeEncoder(world, {}), FakeDetector(world, {"chair": (0.8, 0.2)})
    nav = NAV.model_copy(update={"evidence": NAV.evidence.model_copy(update={"fusion": fusion})})
    agent = Agent(nav, enc, det, TABLE)
    agent.reset("chair", seed=3)
    assert enc.reset_args == ("chair", ["bench", "stool", "sofa"], 3) == det.reset_args
    _run(world, agent, 120)
    assert world.stopped, agent.last_reason
    assert agent.last_reason.startswith("target reached")
    assert world.distance_to("chair") <= 0.5 + 0.05
    assert agent.steps < 120
    snap = agent.snapshot()
    assert snap["action"] == "STOP" and any(c["committed"] for c in snap["clusters"])


def test_agent_does_not_stop_at_a_confuser_and_skips_the_detector_when_nothing_is_in_view():
    world = BoxWorld({"sofa": SOFA})
    enc, det = FakeEncoder(world, {}), FakeDetector(world, {"sofa": (0.5, 0.8)})
    agent = Agent(NAV, enc, det, TABLE)
    agent.reset("chair", seed=0)
    _run(world, agent, 40)
    assert not world.stopped or agent.last_reason.startswith("no frontiers")
    assert agent.evidence.committed() is None
    assert agent.evidence.clusters and all(c.belief < 0 for c in agent.evidence.clusters)
    assert agent.gate.calls == agent.steps and 0 < agent.gate.skips < agent.steps
    assert det.calls == agent.gate.calls - agent.gate.skips
    assert agent.stats()["gate_skips"] == agent.gate.skips


def test_every_stage_is_timed_once_per_step():
    world = BoxWorld({"chair": CHAIR})
    agent = Agent(NAV, FakeEncoder(world, {}), FakeDetector(world, {"chair": (0.8, 0.2)}), TABLE)
    agent.reset("chair", seed=0)
    _run(world, agent, 15)
    for stage in STAGES:
        assert stage in agent.timings_ms
        assert all(ms >= 0 for ms in agent.timings_ms[stage])
    assert len(agent.timings_ms["perception"]) == agent.steps
    assert len(agent.timings_ms["evidence"]) == agent.steps
    held = agent.timings_ms  # the episode runner keeps a reference across reset()
    agent.reset("chair", seed=1)
    assert agent.timings_ms is held
    assert set(agent.timings_ms) == set(STAGES) and not any(agent.timings_ms.values())


def test_initial_spin_comes_first():
    world = BoxWorld({})
    agent = Agent(NAV, FakeEncoder(world, {}), FakeDetector(world, {}), TABLE)
    agent.reset("chair", seed=0)
    obs = world.observe()
    actions = []
    for _ in range(12):
        actions.append(agent.step(obs))
        obs = world.act(actions[-1])
        assert agent.last_reason == "initial spin"
    assert set(actions) == {Action.TURN_LEFT}
    agent.step(obs)
    assert agent.last_reason != "initial spin"


def test_goal_missing_from_the_confuser_table_runs_without_confusers():
    world = BoxWorld({})
    enc, det = FakeEncoder(world, {}), FakeDetector(world, {})
    agent = Agent(NAV, enc, det, TABLE)
    with pytest.warns(UserWarning, match="unicorn"):
        agent.reset("unicorn", seed=0)
    assert enc.reset_args == ("unicorn", [], 0)


def test_the_method_never_reads_ground_truth():
    for module in (agent_module, evidence_module, perception_module):
        tree = ast.parse(inspect.getsource(module))
        reads = [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr == "truth"]
        assert reads == [], f"{module.__name__} reads .truth at lines {reads}"


class _TargetUnreachable:
    """A controller stand-in that cannot reach anything near the chair but reaches everything else."""

    def __init__(self, inner):
        self.inner = inner
        self.overlay = inner.overlay
        self.goals = []

    def spinning(self):
        return False

    def reset(self):
        self.inner.reset()

    def toward(self, goal_xy, maps, agent_xy, yaw):
        self.goals.append(None if goal_xy is None else tuple(goal_xy))
        self.blocked = goal_xy is not None and 1.5 < goal_xy[0] < 2.5 and 1.0 < goal_xy[1] < 1.8
        self.path_cells = None
        return Action.TURN_LEFT if self.blocked else Action.MOVE_FORWARD


def test_unreachable_committed_cluster_sends_the_agent_exploring():
    world = BoxWorld({"chair": CHAIR}, start_yaw=0.6)  # the chair is in view at once
    agent = Agent(NAV, FakeEncoder(world, {}), FakeDetector(world, {"chair": (0.8, 0.2)}), TABLE)
    agent.reset("chair", seed=0)
    agent.controller = _TargetUnreachable(agent.controller)
    obs = world.observe()
    for _ in range(3):
        action = agent.step(obs)
    assert agent.evidence.committed() is not None
    assert action == Action.MOVE_FORWARD and agent.last_reason == "explore (target unreachable)"
    assert agent.snapshot()["frontier_target_xy"] is not None
