"""The Go2 sport adapter against a stand-in of unitree_sdk2py's SportClient: the calls it makes, in
order, the conversions and what it does with error codes. The stand-in (Fake*) mimics only those
calls and their return codes; test_hardware_path.py checks the same behaviour against the real SDK
over CycloneDDS, and test_realsense.py the D455 adapter on the real pyrealsense2."""

from __future__ import annotations

import importlib.util
import math
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

from aecnav_cli.errors import BackendUnavailable
from aecnav_plugins.robots.go2 import hardware


class FakeSportClient:
    def __init__(self):
        self.calls, self.lock = [], threading.Lock()

    def SetTimeout(self, t):
        self.calls.append(("SetTimeout", t))

    def Init(self):
        self.calls.append(("Init",))

    def Move(self, vx, vy, wz):
        with self.lock:
            self.calls.append(("Move", vx, vy, wz))
        return 0

    stop_code = 0

    def StopMove(self):
        time.sleep(0.02)  # a blocking RPC
        self.calls.append(("StopMove",))
        return self.stop_code

    def Damp(self):
        self.calls.append(("Damp",))
        return 0

    def RecoveryStand(self):
        self.calls.append(("RecoveryStand",))
        return 0

    def BalanceStand(self):
        self.calls.append(("BalanceStand",))
        return 0


class FakeSubscriber:
    last = None

    def __init__(self, topic, msg_type):
        self.topic, FakeSubscriber.last = topic, self

    def Init(self, handler, queue_len):
        self.handler = handler


def _fake_sdk():
    init = []
    channel = SimpleNamespace(ChannelFactoryInitialize=lambda *a: init.append(a), ChannelSubscriber=FakeSubscriber)
    client = FakeSportClient()
    sport = SimpleNamespace(SportClient=lambda: client)
    idl = SimpleNamespace(SportModeState_=object)
    return (channel, sport, idl), client, init


def _wait(pred, timeout=2.0):
    deadline = time.monotonic() + timeout
    while not pred() and time.monotonic() < deadline:
        time.sleep(0.005)
    return pred()


def test_unitree_adapter_initialises_subscribes_and_converts_odometry():
    sdk, client, init = _fake_sdk()
    sport = hardware.UnitreeSport("eth0", sdk=sdk)
    try:
        assert init == [(0, "eth0")] and ("Init",) in client.calls and FakeSubscriber.last.topic == "rt/sportmodestate"
        yaw = 0.7
        msg = SimpleNamespace(position=[1.0, 2.0, 0.3], velocity=[0.1, 0.0, 0.0], yaw_speed=0.2, error_code=1013,
                              body_height=0.31, mode=1, stamp=SimpleNamespace(sec=5, nanosec=7),
                              imu_state=SimpleNamespace(quaternion=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]))
        FakeSubscriber.last.handler(msg)
        pose, t = sport.pose()
        assert (pose.x, pose.y) == (1.0, 2.0) and pose.yaw == pytest.approx(yaw) and sport.fsm == 1013
        assert sport.body_height == pytest.approx(0.31) and sport.ready()
        assert abs(time.monotonic() - t) < 1.0  # stamped on receipt with the host clock
        time.sleep(0.05)
        FakeSubscriber.last.handler(msg)  # the same stamp again: a frozen publisher does not refresh the pose
        assert sport.pose()[1] == t
        msg.error_code = 1001
        FakeSubscriber.last.handler(msg)
        assert not sport.ready()  # damping: ARM must wait for a stand-up
    finally:
        sport.close()


def test_unitree_adapter_serialises_motion_and_stops_with_move_zero_before_stopmove():
    sdk, client, _ = _fake_sdk()
    sport = hardware.UnitreeSport(None, sdk=sdk)
    try:
        sport.move(0.3, 0.0, 0.1)
        assert _wait(lambda: ("Move", 0.3, 0.0, 0.1) in client.calls)
        for _ in range(5):
            sport.move(0.2, 0.0, 0.0)  # a burst of moves, then the stop
        sport.stop()
        assert _wait(lambda: ("StopMove",) in client.calls)
        time.sleep(0.1)
        i = client.calls.index(("StopMove",))
        assert client.calls[i - 1] == ("Move", 0.0, 0.0, 0.0) and client.calls[i + 1:] == []  # nothing lands after the stop
        sport.damp()
        assert _wait(lambda: ("Damp",) in client.calls)
    finally:
        sport.close()


@pytest.mark.skipif(any(importlib.util.find_spec(m) for m in ("pyrealsense2", "unitree_sdk2py")),
                    reason="a real SDK is installed here")
def test_missing_sdks_are_a_one_line_error_naming_the_install():
    with pytest.raises(BackendUnavailable, match="unitree_sdk2py.*docs/robot.md"):
        hardware.UnitreeSport("eth0")
    with pytest.raises(BackendUnavailable, match="pyrealsense2"):
        hardware.RealSenseCamera()


def test_a_refused_stopmove_is_retried_then_damped_and_reported():
    sdk, client, _ = _fake_sdk()
    client.stop_code = 3104
    sport = hardware.UnitreeSport(None, sdk=sdk)
    try:
        sport.stop()
        assert _wait(lambda: ("Damp",) in client.calls)
        assert client.calls.count(("StopMove",)) == hardware.UnitreeSport.STOP_TRIES
        assert _wait(lambda: bool(sport._faults))
        (fault,) = sport.faults()
        assert fault == {"api": "StopMove", "code": 3104, "outcome": "damped"} and sport.faults() == []
        sport.recover()
        assert _wait(lambda: ("BalanceStand",) in client.calls)
        i = client.calls.index(("RecoveryStand",))
        assert client.calls[i + 1] == ("BalanceStand",)  # stand up first, then balance
    finally:
        sport.close()
