"""The Go2 emulator: a robot in a procedural house, behind the same adapters as the real one.

Like lerobot's ``MockRobot``, this is a real backend, not a test fake: ``aecnav robot bridge
--emulate`` serves it over the real protocol, so the whole workstation-bridge stack runs on loopback.

- Motion: the commanded body velocity is integrated at 50 Hz (``PHYSICS_HZ``) with collisions against
  the house's navigation grid (blocked moves do not slide; rotation still happens). Like the Go2's
  sport mode, the last ``move`` is held for ``HOLD_S`` (1 s) and then dropped: the bridge's own
  watchdog must act well before that.
- Odometry: the exact integrated pose (the house frame is the odometry frame), stamped on update.
- Camera: the procedural renderer at the configured size, a level camera ``camera_height`` over the
  floor looking forward; depth in millimetres (depth_scale 0.001, as a D455). Houses are built and
  every frame is rendered in one thread of the emulator's own, whichever thread asks: the
  rasteriser's OpenGL context is current in the thread that made it only, and frames asked for from
  another come from the ray caster.
- Ground truth (instance and room ids, categories, geodesic distance to the goal) comes with every
  frame for the oracle perception; it is EMULATOR ONLY and a real bridge never has it.

``time_scale`` > 1 makes simulated motion faster than wall time (CI); 1 is real time.
"""

from __future__ import annotations

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.robots.go2.protocol import Pose

PHYSICS_HZ = 50.0
HOLD_S = 1.0


@dataclass
class Captured:
    """One RGB-D frame as a camera adapter delivers it to the bridge."""

    frame_no: int
    t_capture_ns: int
    """Capture time, CLOCK_REALTIME ns (what goes on the wire)."""
    t_capture_mono: float
    """Capture time, monotonic seconds (the bridge's watchdogs)."""
    rgb: np.ndarray
    """(H, W, 3) uint8 RGB."""
    depth_units: np.ndarray
    """(H, W) uint16, depth_scale units, 0 = invalid."""
    camera: CameraIntrinsics
    depth_scale: float
    pose: Pose | None = None
    """The odometry pose at capture, when the camera adapter knows it (the emulator does)."""
    t_pose_ns: int = 0
    truth: dict[str, Any] | None = field(default=None, repr=False)
    """EMULATOR ONLY: ``instance_ids`` (H, W) int32, ``room_ids`` (H, W) int16 and ``info`` (JSON-able)."""


def base_from_camera(height_m: float, forward_m: float = 0.0, pitch_deg: float = 0.0) -> np.ndarray:
    """(4, 4) camera (OpenCV axes) -> robot base (on the floor under the body, x forward, z up).

    pitch_deg > 0 tilts the optical axis up."""
    p = math.radians(pitch_deg)
    fwd = np.array([math.cos(p), 0.0, math.sin(p)])
    down = np.array([math.sin(p), 0.0, -math.cos(p)])
    right = np.array([0.0, -1.0, 0.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = right, down, fwd, (forward_m, 0.0, height_m)
    return T


class EmulatedRobot:
    """A Go2 in a procedural house: Motion (move/stop/damp), odometry and an RGB-D camera.

    settings: a ``ProceduralSettings`` (house set, image size, camera). Call :meth:`start` to run the
    physics thread, :meth:`close` to end it.
    """

    emulated = True
    fsm = 0

    def __init__(self, settings: Any = None, time_scale: float = 1.0, goal: str | None = None):
        from aecnav_plugins.sims.procedural.settings import ProceduralSettings
        from aecnav_plugins.sims.procedural.world import ProceduralWorld

        self.world = ProceduralWorld(settings or ProceduralSettings(num_scenes=4, episodes_per_scene=4))
        s = self.world.settings
        self.camera = self.world.camera
        self.camera_height = float(s.camera_height)
        self.time_scale = float(time_scale)
        self._lock = threading.Lock()
        self._cmd = (0.0, 0.0, 0.0)
        self._cmd_until = 0.0
        self._damped = False
        self._frame_no = 0
        self.collisions = 0
        self.goal: str | None = None
        self.episode: Any = None
        self._scene: Any = None
        self._xy = np.zeros(2)
        self._yaw = 0.0
        self._pose_t = time.monotonic()
        self._thread: threading.Thread | None = None
        self._camera: ThreadPoolExecutor | None = None  # the one thread the houses are built and rendered in
        self._camera_ident: int | None = None  # that thread's ident, once it runs
        self._stop = threading.Event()
        self.trace: list[tuple[float, tuple[float, float, float]]] = []
        """(monotonic s, commanded velocity) at each change of the commanded velocity (tests measure stops with it)."""
        self.set_goal(goal)

    # -- scenario -------------------------------------------------------------------------

    def categories(self) -> list[str]:
        """Goal categories of the emulated house set."""
        return sorted({e.object_category for e in self.world.episodes()})

    def set_goal(self, goal: str | None) -> bool:
        """Place the robot at the start of the first episode asking for ``goal`` (None: episode 0).

        Returns False (and keeps the current scenario) when no episode has that goal."""
        def pick() -> tuple[Any, Any] | None:  # in the camera's thread: a house's renderer takes that thread's GL context
            episodes = [e for e in self.world.episodes() if goal is None or e.object_category == goal]
            return (episodes[0], self.world.scene(episodes[0].scene_id)) if episodes else None

        picked = self._on_camera(pick)
        if picked is None:
            return False
        ep, scene = picked
        with self._lock:
            self.episode, self.goal = ep, ep.object_category
            self._scene = scene
            self._xy = np.array(ep.start_position[:2], float)
            self._yaw = float(ep.start_yaw_rad)
            self._cmd, self._cmd_until = (0.0, 0.0, 0.0), 0.0
            self._pose_t = time.monotonic()
        return True

    # -- Motion ---------------------------------------------------------------------------

    def move(self, vx: float, vy: float, wz: float) -> None:
        with self._lock:
            if self._damped:
                return
            self._set_cmd((float(vx), float(vy), float(wz)))
            self._cmd_until = time.monotonic() + HOLD_S

    def stop(self) -> None:
        with self._lock:
            self._set_cmd((0.0, 0.0, 0.0))

    def damp(self) -> None:
        with self._lock:
            self._damped = True
            self._set_cmd((0.0, 0.0, 0.0))

    def recover(self) -> None:
        """What the bridge calls to stand a damped robot up (the DDS-level Go2 does it via RecoveryStand)."""
        self.undamp()

    def ready(self) -> bool:
        with self._lock:
            return not self._damped

    def undamp(self) -> None:
        """Stand up again after :meth:`damp` (what RecoveryStand does to the real robot)."""
        with self._lock:
            self._damped = False

    def _set_cmd(self, v: tuple[float, float, float]) -> None:
        if v != self._cmd:
            self.trace.append((time.monotonic(), v))
            del self.trace[:-1000]
        self._cmd = v

    def commanded(self) -> tuple[float, float, float]:
        """The velocity the emulated robot is executing now (zero once the hold expired)."""
        with self._lock:
            return self._cmd if time.monotonic() < self._cmd_until else (0.0, 0.0, 0.0)

    # -- physics --------------------------------------------------------------------------

    def start(self) -> "EmulatedRobot":
        """Run the physics thread, once the camera is warm: the first frame builds the house's renderer
        and navigation field (and compiles their kernels on a machine with no cache, seconds), so a
        bridge that serves this robot sends its first frame at its usual rate."""
        if self._thread is None:
            self.capture()
            self._thread = threading.Thread(target=self._run, name="go2-emulator-physics", daemon=True)
            self._thread.start()
        return self

    def _run(self) -> None:
        period = 1.0 / PHYSICS_HZ
        nxt = time.monotonic()
        while not self._stop.is_set():
            self.physics_step(period * self.time_scale)
            nxt += period
            delay = nxt - time.monotonic()
            if delay < -0.5:
                nxt = time.monotonic()  # fell far behind (a loaded machine): do not burst to catch up
            self._stop.wait(max(0.0, delay))

    def physics_step(self, dt: float) -> None:
        """Integrate the commanded velocity over ``dt`` simulated seconds, with collisions."""
        vx, vy, wz = self.commanded()
        with self._lock:
            self._yaw = math.remainder(self._yaw + wz * dt, 2 * math.pi)
            c, s = math.cos(self._yaw), math.sin(self._yaw)
            d = np.array([c * vx - s * vy, s * vx + c * vy]) * dt
            if np.any(d != 0):
                target = self._xy + d
                if self._scene.nav.segment_free(self._xy, target):
                    self._xy = target
                else:
                    self.collisions += 1
            self._vel = (float(c * vx - s * vy), float(s * vx + c * vy), float(wz))
            self._pose_t = time.monotonic()

    # -- odometry and camera --------------------------------------------------------------

    def pose(self) -> tuple[Pose, float]:
        """(odometry pose, monotonic time of the sample)."""
        with self._lock:
            v = getattr(self, "_vel", (0.0, 0.0, 0.0))
            return Pose.planar(float(self._xy[0]), float(self._xy[1]), self._yaw, vx=v[0], vy=v[1], yaw_rate=v[2]), self._pose_t

    def base_from_camera(self) -> np.ndarray:
        return base_from_camera(self.camera_height)

    def capture(self) -> Captured:
        """Render the current view (call it off the event loop: it takes milliseconds)."""
        return self._on_camera(self._capture)

    def _on_camera(self, fn: Any) -> Any:
        """``fn()`` run in the camera's thread (at once when called from it)."""
        if threading.get_ident() == self._camera_ident:
            return fn()
        with self._lock:
            if self._camera is None:
                self._camera = ThreadPoolExecutor(1, thread_name_prefix="go2-emulator-camera",
                                                  initializer=lambda: setattr(self, "_camera_ident", threading.get_ident()))
            camera = self._camera
        return camera.submit(fn).result()

    def _capture(self) -> Captured:
        with self._lock:
            xy, yaw, scene, goal = self._xy.copy(), self._yaw, self._scene, self.goal
            self._frame_no += 1
            frame_no = self._frame_no
        pose, _ = self.pose()
        t_ns, t_mono = time.time_ns(), time.monotonic()
        rgb, units, truth = render_view(scene, self.camera, self.camera_height, xy, yaw, goal,
                                        float(self.world.settings.success_distance), self.collisions)
        return Captured(frame_no, t_ns, t_mono, rgb, units, self.camera, 0.001, pose, t_ns, truth)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        with self._lock:
            camera, self._camera = self._camera, None
        if camera is not None:
            camera.shutdown(wait=True)


def render_view(scene: Any, camera: CameraIntrinsics, camera_height: float, xy: np.ndarray, yaw: float,
                goal: str | None, success_distance_m: float, collisions: int = 0) -> tuple[np.ndarray, np.ndarray, dict]:
    """The emulated D455's view from ``xy``/``yaw``: (RGB uint8, depth in mm uint16, EMULATOR-ONLY truth)."""
    from aecnav_cli.datasets.frames import level_camera_pose

    out = scene.renderer.render(camera, level_camera_pose(xy[0], xy[1], camera_height, yaw))
    depth = np.asarray(out["depth_m"], np.float32)
    units = np.clip(np.round(depth * 1000.0), 0, 65535).astype(np.uint16)
    info = {
        "categories": {str(k): v for k, v in scene.categories.items()},
        "room_types": {str(r.id): r.type for r in scene.house.rooms},
        "room_id": int(scene.house.room_at(xy)),
        "goal": goal,
        "goal_instance_ids": [int(g.object_id) for g in scene.goals(goal)] if goal else [],
        "distance_to_goal_m": _finite_or_none(scene.geodesic(goal, xy)) if goal else None,
        "success_distance_m": float(success_distance_m),
        "collisions": int(collisions),
    }
    truth = {"instance_ids": np.asarray(out["instance_ids"], np.int32),
             "room_ids": np.asarray(out["room_ids"], np.int16), "info": info}
    return np.asarray(out["rgb"], np.uint8), units, truth


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None
