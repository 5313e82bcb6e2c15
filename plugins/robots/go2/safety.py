"""The bridge's motion authority: what the robot is commanded to do, and every reason it stops.

:class:`MotionAuthority` is the one place that calls the motion adapter. It has no sockets and no
clock of its own (``now`` is monotonic seconds, passed in), so every safety rule is tested directly:

- motion only while ARMED and while a valid command exists: a CMD_VEL lives ``ttl_ms`` (capped by
  ``max_ttl_ms``) after receipt; any motion also needs a client message within ``ttl_ms`` (the
  heartbeat), else TTL_EXPIRED;
- a pose older than ``pose_max_age_s`` stops the robot (STALE_POSE); a command planned on a frame
  captured more than ``frame_max_age_s`` ago is refused (STALE_FRAME);
- velocities are clamped to the configured limits and rate-limited on the way up (never on the way
  down: a stop is immediate);
- a link drop or a new session stops and DISARMS: a client that reconnects finds the robot stopped;
- a waypoint that makes no progress for ``blocked_s`` (the robot pushes against something) ends
  with BLOCKED rather than pushing until its timeout;
- an e-stop latches (state ESTOP) until CMD_MODE CLEAR_ESTOP, after which the client must ARM again;
  after a damped e-stop, clearing it stands the robot up (the adapter's ``recover``: RecoveryStand,
  then BalanceStand) and ARM is refused (ROBOT_NOT_READY) until the adapter says it is ``ready``;
- what the robot says reaches the client: a motion call that failed (``robot_fault``) stops the
  robot with ROBOT_ERROR; a refused StopMove that the adapter escalated to Damp latches the e-stop
  with STOP_REFUSED.

While a command is valid, :meth:`tick` re-sends the velocity at the control rate (the Go2 holds
the last ``Move`` for about 1 s and must be fed; research/go2.md Sec. 1.4).
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass
from typing import Protocol

from aecnav_plugins.robots.go2 import waypoint as wp
from aecnav_plugins.robots.go2.protocol import (BridgeState, CmdMode, CmdStop, CmdVel, CmdWaypoint, Mode, Pose, Reason,
                                                Status, StopLevel, WpRef)

log = logging.getLogger("aecnav.robot.bridge")


class Motion(Protocol):
    """What the bridge needs of the robot's motion API (``hardware.UnitreeMotion``, ``emulator.EmulatedRobot``)."""

    def move(self, vx: float, vy: float, wz: float) -> None:
        """Body-frame velocity (m/s, m/s, rad/s), non-blocking; held by the robot until the next call."""

    def stop(self) -> None:
        """Soft stop: Move(0, 0, 0) first (non-blocking), then StopMove."""

    def damp(self) -> None:
        """Damp every joint (the hard e-stop)."""


@dataclass(frozen=True)
class Limits:
    """Velocity and acceleration limits (m/s, rad/s, m/s^2, rad/s^2): far below the Go2's maxima."""

    vx: float = 0.5
    vy: float = 0.3
    wz: float = 1.0
    ax: float = 1.0
    awz: float = 4.0


@dataclass(frozen=True)
class SafetyConfig:
    limits: Limits = Limits()
    ttl_s: float = 0.3
    """Default command TTL and the heartbeat window (the issue's 300 ms)."""
    max_ttl_s: float = 1.0
    pose_max_age_s: float = 0.2
    frame_max_age_s: float = 1.0
    control_hz: float = 20.0
    actuation_s: float = 0.02
    """Expected delay from a control tick's command to the motors (the SDK call and the robot's
    own loop); the waypoint controller dead-reckons the pose over it and the pose's age."""
    blocked_s: float = 0.8
    """A waypoint whose pose moved less than 1 cm and 0.02 rad over this long is BLOCKED."""


MOVING = (BridgeState.VEL, BridgeState.WAYPOINT)
ARMED = (BridgeState.IDLE, BridgeState.VEL, BridgeState.WAYPOINT)


def _clamp(v: float, lim: float) -> float:
    return max(-lim, min(lim, v))


class MotionAuthority:
    """The bridge's state machine over one :class:`Motion` adapter."""

    def __init__(self, motion: Motion, cfg: SafetyConfig | None = None):
        self.motion = motion
        self.cfg = cfg or SafetyConfig()
        self.state = BridgeState.DISARMED
        self.reason = Reason.OK
        self.cmd = (0.0, 0.0, 0.0)
        """The velocity last sent to the robot (body frame)."""
        self.active_seq = 0
        self.acked_seq = 0
        self.last_rx = -math.inf
        self.last_cmd_rx = -math.inf
        self._vel_until = -math.inf
        self._vel_target = (0.0, 0.0, 0.0)
        self._goal: wp.Goal | None = None
        self._goal_deadline = -math.inf
        self._progress = (0.0, 0.0, 0.0, 0.0)
        self._pose: Pose | None = None
        self._pose_t = -math.inf
        self._frames: collections.OrderedDict[int, float] = collections.OrderedDict()
        self._last_tick = None
        self.damped = False
        """Damp was called: the robot lies down until ``recover`` stands it up."""
        self.faults = 0
        self.changed = True
        """Set whenever state or reason changes; the bridge sends a STATUS and clears it."""

    # -- inputs ----------------------------------------------------------------------------

    def set_pose(self, pose: Pose, t: float) -> None:
        """The newest odometry sample and its monotonic receive time."""
        self._pose, self._pose_t = pose, t

    def note_frame(self, frame_no: int, t_capture: float) -> None:
        """A frame was served (monotonic capture time); commands may name it as their ``ref_frame_no``."""
        self._frames[frame_no] = t_capture
        while len(self._frames) > 256:
            self._frames.popitem(last=False)

    def heartbeat(self, now: float) -> None:
        """Any valid client message: the link is alive."""
        self.last_rx = now

    def session_started(self) -> None:
        """A new client session: whatever the robot did, it is stopped and disarmed (an e-stop stays latched)."""
        self._halt(Reason.OK, BridgeState.ESTOP if self.state == BridgeState.ESTOP else BridgeState.DISARMED)
        self.last_rx = -math.inf

    def link_lost(self) -> None:
        """The controlling session ended: stop and disarm."""
        self._halt(Reason.LINK_LOST, BridgeState.ESTOP if self.state == BridgeState.ESTOP else BridgeState.DISARMED)

    def robot_fault(self, fault: dict) -> None:
        """A motion call the robot refused or that failed (the adapter logged it with its code)."""
        self.faults += 1
        api, outcome = fault.get("api"), str(fault.get("outcome", ""))
        if api == "StopMove" and outcome == "damped":
            self.damped = True
            self._halt(Reason.STOP_REFUSED, BridgeState.ESTOP)
        elif api == "Damp" or (api == "StopMove" and outcome != "damped"):
            self.damped = True  # maybe half done: stand it up before anything moves it again
            self._halt(Reason.SDK_ERROR, BridgeState.FAULT)
        elif api in ("RecoveryStand", "BalanceStand"):
            self._set(self.state, Reason.ROBOT_NOT_READY)
        else:
            self._halt(Reason.ROBOT_ERROR, BridgeState.IDLE if self.state in ARMED else self.state)

    def rejected(self) -> None:
        self._set(self.state, Reason.REJECTED)

    def command(self, seq: int, body: object, now: float) -> None:
        """Apply one decoded, authenticated, in-order client command."""
        self.heartbeat(now)
        self.acked_seq = seq
        if isinstance(body, CmdStop):
            if body.level == StopLevel.SOFT:
                self._halt(Reason.STOP_COMMANDED, BridgeState.IDLE if self.state in ARMED else self.state)
            else:
                self._halt(Reason.STOP_COMMANDED, BridgeState.ESTOP)
                if body.level == StopLevel.ESTOP_DAMP:
                    self.damped = True
                    self._call(self.motion.damp)
                log.warning("e-stop latched (level %s); CLEAR_ESTOP then ARM to move again", body.level.name)
            self.active_seq = seq
        elif isinstance(body, CmdMode):
            self._mode(body.mode)
        elif isinstance(body, (CmdVel, CmdWaypoint)):
            self._motion_command(seq, body, now)

    def _mode(self, mode: Mode) -> None:
        if mode == Mode.ARM:
            if self.state == BridgeState.ESTOP:
                self._set(self.state, Reason.ESTOP_LATCHED)
            elif self.state == BridgeState.DISARMED:
                ready = getattr(self.motion, "ready", None)
                if ready is not None and not ready():
                    self._set(self.state, Reason.ROBOT_NOT_READY)
                else:
                    self.damped = False
                    self._set(BridgeState.IDLE, Reason.OK)
        elif mode == Mode.DISARM:
            self._halt(Reason.OK, BridgeState.ESTOP if self.state == BridgeState.ESTOP else BridgeState.DISARMED)
        elif mode == Mode.CLEAR_ESTOP and self.state in (BridgeState.ESTOP, BridgeState.FAULT):
            recover = getattr(self.motion, "recover", None)
            if self.damped and recover is not None:
                log.warning("e-stop cleared after Damp: standing the robot up (RecoveryStand, BalanceStand)")
                self._call(recover)
                self._set(BridgeState.DISARMED, Reason.ROBOT_NOT_READY)
            else:
                self._set(BridgeState.DISARMED, Reason.OK)

    def _motion_command(self, seq: int, body: CmdVel | CmdWaypoint, now: float) -> None:
        if self.state not in ARMED:
            self._set(self.state, Reason.ESTOP_LATCHED if self.state == BridgeState.ESTOP else Reason.NOT_ARMED)
            return
        if body.ref_frame_no:
            t_cap = self._frames.get(body.ref_frame_no)
            if t_cap is None or now - t_cap > self.cfg.frame_max_age_s:
                self._halt(Reason.STALE_FRAME, BridgeState.IDLE)
                return
        self.active_seq, self.last_cmd_rx = seq, now
        if isinstance(body, CmdVel):
            lim = self.cfg.limits
            target = (_clamp(body.vx, lim.vx), _clamp(body.vy, lim.vy), _clamp(body.wz, lim.wz))
            ttl = min(body.ttl_ms / 1000.0, self.cfg.max_ttl_s)
            self._vel_target, self._vel_until, self._goal = target, now + ttl, None
            clamped = target != (body.vx, body.vy, body.wz)
            self._set(BridgeState.VEL, Reason.CLAMPED if clamped else Reason.OK)
            return
        if self._pose is None:
            self._halt(Reason.STALE_POSE, BridgeState.IDLE)
            return
        p = self._pose
        if body.ref == WpRef.BODY:
            gx, gy, gyaw = wp.body_to_odom(p.x, p.y, p.yaw, body.x, body.y, body.yaw)
        else:
            gx, gy, gyaw = body.x, body.y, body.yaw
        lim = self.cfg.limits
        self._goal = wp.Goal(gx, gy, gyaw, bool(body.wp_flags & 1), bool(body.wp_flags & 2),
                             min(body.max_v, lim.vx), min(body.max_w, lim.wz), body.pos_tol, body.yaw_tol)
        self._goal_deadline = now + body.timeout_ms / 1000.0
        self._progress = (now, p.x, p.y, p.yaw)
        self._set(BridgeState.WAYPOINT, Reason.OK)

    # -- the control tick ------------------------------------------------------------------

    def tick(self, now: float) -> None:
        """One control period: check every watchdog, then re-send (or stop) the motion."""
        dt = 1.0 / self.cfg.control_hz if self._last_tick is None else max(0.0, min(0.2, now - self._last_tick))
        self._last_tick = now
        if self.state not in MOVING:
            return
        if now - self.last_rx > self.cfg.ttl_s:
            return self._halt(Reason.TTL_EXPIRED, BridgeState.IDLE)
        if now - self._pose_t > self.cfg.pose_max_age_s:
            return self._halt(Reason.STALE_POSE, BridgeState.IDLE)
        if self.state == BridgeState.VEL:
            if now > self._vel_until:
                return self._halt(Reason.TTL_EXPIRED, BridgeState.IDLE)
            target = self._vel_target
        else:
            assert self._goal is not None and self._pose is not None
            if now > self._goal_deadline:
                return self._halt(Reason.WP_TIMEOUT, BridgeState.IDLE)
            p = self._pose
            # where the body is when this tick's command takes effect: the pose's age plus the
            # actuation delay, dead-reckoned at its own velocity (the sample lags the body)
            lead = max(0.0, now - self._pose_t) + self.cfg.actuation_s
            here = wp.predict(p.x, p.y, p.yaw, p.vx, p.vy, p.yaw_rate, lead)
            target, reached = wp.step(self._goal, *here)
            later = wp.predict(p.x, p.y, p.yaw, p.vx, p.vy, p.yaw_rate, lead + max(dt, 1.0 / self.cfg.control_hz))
            if reached or wp.stop_now(self._goal, here, later):
                return self._halt(Reason.WP_REACHED, BridgeState.IDLE)
            t_ref, x_ref, y_ref, yaw_ref = self._progress
            if math.hypot(p.x - x_ref, p.y - y_ref) > 0.01 or abs(wp.wrap(p.yaw - yaw_ref)) > 0.02:
                self._progress = (now, p.x, p.y, p.yaw)
            elif now - t_ref > self.cfg.blocked_s:
                return self._halt(Reason.BLOCKED, BridgeState.IDLE)
        self._send(self._ramp(target, dt))

    def _ramp(self, target: tuple[float, float, float], dt: float) -> tuple[float, float, float]:
        """Clamp, and limit the rise of each component by the acceleration limits (decreases are immediate)."""
        lim = self.cfg.limits
        out = []
        for cur, tgt, vmax, amax in zip(self.cmd, target, (lim.vx, lim.vy, lim.wz), (lim.ax, lim.ax, lim.awz)):
            tgt = _clamp(tgt, vmax)
            if abs(tgt) > abs(cur) or tgt * cur < 0:
                base = cur if tgt * cur > 0 else 0.0
                step = amax * dt
                tgt = base + max(-step, min(step, tgt - base))
            out.append(tgt)
        return out[0], out[1], out[2]

    # -- outputs ---------------------------------------------------------------------------

    def _send(self, v: tuple[float, float, float]) -> None:
        self.cmd = v
        self._call(self.motion.move, *v)

    def _halt(self, reason: Reason, state: BridgeState) -> None:
        self.cmd = (0.0, 0.0, 0.0)
        self._goal, self._vel_until = None, -math.inf
        self._call(self.motion.stop)
        self._set(state, reason)

    def _call(self, fn, *args) -> None:
        try:
            fn(*args)
        except Exception as exc:  # an SDK error must not kill the bridge; stop is retried next tick
            log.error("motion call %s failed: %s", getattr(fn, "__name__", fn), exc)
            self.state, self.reason, self.changed = BridgeState.FAULT, Reason.SDK_ERROR, True

    def _set(self, state: BridgeState, reason: Reason) -> None:
        if (state, reason) != (self.state, self.reason):
            self.changed = True
        self.state, self.reason = state, reason

    def status(self, now: float, t_last_pose_ns: int = 0, fsm: int = 0, battery: int = 255) -> Status:
        """The STATUS message for the current state."""
        age = now - self.last_cmd_rx
        age_ms = 0xFFFF if not math.isfinite(age) else int(max(0.0, min(age * 1000.0, 0xFFFF)))
        return Status(self.acked_seq & 0xFFFFFFFF, self.active_seq & 0xFFFFFFFF, self.state, self.reason, age_ms, fsm,
                      int(self.cfg.ttl_s * 1000), battery, 0, t_last_pose_ns, *self.cmd)
