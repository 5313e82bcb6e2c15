"""Go2World: the ``go2`` robot backend, a World to the one shared AECNav loop.

The loop does not learn that it drives a robot: ``reset`` connects and arms, returns the first
fresh frame, and fixes the episode frame at the robot's pose there (x forward, y left, z up, origin
on the floor); ``act`` turns each discrete action into a body-relative waypoint (MOVE_FORWARD =
``forward_m`` ahead, TURN_* = ``turn_deg`` in place), waits until the bridge reports it reached,
timed out or stopped, and returns the first frame captured after that. STOP is a soft stop.

Frames: the bridge's pose is the robot base (on the floor under the body) in its odometry frame;
``pose_world_from_cam = episode_from_odom @ odom_from_base(x, y, yaw) @ base_from_camera`` (HELLO's
``T_base_camera``). Roll and pitch of the body are ignored: the maps assume a level camera.

``metrics()`` is empty of success for a real robot (no ground truth); with the emulator's truth it
scores the stop like the simulator (``success``, ``distance_to_goal``).
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np

from aecnav_cli.datasets.frames import planar_pose
from aecnav_cli.errors import AecnavError
from aecnav_cli.kinds import Action, CameraIntrinsics, Command, EpisodeSpec, Observation, Robot, Truth, VelocityCommand
from aecnav_plugins.robots.go2 import protocol as P
from aecnav_plugins.robots.go2.client import LinkClient
from aecnav_plugins.robots.go2.images import decode_color, decode_depth
from aecnav_plugins.robots.go2.settings import Go2Settings

FRAME_WAIT_S = 2.0
"""How long a step waits for a frame captured after its motion ended (seconds). The episode's first
frame may wait ``connect_timeout_s``: a camera that has just started (or an emulator building its
house) takes longer to send its first one."""
SETTLE_S = 1.0
"""After a motion, frames whose pose still moves are passed over for up to this long (seconds)."""
REST_MPS, REST_RADPS = 0.02, 0.05
"""A pose whose speed and yaw rate are below these is at rest (a standing Go2's odometry noise is smaller)."""


class Go2World(Robot):
    """A Unitree Go2 behind ``aecnav robot bridge`` (or its emulator)."""

    is_simulator = False

    def __init__(self, settings: Go2Settings | None = None):
        self.settings = settings or Go2Settings()
        self.client: LinkClient | None = None
        self.hello: dict[str, Any] = {}
        self._ep_from_odom = np.eye(4)
        self._base_cam = np.eye(4)
        self._t0_ns = 0
        self._last: tuple[P.Frame, Observation] | None = None
        self._stopped = False
        self._steps = 0
        self._path = 0.0
        self._last_xy: np.ndarray | None = None
        self._truth_info: dict[str, Any] | None = None
        self._collided_moves = 0
        self._last_status: P.Status | None = None
        self._grid_yaw: float | None = None
        """Odometry heading the turns aim at: the start heading plus whole turns (``_grid_turn``)."""
        self.act_ms: list[tuple[float, float]] = []
        """Per ``act``: (ms the robot took to execute the action, ms from its end to the next frame, decoded)."""

    # -- World ----------------------------------------------------------------------------

    def episodes(self) -> list[EpisodeSpec]:
        s = self.settings
        return [EpisodeSpec(f"go2-{s.target}", "go2", s.target, (0.0, 0.0, 0.0), 0.0, {"url": s.url})]

    def connect(self) -> dict[str, Any]:
        """Start the link (once) and wait for a session; returns the bridge's HELLO."""
        s = self.settings
        if self.client is None:
            token = os.environ.get(s.token_env) or None
            hello = {"frame_hz": 10, "color": s.color, "depth": "raw" if s.depth == "raw" else "png16",
                     "truth": s.truth, "goal": s.target}
            self.client = LinkClient(s.url, token, hello=hello, max_frame_age_s=s.max_frame_age_s, cafile=s.cafile,
                                     insecure_tls=s.insecure_tls).start()
        self.hello = self.client.wait_connected(s.connect_timeout_s)
        self._base_cam = np.asarray(self.hello.get("T_base_camera", np.eye(4)), float).reshape(4, 4)
        if s.truth and not self.hello.get("emulated"):
            raise AecnavError("robot.truth is for the emulator only; this bridge is real hardware (drop --set robot.truth)")
        return self.hello

    def reset(self, episode: EpisodeSpec, seed: int) -> Observation:
        self.connect()
        self._arm()
        self._stopped, self._steps, self._path, self._last_xy = False, 0, 0.0, None
        self._collided_moves = 0
        frame = self._settled_frame(time.time_ns(), max(FRAME_WAIT_S, self.settings.connect_timeout_s))
        x, y, yaw = frame.pose.x, frame.pose.y, frame.pose.yaw
        self._ep_from_odom = np.linalg.inv(planar_pose(x, y, 0.0, yaw))
        self._grid_yaw = yaw
        self._t0_ns = self.client.to_local_ns(frame.t_capture_ns)
        return self._observe(frame)

    def act(self, command: Command) -> Observation:
        before = self._blocked_physics_steps()
        obs = self._act(command)
        after = self._blocked_physics_steps()
        if before is not None and after is not None and after > before:
            self._collided_moves += 1  # the emulator counts blocked 20 ms physics steps; a result counts moves
        return obs

    def _blocked_physics_steps(self) -> int | None:
        """The emulator's running count of blocked physics steps (ground truth; None on real hardware)."""
        value = (self._truth_info or {}).get("collisions")
        return None if value is None else int(value)

    def _act(self, command: Command) -> Observation:
        if self.client is None:
            raise RuntimeError("act() before reset(): start an episode first")
        if self._stopped:
            return self._last[1] if self._last else self._observe(self._fresh_frame(0))
        self._steps += 1
        if isinstance(command, VelocityCommand):
            t0 = time.perf_counter()
            done_ns = self._run_velocity(command)
            t1 = time.perf_counter()
            obs = self._observe(self._settled_frame(done_ns))
            self.act_ms.append(((t1 - t0) * 1e3, (time.perf_counter() - t1) * 1e3))
            return obs
        action = Action(int(command))
        if action == Action.STOP:
            sent_ns = time.time_ns()
            self.stop_robot()
            self._stopped = True
            done_ns = time.time_ns()
            frame = self._settled_frame(done_ns)
            obs = self._observe(frame)
            self._log_step("STOP", (0.0, 0.0, 0.0), sent_ns, done_ns, frame)
            return obs
        s = self.settings
        if action == Action.MOVE_FORWARD:
            wp = (s.forward_m, 0.0, 0.0)
        else:
            wp = (0.0, 0.0, self._grid_turn(math.radians(s.turn_deg) * (1.0 if action == Action.TURN_LEFT else -1.0)))
        t0 = time.perf_counter()
        sent_ns = time.time_ns()
        done_ns = self._run_waypoint(*wp)
        t1 = time.perf_counter()
        frame = self._settled_frame(done_ns)
        obs = self._observe(frame)
        self.act_ms.append(((t1 - t0) * 1e3, (time.perf_counter() - t1) * 1e3))
        self._log_step(action.name, wp, sent_ns, done_ns, frame)
        return obs

    def _grid_turn(self, turn_rad: float) -> float:
        """The body-relative turn that ends on the episode's heading grid (the start heading plus whole
        turns, as a simulator's turns do): a turn that ended a little short or long is not carried into
        the next, so the agent's headings stay where its planner expects them. A heading far off the
        grid (a push, a bump) starts a new grid there."""
        yaw = self._last[0].pose.yaw if self._last else 0.0
        if self._grid_yaw is None or abs(wrap_rad(self._grid_yaw - yaw)) > abs(turn_rad) / 3.0:
            self._grid_yaw = yaw
        self._grid_yaw = wrap_rad(self._grid_yaw + turn_rad)
        return wrap_rad(self._grid_yaw - yaw)

    def _log_step(self, action: str, wp: tuple, sent_ns: int, done_ns: int, f: P.Frame) -> None:
        """One JSON line of ``step_log`` (diagnostics): what was commanded, how it ended, what came back."""
        if not self.settings.step_log:
            return
        import json

        c, st, state = self.client, self._last_status, self.client.state
        loc = c.to_local_ns
        row = {"step": self._steps, "action": action, "wp": [round(v, 4) for v in wp], "t_sent_ns": sent_ns, "t_done_ns": done_ns,
               "status": None if st is None else [st.state.name, st.reason.name], "frame_no": f.frame_no,
               "t_capture_ns": loc(f.t_capture_ns), "t_pose_ns": loc(f.t_pose_ns),
               "frame_pose": [round(f.pose.x, 4), round(f.pose.y, 4), round(f.pose.yaw, 4)],
               "frame_velocity": [round(f.pose.vx, 4), round(f.pose.vy, 4), round(f.pose.yaw_rate, 4)],
               "state_pose": None if state is None else [round(state.pose.x, 4), round(state.pose.y, 4), round(state.pose.yaw, 4)],
               "t_state_pose_ns": None if state is None else loc(state.t_pose_ns),
               "distance_to_goal_m": (self._truth_info or {}).get("distance_to_goal_m")}
        with open(self.settings.step_log, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")

    def metrics(self) -> dict[str, Any]:
        out: dict[str, Any] = {"stopped": self._stopped, "steps": self._steps, "path_length": round(self._path, 4)}
        if self.client is not None:
            h = self.client.health
            out["link"] = {"reconnects": h.reconnects, "stale_dropped": h.stale_dropped, "frames": h.frames,
                           "rtt_ms": h.rtt_ms}
        info = self._truth_info
        if info is not None and info.get("distance_to_goal_m") is not None:  # the emulator's ground truth
            d = float(info["distance_to_goal_m"])
            out.update(distance_to_goal=d, success=bool(self._stopped and d < float(info["success_distance_m"])),
                       collisions=self._collided_moves)  # moves that hit something, as a simulator counts them
        return out

    def close(self) -> None:
        if self.client is not None:
            try:
                self.stop_robot(timeout_s=0.5)
            except Exception:
                pass
            self.client.close()
            self.client = None

    # -- robot control --------------------------------------------------------------------

    def stop_robot(self, timeout_s: float = 1.0) -> bool:
        """Soft stop; True once the bridge confirms it commands zero velocity."""
        c = self.client
        if c is None or not c.health.connected:
            return False  # no link: the bridge stops by itself on the drop (and by TTL)
        c.send(P.CmdStop(P.StopLevel.SOFT))
        return c.wait_status(lambda st: st.state not in (P.BridgeState.VEL, P.BridgeState.WAYPOINT)
                             and st.cmd_vx == 0.0 and st.cmd_wz == 0.0, timeout_s) is not None

    def health(self) -> dict[str, Any]:
        if self.client is None:
            return {}
        h = self.client.health
        return {k: v for k, v in vars(h).items() if k != "rtts_ms"}

    def _run_velocity(self, cmd: VelocityCommand) -> int:
        """Hold ``cmd`` for its duration: CMD_VEL re-sent every 100 ms with a 300 ms TTL, then a soft stop."""
        c = self.client
        if not c.health.connected:
            self.connect()
            self._arm()
        end = time.monotonic() + cmd.duration_s
        while time.monotonic() < end:
            c.send(P.CmdVel(cmd.vx_mps, cmd.vy_mps, cmd.wz_radps, 300, 0, c.frame.frame_no if c.frame is not None else 0))
            time.sleep(max(0.0, min(0.1, end - time.monotonic())))
        self.stop_robot()
        return time.time_ns()

    def _send_resuming(self, make: Any) -> int:
        """Send ``make()``; when the link just dropped, wait for the new session, arm it and send again."""
        try:
            return self.client.send(make())
        except AecnavError:
            self.connect()
            self._arm()
            return self.client.send(make())

    def _arm(self) -> None:
        c = self.client
        c.send(P.CmdMode(P.Mode.ARM))
        st = c.wait_status(lambda st: st.state in (P.BridgeState.IDLE, P.BridgeState.ESTOP, P.BridgeState.FAULT), 3.0)
        if st is None:
            raise AecnavError("the bridge did not arm within 3 s; check its log")
        if st.state == P.BridgeState.ESTOP:
            raise AecnavError("the robot's e-stop is latched; clear it on purpose (aecnav robot go2 --clear-estop) and retry")
        if st.state == P.BridgeState.FAULT:
            raise AecnavError("the bridge reports an SDK fault; check the robot and the bridge's log")

    def _run_waypoint(self, dx: float, dy: float, dyaw: float) -> int:
        """Send one body-relative waypoint, wait for its end; returns the end time (workstation ns)."""
        s, c = self.settings, self.client
        if not c.health.connected:
            self.connect()  # a reconnect finds the robot disarmed: arm again, the lost step counts as done
            self._arm()
        est = abs(dx) / s.max_v + abs(dyaw) / s.max_w
        timeout_ms = int(min(600_000, 1000 * (1.0 + 3.0 * est)))
        seq = self._send_resuming(lambda: P.CmdWaypoint(dx, dy, dyaw, P.WpRef.BODY, 1, s.max_v, s.max_w, s.pos_tol, s.yaw_tol,
                                                        timeout_ms, c.frame.frame_no if c.frame is not None else 0))
        st = c.wait_status(lambda st: st.acked_seq >= seq and not (st.active_seq == seq and st.state == P.BridgeState.WAYPOINT),
                           min(s.step_timeout_s, timeout_ms / 1000.0 + 1.0))
        self._last_status = st
        if st is None:
            self.stop_robot()
        elif st.reason in (P.Reason.NOT_ARMED, P.Reason.LINK_LOST) and c.health.connected:
            self._arm()
        elif st.state == P.BridgeState.ESTOP:
            raise AecnavError("the robot's e-stop was triggered; the run ends here")
        return time.time_ns()

    # -- frames ---------------------------------------------------------------------------

    def _settled_frame(self, after_ns: int, wait_s: float = FRAME_WAIT_S) -> P.Frame:
        """The first frame captured after ``after_ns`` whose pose is at rest (or the newest one after
        ``SETTLE_S``): a stop reaches the motors after the bridge reports the motion's end, and a
        decision (a STOP check above all) made on a frame of a robot still turning acts on a pose the
        robot has left by the time the next action starts."""
        f = self._fresh_frame(after_ns, wait_s)
        deadline = time.monotonic() + SETTLE_S
        while not _at_rest(f.pose) and time.monotonic() < deadline:
            nxt = self.client.wait_frame(self.client.to_local_ns(f.t_capture_ns), max(0.0, deadline - time.monotonic()))
            if nxt is None:
                break
            f = nxt
        return f

    def _fresh_frame(self, after_ns: int, wait_s: float = FRAME_WAIT_S) -> P.Frame:
        c = self.client
        f = c.wait_frame(after_ns, wait_s)
        if f is None and not c.health.connected:  # the link dropped: the bridge stopped the robot; resume
            self.connect()
            self._arm()
            f = c.wait_frame(after_ns, wait_s)
        if f is None:
            h = c.health
            raise AecnavError(f"no fresh frame from the robot within {wait_s:.0f} s (link "
                              f"{'up' if h.connected else 'down'}, {h.stale_dropped} stale frames dropped)")
        return f

    def _observe(self, f: P.Frame) -> Observation:
        rgb = decode_color(f.color, f.color_enc, f.width, f.height)
        depth = decode_depth(f.depth, f.depth_enc, f.width, f.height).astype(np.float32) * np.float32(f.depth_scale)
        cam_hello = self.hello.get("camera", {})
        cam = CameraIntrinsics(f.width, f.height, f.fx, f.fy, f.cx, f.cy, float(cam_hello.get("depth_min_m", 0.3)),
                               float(f.depth_max_m))
        depth[(depth < cam.depth_min_m) | (depth > cam.depth_max_m + 1e-3)] = 0.0
        depth = np.minimum(depth, np.float32(cam.depth_max_m))
        T = self._ep_from_odom @ planar_pose(f.pose.x, f.pose.y, 0.0, f.pose.yaw) @ self._base_cam
        xy = T[:2, 3]
        if self._last_xy is not None:
            self._path += float(np.linalg.norm(xy - self._last_xy))
        self._last_xy = xy.copy()
        stamp = (self.client.to_local_ns(f.t_capture_ns) - self._t0_ns) / 1e9 if self._t0_ns else 0.0
        obs = Observation(rgb, depth, cam, T, stamp, self._truth(f))
        self._last = (f, obs)
        return obs

    def _truth(self, f: P.Frame) -> Truth | None:
        """EMULATOR ONLY: the ground truth sent with frame ``f`` (the oracle perception reads it)."""
        if not self.settings.truth:
            return None
        deadline = time.monotonic() + 1.0
        t = self.client.truth.get(f.frame_no)
        while t is None and time.monotonic() < deadline:  # TRUTH follows its FRAME on the same link
            time.sleep(0.005)
            t = self.client.truth.get(f.frame_no)
        if t is None or (t.width, t.height) != (f.width, f.height):
            raise AecnavError(f"the emulator sent no ground truth for frame {f.frame_no}")
        n = t.width * t.height
        ids = np.frombuffer(P.unpack_array(t.instance_ids, 4 * n, "TRUTH ids"), "<i4").reshape(t.height, t.width)
        rooms = np.frombuffer(P.unpack_array(t.room_ids, 2 * n, "TRUTH rooms"), "<i2").reshape(t.height, t.width)
        info = t.info
        self._truth_info = info
        extra = {"room_ids": rooms.astype(np.int16), "room_types": {int(k): v for k, v in info.get("room_types", {}).items()},
                 "room_id": info.get("room_id"), "goal_instance_ids": list(info.get("goal_instance_ids", []))}
        return Truth(ids.astype(np.int32), {int(k): v for k, v in info.get("categories", {}).items()}, extra)


def _at_rest(pose: P.Pose) -> bool:
    return math.hypot(pose.vx, pose.vy) < REST_MPS and abs(pose.yaw_rate) < REST_RADPS


def wrap_rad(a: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))
