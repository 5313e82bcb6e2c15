"""The go2 backend as a World: the conformance checker, velocity commands, and Ctrl-C stopping the robot."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aecnav_cli.checker import check_backend
from aecnav_cli.kinds import Action, VelocityCommand
from aecnav_plugins.robots.go2.settings import Go2Settings
from aecnav_plugins.robots.go2.world import Go2World
from tests.signals import as_foreground

from .conftest import TOKEN

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def token_env(monkeypatch):
    monkeypatch.setenv("AECNAV_ROBOT_TOKEN", TOKEN)


def test_go2_passes_the_world_conformance_checks_against_the_emulator(bridge, token_env):
    report = check_backend("robot", "go2", {"url": bridge.url, "truth": True, "color": "raw", "depth": "raw"})
    assert report.ok, report.failed
    assert any(line.startswith("act()") and "MOVE_FORWARD" in line for line in report.passed)


def test_actions_and_velocity_commands_move_the_robot_in_the_episode_frame(bridge, token_env):
    world = Go2World(Go2Settings(url=bridge.url, truth=True))
    try:
        spec = world.episodes()[0]
        obs = world.reset(spec, 0)
        assert obs.position_xy == pytest.approx([0.0, 0.0], abs=0.02) and obs.yaw_rad == pytest.approx(0.0, abs=0.02)
        assert obs.truth is not None and obs.truth.instance_ids.shape == (120, 160)
        obs = world.act(Action.TURN_LEFT)
        assert obs.yaw_rad == pytest.approx(math.radians(30), abs=0.06)
        obs = world.act(VelocityCommand(0.0, 0.0, -0.5, 0.3))  # 0.3 s at -0.5 rad/s, time scale 6: about -0.9 rad
        assert obs.yaw_rad < math.radians(30) - 0.3
        assert world.health()["connected"] and world.metrics()["steps"] == 2
        obs = world.act(Action.STOP)
        assert world.metrics()["stopped"] and bridge.robot.commanded() == (0.0, 0.0, 0.0)
    finally:
        world.close()


def test_ctrl_c_stops_the_robot_before_the_program_exits(bridge, tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()", "robot", "go2", "--config",
                             "configs/robots/go2-emulator.yaml", "--target", "bathtub", "--url", bridge.url, "--token", TOKEN,
                             "--no-panel", "--out", str(tmp_path / "run")], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "COLUMNS": "200"}, preexec_fn=as_foreground)
    try:
        for line in proc.stdout:  # wait until the loop drives the robot
            if line.startswith("step") and "initial spin" in line and int(line.split()[1]) >= 3:
                break
        deadline = time.monotonic() + 5
        while bridge.robot.commanded() == (0.0, 0.0, 0.0) and time.monotonic() < deadline:
            time.sleep(0.002)
        assert bridge.robot.commanded() != (0.0, 0.0, 0.0), "the robot never moved"
        proc.send_signal(signal.SIGINT)
        rest, err = proc.communicate(timeout=30)
        exited = time.monotonic()
    finally:
        proc.kill()
    stops = [t for t, v in bridge.robot.trace if v == (0.0, 0.0, 0.0)]
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted: robot stopped" in rest
    assert stops and stops[-1] < exited and bridge.robot.commanded() == (0.0, 0.0, 0.0)
    assert '"failure_cause": "interrupted"' in (tmp_path / "run" / "episodes.jsonl").read_text()


def test_after_a_link_drop_the_world_reconnects_rearms_and_goes_on(bridge, token_env):
    from .raw_link import RawSession

    world = Go2World(Go2Settings(url=bridge.url, truth=True))
    try:
        world.reset(world.episodes()[0], 0)
        intruder = RawSession(bridge.url, TOKEN)  # a newer session replaces the world's: its link drops
        intruder.close()
        obs = world.act(Action.TURN_LEFT)  # reconnects with backoff, finds the robot disarmed, arms again
        assert obs is not None and world.client.health.reconnects >= 1 and world.client.health.connected
        obs = world.act(Action.TURN_LEFT)
        assert world.client.status.reason == world.client.status.reason.WP_REACHED
    finally:
        world.close()


def test_clear_estop_through_the_cli_unlatches_and_leaves_the_robot_disarmed(bridge):
    from aecnav_plugins.robots.go2 import protocol as P

    from .raw_link import RawSession

    s = RawSession(bridge.url, TOKEN)
    s.send(P.CmdStop(P.StopLevel.ESTOP))
    assert s.wait_for(P.Status, 1.0, lambda st: st.state == P.BridgeState.ESTOP)
    s.close()
    run = subprocess.run([sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()", "robot", "go2", "--clear-estop",
                          "--config", "configs/robots/go2-emulator.yaml", "--url", bridge.url, "--token", TOKEN],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "e-stop cleared" in run.stdout, run.stderr
    assert bridge.bridge.authority.state == P.BridgeState.DISARMED


def test_turns_end_on_the_start_heading_plus_whole_turns_with_the_robot_at_rest(bridge, token_env, tmp_path):
    """What the agent's turn grid needs (a simulator turns exactly 30 degrees): short or long turns are
    not carried into the next one, and the frame the agent decides on shows the robot at rest."""
    import json

    log = tmp_path / "steps.jsonl"
    world = Go2World(Go2Settings(url=bridge.url, truth=True, step_log=str(log)))
    try:
        obs = world.reset(world.episodes()[0], 0)
        heading = 0
        for action in [Action.TURN_LEFT] * 4 + [Action.TURN_RIGHT] * 3 + [Action.TURN_LEFT]:
            obs = world.act(action)
            heading += 30 if action == Action.TURN_LEFT else -30
            err = math.remainder(obs.yaw_rad - math.radians(heading), 2 * math.pi)
            assert abs(err) < math.radians(1.5), f"after {action.name}: {math.degrees(err):+.1f} deg off the grid"
        rows = [json.loads(line) for line in log.read_text().splitlines()]
        assert [r["action"] for r in rows] == ["TURN_LEFT"] * 4 + ["TURN_RIGHT"] * 3 + ["TURN_LEFT"]
        assert all(r["status"] == ["IDLE", "WP_REACHED"] and r["t_capture_ns"] > r["t_done_ns"] for r in rows)
        assert all(abs(r["frame_velocity"][2]) < 0.05 for r in rows)  # decided on a frame of the robot at rest
    finally:
        world.close()


class _SlowCamera:
    """The emulated robot, with a camera that takes ``delay_s`` per frame while ``slow`` is set (a D455 that
    has just started, a house being built)."""

    def __init__(self, robot, delay_s: float):
        self._robot, self.delay_s, self.slow = robot, delay_s, True

    def capture(self):
        if self.slow:
            time.sleep(self.delay_s)
        return self._robot.capture()

    def __getattr__(self, name):
        return getattr(self._robot, name)


def test_the_first_frame_may_take_the_connect_timeout_and_a_later_stall_is_a_clear_error(emulated_robot, token_env):
    from aecnav_cli.errors import AecnavError
    from aecnav_plugins.robots.go2 import world as go2_world

    from .conftest import BridgeThread

    emulated_robot.set_goal(None)
    # 4.5 s a frame: past the 2 s a step waits for its frame even after a turn as slow as 2.5 s
    camera = _SlowCamera(emulated_robot, 4.5)
    bridge = BridgeThread(camera, frame_hz=20.0).start()
    world = Go2World(Go2Settings(url=bridge.url, truth=True, connect_timeout_s=12.0))
    try:
        assert go2_world.FRAME_WAIT_S < camera.delay_s < world.settings.connect_timeout_s
        obs = world.reset(world.episodes()[0], 0)  # the first frame comes 4.5 s after the session starts
        assert obs.position_xy == pytest.approx([0.0, 0.0], abs=0.02)
        camera.slow = False
        # the capture under way when the camera sped up still sleeps: wait for a frame taken after it
        assert world.client.wait_frame(time.time_ns(), 10.0) is not None
        world.act(Action.TURN_LEFT)
        camera.slow = True  # every capture started from now on comes 4.5 s later
        with pytest.raises(AecnavError, match=r"no fresh frame from the robot within 2 s \(link up"):
            world.act(Action.TURN_LEFT)
    finally:
        camera.slow = False
        world.close()
        bridge.close()
        emulated_robot.stop()
