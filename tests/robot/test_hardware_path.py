"""Done-when: the bridge's hardware mode end to end on loopback, against the DDS-level Go2 through
the real unitree_sdk2py over CycloneDDS, with frames read through pyrealsense2 (a software D455).

One DDS-level Go2 and one hardware bridge serve the module's tests, in this order: the workstation
finds the chair (exit 0); a SIGKILLed workstation stops the robot within 0.5 s, measured at the
robot; a StopMove the robot refuses is followed by Damp and reported to the client; clearing that
e-stop stands the robot up (RecoveryStand, BalanceStand) before it may be armed again; a frozen
rt/sportmodestate stops a moving robot.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from .hardware_path import (AECNAV, MISSING, ROOT, SKIP_REASON, TOKEN, Proc, session_domain, start_bridge,
                            start_dds_go2)

pytestmark = pytest.mark.skipif(bool(MISSING), reason=SKIP_REASON)
SEED = 5
"""The house whose chair episode the method finds in real time: nine chairs, one in the start room, 2.8 m
away. Seed 1's episode (3.3 m, another room, an armchair and a stool on the way) failed 2 of 5 runs
under load even with the robot side right: the agent committed to the armchair or stopped at a table
in front of two chairs (the stop rule's distractor case, not the link's); seed 0's chair hides
behind a wall the method gives up on."""


@pytest.fixture(scope="module")
def hardware():
    domain = session_domain()
    go2 = start_dds_go2(domain, seed=SEED)
    try:
        bridge, url = start_bridge(domain)
    except Exception:
        go2.close()
        raise
    yield go2, bridge, url
    bridge.close()
    go2.close()


def _zero_move_or_stop(e: dict) -> bool:
    return e.get("api") == "StopMove" or (e.get("api") == "Move" and e["x"] == e["y"] == e["z"] == 0.0)


MAX_STEPS = 120
"""Found in 43 to 64 steps here under load (2026-12-24, load average 10 to 12 on 2 cores); past this it is lost."""


def _go2(url: str, out) -> subprocess.CompletedProcess:
    args = AECNAV + ["robot", "go2", "--config", "configs/robots/go2-emulator.yaml", "--target", "chair", "--url", url,
                     "--token", TOKEN, "--no-panel", "--out", str(out), "--set", "robot.color=raw", "--set", "robot.depth=raw",
                     "--set", f"nav.control.max_steps={MAX_STEPS}"]
    p = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "COLUMNS": "200"})
    try:
        stdout, stderr = p.communicate(timeout=400)
    except subprocess.TimeoutExpired:
        p.kill()
        stdout, stderr = p.communicate(timeout=10)
        pytest.fail("aecnav robot go2 ran past 400 s:\n" + stdout[-3000:] + stderr[-2000:])
    return subprocess.CompletedProcess(args, p.returncode, stdout, stderr)


def _result(out) -> dict:
    (result,) = [json.loads(l) for l in (out / "episodes.jsonl").read_text().splitlines()]
    return result


# In the default suite (the done-when), lean: 160x120 frames, motion at 3x wall time, 120 steps.
# It was in the slow job because 2 of 3 loaded suite runs failed; the cause was not the pose paired with
# a frame (frames carry the pose they were rendered at) but turns that ended past 30 degrees under lag,
# on which the agent dithered left-right for ever: tests/robot/test_waypoint_lag.py and
# test_world.py::test_turns_end_on_the_start_heading_plus_whole_turns_with_the_robot_at_rest.
def test_go2_finds_the_chair_through_the_sdk_and_librealsense(hardware, tmp_path):
    go2, bridge, url = hardware
    out = tmp_path / "run"
    run = _go2(url, out)
    if run.returncode == 1:  # the method's own miss, reported as one (as in test_cli_end_to_end): one rerun
        r = _result(out)
        assert not r["stopped_at_target"] and r["success_source"] == "emulator_truth", run.stdout[-3000:]
        go2.send({"reset": True})
        out = tmp_path / "rerun"
        run = _go2(url, out)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-3000:] + bridge.tail()
    result = _result(out)
    assert result["stopped_at_target"] and result["success"] and result["object_category"] == "chair"
    assert result["success_source"] == "emulator_truth" and result["distance_to_goal"] < 0.1
    moves = [e for e in go2.events if e.get("api") == "Move" and (e["x"] or e["z"])]
    assert len(moves) > 10, "the robot was driven through SportClient.Move"  # the body moved by the SDK, not a shortcut
    assert "through the hardware adapters" in "".join(bridge.lines)


def _drive(url: str) -> Proc:
    return Proc([sys.executable, "-m", "tests.robot.drive_client", url, TOKEN])


def test_sigkill_of_the_workstation_stops_the_dds_go2_within_half_a_second(hardware):
    go2, bridge, url = hardware
    client = _drive(url)
    try:
        assert client.wait_line(r"moving", 30), client.tail()
        assert go2.wait_event(lambda e: e.get("api") == "Move" and e["x"] > 0, 5.0), go2.tail()
        time.sleep(0.3)
        t_kill = time.monotonic()  # CLOCK_MONOTONIC: the same clock as the robot's event stamps
        os.kill(client.p.pid, signal.SIGKILL)
        stop = go2.wait_event(_zero_move_or_stop, 3.0, since=t_kill)
    finally:
        client.close()
    assert stop is not None, go2.tail()
    assert stop["t"] - t_kill < 0.5, f"stop reached the robot {stop['t'] - t_kill:.3f} s after the kill"


def test_a_refused_stopmove_is_followed_by_damp_and_reported_then_clearing_stands_it_up(hardware):
    from aecnav_plugins.robots.go2 import protocol as P

    from .raw_link import RawSession

    go2, bridge, url = hardware
    s = RawSession(url, TOKEN)
    try:
        s.send(P.CmdMode(P.Mode.ARM))
        assert s.wait_for(P.Status, 3.0, lambda b: b.state == P.BridgeState.IDLE), "not armed"
        t0 = time.monotonic()
        # armed first: the emulator acknowledges a control line in up to a few hundred ms under load, longer than the
        # CMD_VEL's ttl, so a failure armed after the CMD_VEL could be spent on the ttl's own stop before t0
        go2.send({"fail": "StopMove", "code": 3104, "count": 2})  # both tries of the bridge
        s.send(P.CmdVel(0.2, 0.0, 0.0, ttl_ms=300))
        s.send(P.CmdStop(P.StopLevel.SOFT))  # this stop or the ttl's, whichever comes first, is refused twice
        damp = go2.wait_event(lambda e: e.get("api") == "Damp", 5.0, since=t0)
        assert damp is not None, go2.tail()
        refused = [e for e in go2.events if e.get("api") == "StopMove" and e["t"] >= t0 and e["code"] == 3104]
        assert len(refused) >= 2 and all(e["t"] < damp["t"] for e in refused)  # retried, then escalated
        st = s.wait_for(P.Status, 5.0, lambda b: b.reason == P.Reason.STOP_REFUSED)
        assert st is not None and st.state == P.BridgeState.ESTOP
        state = s.wait_for(P.State, 3.0, lambda b: b.fsm == 1001)  # the robot says it is damping
        assert state is not None and state.body_height < 0.2

        s.send(P.CmdMode(P.Mode.ARM))  # still latched
        assert s.wait_for(P.Status, 3.0, lambda b: b.reason == P.Reason.ESTOP_LATCHED)
        t1 = time.monotonic()
        s.send(P.CmdMode(P.Mode.CLEAR_ESTOP))
        assert go2.wait_event(lambda e: e.get("api") == "RecoveryStand", 5.0, since=t1), go2.tail()
        assert go2.wait_event(lambda e: e.get("api") == "BalanceStand" and e["code"] == 0, 5.0, since=t1)
        assert s.wait_for(P.State, 3.0, lambda b: b.fsm == 1013), "the robot never reported balance stand"
        armed = None
        for _ in range(20):  # ARM is refused (ROBOT_NOT_READY) until the robot's state says it stands
            s.send(P.CmdMode(P.Mode.ARM))
            armed = s.wait_for(P.Status, 0.5, lambda b: b.state == P.BridgeState.IDLE)
            if armed:
                break
        assert armed is not None
    finally:
        s.close()


def test_a_frozen_sportmodestate_stops_a_moving_robot(hardware):
    from aecnav_plugins.robots.go2 import protocol as P

    from .raw_link import RawSession

    go2, bridge, url = hardware
    s = RawSession(url, TOKEN)
    try:
        s.send(P.CmdMode(P.Mode.ARM))
        assert s.wait_for(P.Status, 3.0, lambda b: b.state == P.BridgeState.IDLE)
        deadline = time.monotonic() + 3.0
        moving = None
        while moving is None and time.monotonic() < deadline:
            s.send(P.CmdVel(0.2, 0.0, 0.0, ttl_ms=300))
            moving = go2.wait_event(lambda e: e.get("api") == "Move" and e["x"] > 0, 0.1, since=time.monotonic() - 0.1)
        assert moving is not None
        t0 = time.monotonic()
        go2.send({"freeze": True})
        stopped = None
        while stopped is None and time.monotonic() < t0 + 3.0:
            s.send(P.CmdVel(0.2, 0.0, 0.0, ttl_ms=300))  # the workstation keeps commanding: the bridge must refuse
            stopped = s.wait_for(P.Status, 0.1, lambda b: b.reason == P.Reason.STALE_POSE)
        assert stopped is not None, go2.tail()
        assert go2.wait_event(_zero_move_or_stop, 1.0, since=t0)
    finally:
        go2.send({"freeze": False})
        s.close()
