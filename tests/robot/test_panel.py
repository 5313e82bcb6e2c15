"""The live panel: Table VII's split, the clusters and the link line, rendered from plain state."""

from __future__ import annotations

from types import SimpleNamespace

from rich.console import Console

from aecnav_cli.kinds import Action
from aecnav_cli.commands.robot_panel import PanelAgent, render, split_ms
from aecnav_plugins.robots.go2 import protocol as P
from aecnav_plugins.robots.go2.client import Health


class _Agent:
    def __init__(self):
        self.timer = SimpleNamespace(last={"perception": 30.0, "evidence": 2.0, "mapping": 10.0, "planning": 5.0, "scheduling": 0.5})
        self.steps = 0

    def reset(self, goal, seed):
        self.goal = goal

    def step(self, obs):
        self.steps += 1
        return Action.MOVE_FORWARD

    def snapshot(self):
        return {"step": self.steps, "reason": "explore", "gate_open": True, "detections": 2, "goal_xy": [1.0, 2.0],
                "frontier_target_xy": [1.0, 2.0],
                "clusters": [{"id": 3, "label": "bench", "belief": -0.5, "score": 0.1, "n_obs": 4, "committed": False},
                             {"id": 7, "label": "chair", "belief": 1.2, "score": 0.6, "n_obs": 9, "committed": True}]}


def test_evidence_counts_as_perception_in_table_vii():
    assert split_ms({"perception": 30.0, "evidence": 2.0, "mapping": 10.0}, 40.0) == {
        "sensing": 40.0, "mapping": 10.0, "perception": 32.0, "planning": 0.0, "scheduling": 0.0}


def test_the_panel_shows_beliefs_frontier_latency_and_link():
    link = SimpleNamespace(health=Health(connected=True, rtt_ms=1.5, frames_per_s=9.8, last_frame_age_ms=12.0, stale_dropped=2),
                           status=P.Status(1, 1, P.BridgeState.WAYPOINT, P.Reason.OK, 0, 0, 300, 255, 0, 0, 0.3, 0.0, 0.0))
    agent = _Agent()
    agent.step(None)
    console = Console(record=True, width=160)
    console.print(render(agent, Action.MOVE_FORWARD, split_ms(agent.timer.last, 40.0), link, "chair"))
    text = console.export_text()
    assert text.index("+1.20") < text.index("-0.50")  # best belief first
    assert "committed" in text and "frontier (+1.00, +2.00)" in text and "explore" in text
    assert "88" in text  # 40 + 10 + 32 + 5 + 0.5 ms total
    assert "rtt 1.5 ms" in text and "stale dropped 2" in text and "WAYPOINT" in text


def test_the_wrapper_is_the_agent_to_the_runner_and_prints_without_a_panel():
    lines = []
    agent = PanelAgent(_Agent(), None, None, "chair", lines.append)
    agent.reset("chair", 0)
    assert agent.step(object()) == Action.MOVE_FORWARD and agent.step(object()) == Action.MOVE_FORWARD
    assert agent.goal == "chair" and agent.steps == 2 and len(agent.decision_ms) == 2
    assert agent.decision_ms[1]["sensing"] >= 0 and "MOVE_FORWARD" in lines[-1] and "explore" in lines[-1]


def test_sensing_is_the_frame_wait_not_the_robots_motion():
    world = SimpleNamespace(act_ms=[])
    agent = PanelAgent(_Agent(), None, None, "chair", None, world)
    agent.step(object())
    world.act_ms.append((350.0, 12.5))  # the world's last act: 350 ms of motion, then 12.5 ms to the next frame
    agent.step(object())
    assert agent.decision_ms[1]["sensing"] == 12.5


def test_the_latency_title_says_the_robots_move_is_not_counted():
    agent = _Agent()
    agent.step(None)
    console = Console(record=True, width=160)
    console.print(render(agent, Action.MOVE_FORWARD, split_ms(agent.timer.last, 40.0), None, "chair", motion_ms=1099.0))
    text = console.export_text()
    assert "decision latency (ms)" in text and "the robot's last move took 1099 ms (not counted above)" in text


def test_a_piped_panel_ends_its_last_line_before_the_next_print():
    import io

    from rich.live import Live
    from rich.text import Text

    from aecnav_cli.commands.robot import stop_live

    buf = io.StringIO()
    console = Console(file=buf, force_terminal=False, width=120)
    live = Live(Text("link: up  bridge IDLE/WP_REACHED"), console=console, auto_refresh=False)
    live.start()
    stop_live(live)
    console.print("stopped at the target")
    assert "bridge IDLE/WP_REACHED\nstopped at the target" in buf.getvalue()
