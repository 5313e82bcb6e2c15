"""The bridge's waypoint controller: a proportional controller on odometry (no SDK trajectory API).

Unitree removed ``SportClient.TrajectoryFollow`` from the Python SDK (research/go2.md Sec. 1.3), so
the bridge closes the loop itself: turn toward the waypoint, drive to it, then turn to its heading.
Pure functions of the pose; the caller clamps and re-sends the velocity at the control rate.

The pose reaches the controller late (odometry transit, a control tick) and a command reaches the
motors late, so the caller dead-reckons the pose forward (:func:`predict`) before each step, and
stops when one more control period would end farther from the goal than stopping now
(:func:`stop_now`). Without that, a turn at the floor speed ends past its heading by the distance
covered during the lag: the agent's turn grid then turns out wider than asked, and an agent that
turns while its heading is off by half a turn dithers left-right forever (2026-12-24, real time on
2 loaded cores).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TURN_IN_PLACE_RAD = 0.5
"""Beyond this heading error (and farther than ``NEAR_M``) the robot turns before it drives."""
NEAR_M = 0.15
K_V = 2.0
"""Forward gain, (m/s) per metre of distance."""
K_W = 3.0
"""Steering gain while driving, (rad/s) per radian of heading error."""
K_TURN = 1.5
"""Turn-in-place gain, (rad/s) per radian of heading error (3.0 overshot 30-degree turns by up to 12 degrees
with 90 ms of pose and command lag at the DDS-level Go2's 3x speed: tests/robot/test_waypoint_lag.py)."""
MIN_V = 0.08
"""Slowest forward speed while the waypoint is not reached, m/s (a P-controller alone never arrives)."""
MIN_W = 0.1
"""Slowest turn while the heading is not reached, rad/s (slow enough that one control period moves
it by less than a typical heading tolerance)."""


def predict(x: float, y: float, yaw: float, vx: float, vy: float, wz: float, lead_s: float) -> tuple[float, float, float]:
    """The pose ``lead_s`` seconds on at constant odometry-frame velocity (vx, vy) and yaw rate wz."""
    return x + vx * lead_s, y + vy * lead_s, wrap(yaw + wz * lead_s)


def stop_now(goal: "Goal", now_pose: tuple[float, float, float], next_pose: tuple[float, float, float]) -> bool:
    """Whether stopping at ``now_pose`` lands nearer the goal than stopping a control period later at
    ``next_pose``, with the target passed in between (final heading, or a drive without one)."""
    (x0, y0, a0), (x1, y1, a1) = now_pose, next_pose
    d0, d1 = math.hypot(goal.x - x0, goal.y - y0), math.hypot(goal.x - x1, goal.y - y1)
    if d0 > goal.pos_tol:
        if goal.honour_yaw or d0 > 2.0 * goal.pos_tol:
            return False  # still driving (the heading comes after): no early stop far out
        return d1 > d0
    if not goal.honour_yaw:
        return False
    e0, e1 = wrap(goal.yaw - a0), wrap(goal.yaw - a1)
    return e0 * e1 < 0 and abs(e0) <= abs(e1)


def wrap(a: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@dataclass(frozen=True)
class Goal:
    """A waypoint in the odometry frame, with its limits and tolerances (metres, radians, m/s, rad/s)."""

    x: float
    y: float
    yaw: float
    honour_yaw: bool
    lateral: bool
    max_v: float
    max_w: float
    pos_tol: float
    yaw_tol: float


def body_to_odom(x0: float, y0: float, yaw0: float, dx: float, dy: float, dyaw: float) -> tuple[float, float, float]:
    """A body-relative offset (dx, dy, dyaw) from the pose (x0, y0, yaw0) -> odometry-frame (x, y, yaw)."""
    c, s = math.cos(yaw0), math.sin(yaw0)
    return x0 + c * dx - s * dy, y0 + s * dx + c * dy, wrap(yaw0 + dyaw)


def _at_least(v: float, floor: float, cap: float) -> float:
    mag = min(cap, max(floor, abs(v)))
    return math.copysign(mag, v)


def step(goal: Goal, x: float, y: float, yaw: float) -> tuple[tuple[float, float, float], bool]:
    """((vx, vy, wz) body-frame velocity, reached) for the robot at (x, y, yaw) of the odometry frame."""
    dx, dy = goal.x - x, goal.y - y
    dist = math.hypot(dx, dy)
    if dist > goal.pos_tol:
        c, s = math.cos(yaw), math.sin(yaw)
        fwd, left = c * dx + s * dy, -s * dx + c * dy  # the goal in the body frame
        if goal.lateral:
            speed = _at_least(K_V * dist, MIN_V, goal.max_v)
            wz = _at_least(K_W * wrap(goal.yaw - yaw), 0.0, goal.max_w) if goal.honour_yaw else 0.0
            return (speed * fwd / dist, speed * left / dist, wz), False
        err = math.atan2(left, fwd)
        if abs(err) > TURN_IN_PLACE_RAD and dist > NEAR_M:
            return (0.0, 0.0, _at_least(K_TURN * err, MIN_W, goal.max_w)), False
        if abs(err) > math.pi / 2:  # just past a close goal: back up onto it rather than turn around
            return (-_at_least(K_V * dist, MIN_V, goal.max_v) * abs(math.cos(err)), 0.0, 0.0), False
        vx = _at_least(K_V * dist, MIN_V, goal.max_v) * max(0.0, math.cos(err))
        wz = max(-goal.max_w, min(goal.max_w, K_W * err)) if dist > NEAR_M else 0.0
        return (vx, 0.0, wz), False
    if goal.honour_yaw:
        err = wrap(goal.yaw - yaw)
        if abs(err) > goal.yaw_tol:
            return (0.0, 0.0, _at_least(K_TURN * err, MIN_W, goal.max_w)), False
    return (0.0, 0.0, 0.0), True
