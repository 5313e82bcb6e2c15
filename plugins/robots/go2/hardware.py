"""Adapters for the real robot side: the Unitree Go2 sport mode (the D455 is in ``realsense.py``).

``pyrealsense2`` and ``unitree_sdk2py`` are optional and imported only when an adapter is built,
on the robot's dock computer (docs/robot.md says how to install them). The calls follow the public
examples: librealsense ``align-depth2color.py`` and unitree_sdk2_python ``go2_sport_client.py`` /
``SportModeState_`` subscribers (research/go2.md Sec. 1 and 3). Everything else of the bridge is
hardware-free, so these stay small.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from typing import Any

import numpy as np

from aecnav_cli.errors import BackendUnavailable
from aecnav_plugins.robots.go2.protocol import Pose

log = logging.getLogger("aecnav.robot.bridge")


def _require(module: str, how: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise BackendUnavailable(f"the real bridge needs {module} ({exc}); {how} (docs/robot.md), or run --emulate") from None


class UnitreeSport:
    """Go2 sport-mode motion (``SportClient``) and odometry (``rt/sportmodestate``) over CycloneDDS.

    Motion calls run on one worker thread in order: ``move`` never blocks the bridge, a pending
    ``move`` is dropped when a newer one or a stop arrives, and a stop always runs ``Move(0, 0, 0)``
    (non-blocking) before ``StopMove()`` (blocking RPC) so no in-flight Move lands after it.

    The SDK's calls return an error code and never raise (unitree_sdk2_python ``sport_client.py``),
    so every code is read: a failed call is logged with its code and kept for :meth:`faults` (the
    bridge turns it into a STATUS reason); StopMove and Damp, which are safe to repeat, are retried;
    a StopMove the robot keeps refusing escalates to Damp. :meth:`recover` stands a damped robot up
    (RecoveryStand, then BalanceStand). ``fsm`` (the FSM id in ``error_code``) and ``body_height``
    come from the robot's state; a sample whose stamp did not advance (a frozen publisher) does not
    refresh the pose's age, so a frozen or silent robot trips the bridge's stale-pose stop.
    """

    STOP_TRIES = 2
    DAMP_TRIES = 3
    STAND_TRIES = 2
    NOT_READY_FSM = (1001, 1002)
    """Damping, and the stand lock after StandUp/RecoveryStand: the robot ignores Move in both."""

    def __init__(self, interface: str | None = None, topic: str = "rt/sportmodestate", sdk: Any = None,
                 domain: int = 0, timeout_s: float = 1.0):
        if sdk is None:
            how = "install unitree_sdk2py from its git repository"
            sdk = (_require("unitree_sdk2py.core.channel", how), _require("unitree_sdk2py.go2.sport.sport_client", how),
                   _require("unitree_sdk2py.idl.unitree_go.msg.dds_", how))
        channel, sport, idl = sdk
        self.channel = channel
        channel.ChannelFactoryInitialize(domain, interface) if interface else channel.ChannelFactoryInitialize(domain)
        self.client = sport.SportClient()
        self.client.SetTimeout(float(timeout_s))
        self.client.Init()
        self._pose: tuple[Pose, float] | None = None
        self._stamp: tuple[int, int] | None = None
        self.fsm = 0
        self.body_height = 0.0
        self.mode = 0
        self._lock = threading.Lock()
        self._sub = channel.ChannelSubscriber(topic, idl.SportModeState_)
        self._sub.Init(self._on_state, 10)
        self._jobs: collections.deque = collections.deque()
        self._move: tuple | None = None
        self._faults: collections.deque = collections.deque(maxlen=32)
        self.calls = 0
        self.recovering = False
        self._wake = threading.Condition(self._lock)
        self._closed = False
        self._worker = threading.Thread(target=self._run, name="go2-motion", daemon=True)
        self._worker.start()

    # odometry
    def _on_state(self, msg: Any) -> None:
        q = msg.imu_state.quaternion  # w, x, y, z
        pose = Pose(float(msg.position[0]), float(msg.position[1]), float(msg.position[2]), float(q[0]), float(q[1]),
                    float(q[2]), float(q[3]), float(msg.velocity[0]), float(msg.velocity[1]), float(msg.velocity[2]),
                    float(msg.yaw_speed))
        stamp = (int(msg.stamp.sec), int(msg.stamp.nanosec)) if hasattr(msg, "stamp") else (0, 0)
        with self._lock:
            self.fsm, self.body_height, self.mode = int(msg.error_code), float(msg.body_height), int(msg.mode)
            if stamp != (0, 0) and stamp == self._stamp:
                return  # the same sample again: the robot's state is frozen, the pose grows stale
            self._stamp = stamp
            self._pose = (pose, time.monotonic())  # stamped on receipt: host clock

    def pose(self) -> tuple[Pose, float] | None:
        with self._lock:
            return self._pose

    def ready(self) -> bool:
        """The robot stands in balance and answers: it may be armed (never while damped or locked)."""
        with self._lock:
            return self._pose is not None and not self.recovering and self.fsm not in self.NOT_READY_FSM

    # motion
    def move(self, vx: float, vy: float, wz: float) -> None:
        with self._wake:
            if any(j[0] in ("stop", "damp") for j in self._jobs):
                return  # a stop in the queue wins over a later move from the same tick
            self._move = ("move", float(vx), float(vy), float(wz))
            self._wake.notify()

    def stop(self) -> None:
        self._post(("stop",))

    def damp(self) -> None:
        self._post(("damp",))

    def recover(self) -> None:
        """Stand a damped robot up: RecoveryStand, then BalanceStand (``ready`` says when it is done)."""
        with self._lock:
            self.recovering = True
        self._post(("recover",))

    def faults(self) -> list[dict[str, Any]]:
        """The motion calls that failed since the last call (oldest first), for the bridge's STATUS."""
        with self._lock:
            out = list(self._faults)
            self._faults.clear()
        return out

    def _post(self, job: tuple) -> None:
        with self._wake:
            self._move = None
            if not self._jobs or self._jobs[-1] != job:
                self._jobs.append(job)
            while len(self._jobs) > 8:
                self._jobs.popleft()
            self._wake.notify()

    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._jobs and self._move is None and not self._closed:
                    self._wake.wait()
                if self._closed:
                    return
                if self._jobs:
                    job = self._jobs.popleft()
                else:
                    job, self._move = self._move, None
            try:
                self._do(job)
            except Exception as exc:  # the SDK raised after all (a DDS error): the same as a failed call
                self._fault(job[0], -1, f"raised {exc}")

    def _sdk(self, name: str, *args: Any, tries: int = 1) -> int:
        """Call SportClient.<name> up to ``tries`` times until it returns 0; the last code."""
        code = -1
        for attempt in range(tries):
            code = int(getattr(self.client, name)(*args) or 0)
            self.calls += 1
            if code == 0:
                return 0
            log.warning("SportClient.%s returned %d (attempt %d of %d)", name, code, attempt + 1, tries)
        return code

    def _fault(self, api: str, code: int, outcome: str) -> None:
        log.error("robot: %s failed with code %d; %s", api, code, outcome)
        with self._lock:
            self._faults.append({"api": api, "code": int(code), "outcome": outcome})

    def _do(self, job: tuple) -> None:
        kind = job[0]
        if kind == "move":
            code = self._sdk("Move", job[1], job[2], job[3])
            if code:  # not retried: the next control tick sends a newer velocity (or a stop)
                self._fault("Move", code, "stopping")
            return
        if kind in ("stop", "damp"):
            moved = self._sdk("Move", 0.0, 0.0, 0.0)
            if kind == "stop":
                code = self._sdk("StopMove", tries=self.STOP_TRIES)
                if code == 0:
                    return
                damp = self._sdk("Damp", tries=self.DAMP_TRIES)  # the robot would not stop: the hard stop
                self._fault("StopMove", code, "damped" if damp == 0 else f"Damp failed too ({damp})")
                return
            code = self._sdk("Damp", tries=self.DAMP_TRIES)
            if code:
                self._fault("Damp", code, f"Move(0,0,0) {'sent' if moved == 0 else 'failed'}; use the remote")
            return
        if kind == "recover":
            code = self._sdk("RecoveryStand", tries=self.STAND_TRIES)
            api = "RecoveryStand"
            if code == 0:
                code, api = self._sdk("BalanceStand", tries=self.STAND_TRIES), "BalanceStand"
            with self._lock:
                self.recovering = False
            if code:
                self._fault(api, code, "still down")

    def close(self) -> None:
        with self._wake:
            self._jobs.clear()
            self._move, self._closed = None, True
            self._wake.notify()
        self._worker.join(timeout=3.0)
        try:
            self.client.Move(0.0, 0.0, 0.0)
            self.client.StopMove()
        except Exception:
            pass


class HardwareRobot:
    """The real robot for the bridge: a camera adapter, a sport-mode adapter and the camera mount.

    ``feed`` (an ``EmulatorFeed``, tests and bring-up only) makes it the DDS-level Go2 seen through
    these same adapters: ``emulated`` is then True and frames carry the emulator's ground truth."""

    def __init__(self, camera: Any, sport: Any, base_from_camera: np.ndarray, feed: Any = None):
        self.cam, self.sport, self.feed = camera, sport, feed
        self.camera = camera.camera
        self._T = base_from_camera
        self.emulated = feed is not None
        self.goal = feed.goal if feed is not None else None

    @property
    def fsm(self) -> int:
        """The robot's FSM id (SportModeState ``error_code``)."""
        return int(getattr(self.sport, "fsm", 0) or 0)

    @property
    def body_height(self) -> float:
        return float(getattr(self.sport, "body_height", 0.0) or 0.0)

    def categories(self) -> list[str]:
        return self.feed.categories() if self.feed is not None else []

    def ready(self) -> bool:
        ready = getattr(self.sport, "ready", None)
        return True if ready is None else bool(ready())

    def recover(self) -> None:
        recover = getattr(self.sport, "recover", None)
        if recover is not None:
            recover()

    def faults(self) -> list[dict[str, Any]]:
        faults = getattr(self.sport, "faults", None)
        return faults() if faults is not None else []

    def move(self, vx: float, vy: float, wz: float) -> None:
        self.sport.move(vx, vy, wz)

    def stop(self) -> None:
        self.sport.stop()

    def damp(self) -> None:
        self.sport.damp()

    def pose(self):
        return self.sport.pose()

    def capture(self):
        return self.cam.latest()

    def base_from_camera(self) -> np.ndarray:
        return self._T

    def close(self) -> None:
        for part in (self.sport, self.cam, self.feed):
            try:
                if part is not None:
                    part.close()
            except Exception:
                pass


def __getattr__(name: str) -> Any:  # the D455 adapter moved to realsense.py; keep the old import working
    if name == "RealSenseCamera":
        from aecnav_plugins.robots.go2.realsense import RealSenseCamera

        return RealSenseCamera
    raise AttributeError(name)
