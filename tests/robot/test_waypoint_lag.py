"""The bridge's waypoint controller against a body whose pose arrives late and whose commands act late.

A loaded computer delays both ways: the odometry sample is tens of milliseconds old when the control
tick reads it, the Move it sends reaches the motors later still, and ticks come irregularly. A turn
that then ends past its heading makes the agent's 30-degree turns wider than 30 degrees, and the
agent (which turns while its heading is off by more than half a turn) dithers left-right for ever:
what failed `aecnav robot go2 --target chair` on 2 loaded cores. Here a seeded discrete-time body
runs the real :class:`MotionAuthority` with such lags; every turn must end within 2 degrees of its heading.
"""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest

from aecnav_plugins.robots.go2 import protocol as P
from aecnav_plugins.robots.go2 import waypoint as wp
from aecnav_plugins.robots.go2.safety import MotionAuthority, SafetyConfig

TOL = 0.015
"""The heading tolerance the workstation asks for (Go2Settings.yaw_tol), radians."""
DT_S = 0.002
"""The body's integration step (and the resolution of every delay), seconds."""


class LaggedBody:
    """A planar body: commands act ``act_s`` after they are sent, at ``time_scale`` times their speed
    (the DDS-level Go2's --time-scale); the pose it reports is ``pose_s`` old."""

    def __init__(self, act_s: float, pose_s: float, time_scale: float):
        self.act_s, self.pose_s, self.scale = act_s, pose_s, time_scale
        self.t = 0.0
        self.x = self.y = self.yaw = 0.0
        self.v = (0.0, 0.0, 0.0)
        self.pending: collections.deque = collections.deque()
        self.history: collections.deque = collections.deque(maxlen=2000)

    def move(self, vx, vy, wz):
        self.pending.append((self.t + self.act_s, (vx, vy, wz)))

    def stop(self):
        self.move(0.0, 0.0, 0.0)

    def damp(self):
        self.stop()

    def advance(self, until: float) -> None:
        while self.t < until:
            while self.pending and self.pending[0][0] <= self.t:
                self.v = self.pending.popleft()[1]
            vx, vy, wz = (c * self.scale for c in self.v)
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            ox, oy = c * vx - s * vy, s * vx + c * vy
            self.history.append((self.t, P.Pose.planar(self.x, self.y, self.yaw, vx=ox, vy=oy, yaw_rate=wz)))
            self.yaw = wp.wrap(self.yaw + wz * DT_S)
            self.x, self.y = self.x + ox * DT_S, self.y + oy * DT_S
            self.t += DT_S

    def reported(self) -> P.Pose:
        """The newest sample older than the pose lag (what the bridge has received by now)."""
        old = [p for t, p in self.history if t <= self.t - self.pose_s]
        return old[-1] if old else self.history[0][1]


def _turn(a: MotionAuthority, body: LaggedBody, rng: np.random.Generator, seq: int, dyaw: float) -> float:
    """One body-relative turn waypoint run to its end; the heading actually turned once at rest."""
    start = body.yaw
    body.advance(body.t + 0.05)
    a.set_pose(body.reported(), body.t)
    a.command(seq, P.CmdWaypoint(0.0, 0.0, dyaw, P.WpRef.BODY, 1, 0.5, 1.0, 0.04, TOL, 8000, 0), body.t)
    end = body.t + 8.0
    while a.state == P.BridgeState.WAYPOINT and body.t < end:
        body.advance(body.t + rng.uniform(0.04, 0.12))  # a 20 Hz loop that a loaded machine delays
        a.heartbeat(body.t)
        a.set_pose(body.reported(), body.t - DT_S)
        a.tick(body.t)
    assert a.reason == P.Reason.WP_REACHED, a.reason
    body.advance(body.t + 0.5)  # the stop reaches the motors; the body comes to rest
    return wp.wrap(body.yaw - start)


@pytest.mark.parametrize("act_s,pose_s", [(0.01, 0.01), (0.03, 0.02), (0.05, 0.04)])
def test_turns_end_within_their_tolerance_when_pose_and_commands_lag(act_s, pose_s):
    rng = np.random.default_rng(0)
    body = LaggedBody(act_s, pose_s, time_scale=3.0)
    a = MotionAuthority(body, SafetyConfig(pose_max_age_s=1.0, actuation_s=0.02))
    a.set_pose(body.reported() if body.history else P.Pose(), 0.0)
    body.advance(0.01)
    a.command(1, P.CmdMode(P.Mode.ARM), body.t)
    turn = math.radians(30.0)
    errors = [_turn(a, body, rng, 2 + i, turn * (1 if i % 2 == 0 else -1)) - turn * (1 if i % 2 == 0 else -1)
              for i in range(12)]
    over = [e * (1 if i % 2 == 0 else -1) for i, e in enumerate(errors)]  # > 0: turned past the heading
    # 0.035 rad = 2 degrees (before: 5.8 and 11.6 degrees past at the two longer lags)
    assert max(over) < 0.035, f"turns overshot by up to {math.degrees(max(over)):.1f} deg"
    assert max(abs(e) for e in errors) < 0.035, [round(math.degrees(e), 1) for e in errors]


def test_stop_now_only_when_the_next_period_lands_farther_past_the_heading():
    g = wp.Goal(0.0, 0.0, 0.5, True, False, 0.5, 1.0, 0.04, 0.04)
    assert wp.stop_now(g, (0.0, 0.0, 0.48), (0.0, 0.0, 0.55))  # 0.02 short now, 0.05 past later
    assert not wp.stop_now(g, (0.0, 0.0, 0.44), (0.0, 0.0, 0.51))  # later is nearer
    assert not wp.stop_now(g, (0.0, 0.0, 0.40), (0.0, 0.0, 0.45))  # not yet passed
    far = wp.Goal(1.0, 0.0, 0.0, True, False, 0.5, 1.0, 0.04, 0.04)
    assert not wp.stop_now(far, (0.0, 0.0, 0.0), (0.2, 0.0, 0.0))  # driving: the heading comes later
    assert wp.predict(1.0, 2.0, 0.1, 0.5, -0.5, 1.0, 0.1) == pytest.approx((1.05, 1.95, 0.2))
