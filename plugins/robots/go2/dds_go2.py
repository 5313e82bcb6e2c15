"""A Go2 at the DDS level: the emulator's body behind Unitree's own SDK, over CycloneDDS.

``aecnav robot dds-go2`` runs it as a process. It serves the sport-mode API through
``unitree_sdk2py``'s RPC ``Server`` under the service name ``sport`` (what a real Go2's motion
computer answers) and publishes ``SportModeState_`` on ``rt/sportmodestate`` from
:class:`~aecnav_plugins.robots.go2.emulator.EmulatedRobot`'s physics and house. A bridge in hardware
mode (``aecnav robot bridge --iface lo``) then talks to it through the very ``SportClient`` and
``ChannelSubscriber`` it uses on the robot: only the transport is new, not the body.

The sport state machine follows what owners report of the real robot (research notes, Sec. 1.4;
unitree_sdk2_python issues #17 and #175): ``error_code`` carries the FSM id (1001 damping, 1002 stand
lock after ``StandUp``/``RecoveryStand``, 1013 balance stand); ``Move`` is a no-reply call that a
robot which is not in balance stand ignores (the caller still sees 0); ``BalanceStand`` from
damping fails. Codes a real robot returns for other calls in the wrong state are not documented, so
the emulator returns 0 there unless told otherwise.

Control (one JSON object a line on stdin) tells it to misbehave, for tests of the bridge:
``{"fail": "StopMove", "code": 3104, "count": 2}`` answers the next two StopMove with 3104;
``{"offline": true}`` stops answering and publishing (a robot off the bus);
``{"freeze": true}`` keeps publishing the same sample, stamp included (a hung state publisher);
``{"reset": true}`` puts the body back at the episode's start, standing.
Every call received is one JSON line on stdout (``{"t": <CLOCK_MONOTONIC s>, "api": "Move", ...}``),
so a test measures at the robot when a stop arrived.

``--publish-truth`` adds the EMULATOR-ONLY channel :data:`TRUTH_TOPIC`: the house settings and the
episode, so a bridge started with ``--camera-emulator`` renders the same view for its software D455
and can feed the oracle perception. A real robot has no such topic.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from typing import Any

TRUTH_TOPIC = "aecnav/emulator_only/scenario"
"""EMULATOR ONLY: JSON (std_msgs String_) with the house settings, scene, goal and collision count."""
FSM_DAMPING, FSM_STAND_LOCK, FSM_BALANCE_STAND = 1001, 1002, 1013
MODE_BALANCE, MODE_LOCOMOTION, MODE_JOINT_LOCK, MODE_DAMPING = 1, 3, 6, 7
STAND_HEIGHT_M, DAMPED_HEIGHT_M = 0.32, 0.08
API_NAMES = {1001: "Damp", 1002: "BalanceStand", 1003: "StopMove", 1004: "StandUp", 1006: "RecoveryStand", 1008: "Move"}


def sdk() -> Any:
    """The SDK modules this needs, or a one-line BackendUnavailable naming the install."""
    from aecnav_plugins.robots.go2.hardware import _require

    how = "install unitree_sdk2py from its git repository"
    return (_require("unitree_sdk2py.core.channel", how), _require("unitree_sdk2py.rpc.server", how),
            _require("unitree_sdk2py.idl.default", how), _require("unitree_sdk2py.idl.unitree_go.msg.dds_", how),
            _require("unitree_sdk2py.idl.std_msgs.msg.dds_", how))


class DdsGo2:
    """The emulated body served on DDS domain ``domain`` of interface ``iface`` (loopback: "lo")."""

    def __init__(self, robot: Any, domain: int = 0, iface: str | None = "lo", state_hz: float = 500.0,
                 publish_truth: bool = False, log=None):
        channel, server, default, go_idl, std_idl = sdk()
        self.robot = robot
        self._default, self._std = default, std_idl
        self.state_hz = float(state_hz)
        self.publish_truth = publish_truth
        self._log = log or (lambda event: print(json.dumps(event), flush=True))
        self._lock = threading.Lock()
        self.fsm, self.mode, self.body_height = FSM_BALANCE_STAND, MODE_BALANCE, STAND_HEIGHT_M
        self.failures: dict[str, list[int]] = {}
        self.offline = self.frozen = False
        self._frozen_msg: Any = None
        self._stop = threading.Event()
        channel.ChannelFactoryInitialize(int(domain), iface) if iface else channel.ChannelFactoryInitialize(int(domain))
        outer = self

        class _Server(server.Server):
            def _SendResponse(self, response):  # a robot off the bus answers nothing: the client times out
                if not outer.offline:
                    super()._SendResponse(response)

        self.server = _Server("sport")
        self.server._SetApiVersion("1.0.0.1")
        for api_id, name in API_NAMES.items():
            self.server._RegistHandler(api_id, self._handler(name), False)
        self.server.Start(False)
        self._pub = channel.ChannelPublisher("rt/sportmodestate", go_idl.SportModeState_)
        self._pub.Init()
        self._truth_pub = None
        if publish_truth:
            self._truth_pub = channel.ChannelPublisher(TRUTH_TOPIC, std_idl.String_)
            self._truth_pub.Init()
        self._thread = threading.Thread(target=self._publish, name="dds-go2-state", daemon=True)

    # -- the sport service ------------------------------------------------------------------

    def _handler(self, name: str):
        def handle(parameter: str) -> tuple[int, str]:
            event: dict[str, Any] = {"t": time.monotonic(), "api": name}
            if name == "Move":
                p = json.loads(parameter or "{}")
                event.update(x=float(p.get("x", 0.0)), y=float(p.get("y", 0.0)), z=float(p.get("z", 0.0)))
            code = self._call(name, event)
            event["code"] = code
            self._log(event)
            return code, ""

        return handle

    def _call(self, name: str, event: dict[str, Any]) -> int:
        with self._lock:
            queued = self.failures.get(name)
            if queued:
                return queued.pop(0)  # told to fail: the robot refuses, nothing happens
            if name == "Move":
                if self.fsm != FSM_BALANCE_STAND:
                    event["ignored"] = True  # a lying or locked robot ignores Move (the caller saw 0)
                    return 0
                self.robot.move(event["x"], event["y"], event["z"])
            elif name == "StopMove":
                self.robot.stop()
            elif name == "Damp":
                self.robot.damp()
                self.fsm, self.mode, self.body_height = FSM_DAMPING, MODE_DAMPING, DAMPED_HEIGHT_M
            elif name in ("StandUp", "RecoveryStand"):
                self.robot.stop()
                self.robot.undamp()
                self.fsm, self.mode, self.body_height = FSM_STAND_LOCK, MODE_JOINT_LOCK, STAND_HEIGHT_M
            elif name == "BalanceStand":
                if self.fsm == FSM_DAMPING:
                    return 3202  # cannot balance a robot lying damped (RecoveryStand first)
                self.fsm, self.mode = FSM_BALANCE_STAND, MODE_BALANCE
            return 0

    def control(self, line: str) -> None:
        """Apply one control line (JSON); a bad line is reported on stdout, never fatal."""
        try:
            c = json.loads(line)
            with self._lock:
                if "fail" in c:
                    self.failures.setdefault(str(c["fail"]), []).extend([int(c.get("code", 3104))] * int(c.get("count", 1)))
                if "offline" in c:
                    self.offline = bool(c["offline"])
                if "freeze" in c:
                    self.frozen, self._frozen_msg = bool(c["freeze"]), None
                if c.get("reset"):  # back to the episode's start, standing (a test's rerun)
                    self.robot.set_goal(self.robot.goal)
                    self.robot.undamp()
                    self.fsm, self.mode, self.body_height = FSM_BALANCE_STAND, MODE_BALANCE, STAND_HEIGHT_M
            self._log({"t": time.monotonic(), "control": c})
        except (ValueError, TypeError, KeyError) as exc:
            self._log({"t": time.monotonic(), "bad_control": line.strip()[:200], "error": str(exc)})

    # -- rt/sportmodestate ------------------------------------------------------------------

    def state_message(self) -> Any:
        """The SportModeState_ of the body now (odometry frame = the house frame)."""
        pose, _ = self.robot.pose()
        msg = self._default.unitree_go_msg_dds__SportModeState_()
        t = time.time_ns()
        msg.stamp.sec, msg.stamp.nanosec = t // 1_000_000_000, t % 1_000_000_000
        with self._lock:
            moving = any(abs(v) > 1e-9 for v in self.robot.commanded())
            msg.error_code, msg.body_height = self.fsm, float(self.body_height)
            msg.mode = MODE_LOCOMOTION if moving and self.fsm == FSM_BALANCE_STAND else self.mode
        msg.position = [float(pose.x), float(pose.y), float(self.body_height)]
        msg.velocity = [float(pose.vx), float(pose.vy), 0.0]
        msg.yaw_speed = float(pose.yaw_rate)
        msg.imu_state.quaternion = [float(pose.qw), float(pose.qx), float(pose.qy), float(pose.qz)]
        msg.imu_state.rpy = [0.0, 0.0, float(pose.yaw)]
        return msg

    def scenario(self) -> dict[str, Any]:
        """EMULATOR ONLY: what a bridge needs to render the same view (settings, scene, goal)."""
        r = self.robot
        return {"emulator_only": True, "settings": r.world.settings.model_dump(mode="json"), "goal": r.goal,
                "scene_id": r.episode.scene_id, "episode_id": r.episode.episode_id, "collisions": int(r.collisions),
                "categories": r.categories()}

    def _publish(self) -> None:
        period = 1.0 / self.state_hz
        nxt = time.monotonic()
        last_truth = 0.0
        while not self._stop.is_set():
            if not self.offline:
                msg = self._frozen_msg if self.frozen and self._frozen_msg is not None else self.state_message()
                if self.frozen:
                    self._frozen_msg = msg
                self._pub.Write(msg)
                now = time.monotonic()
                if self._truth_pub is not None and now - last_truth >= 0.2:
                    last_truth = now
                    self._truth_pub.Write(self._std.String_(json.dumps(self.scenario())))
            nxt += period
            delay = nxt - time.monotonic()
            if delay < -0.5:
                nxt = time.monotonic()  # far behind on a loaded machine: no burst
            self._stop.wait(max(0.0, delay))

    def start(self) -> "DdsGo2":
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


def serve(robot: Any, domain: int, iface: str | None, state_hz: float, publish_truth: bool,
          duration_s: float = math.inf) -> None:
    """Run until stdin closes, SIGTERM, or ``duration_s``; stdin lines are control commands."""
    go2 = DdsGo2(robot, domain, iface, state_hz, publish_truth).start()
    done = threading.Event()

    def read_stdin() -> None:
        for line in sys.stdin:
            if line.strip():
                go2.control(line)
        done.set()

    threading.Thread(target=read_stdin, name="dds-go2-control", daemon=True).start()
    pose, _ = robot.pose()
    go2._log({"t": time.monotonic(), "ready": True, "domain": domain, "iface": iface, "goal": robot.goal,
              "x": round(float(pose.x), 3), "y": round(float(pose.y), 3)})
    try:
        done.wait(None if math.isinf(duration_s) else duration_s)
    finally:
        go2.close()
        robot.close()


def truth_reader(channel: Any, std_idl: Any) -> tuple[Any, dict[str, Any]]:
    """Subscribe to :data:`TRUTH_TOPIC`; returns (subscriber, dict holding the newest scenario under "latest")."""
    box: dict[str, Any] = {"latest": None, "t": -math.inf}

    def on(msg: Any) -> None:
        try:
            box["latest"], box["t"] = json.loads(msg.data), time.monotonic()
        except ValueError:
            pass

    sub = channel.ChannelSubscriber(TRUTH_TOPIC, std_idl.String_)
    sub.Init(on, 4)
    return sub, box

