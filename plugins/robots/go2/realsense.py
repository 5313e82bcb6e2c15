"""The D455 through librealsense: a real device, a recorded file, or frames made here.

Whatever the source, :class:`RealSenseCamera` runs the same code on librealsense framesets: depth
aligned to colour (``rs.align``, skipped when the depth is already in the colour view), the capture time from the frame's timestamp domain, the colour
intrinsics (checked to be ones the workstation's pinhole model may take) and the depth units.

- a device: ``rs.pipeline`` with depth z16 and colour rgb8 (librealsense ``align-depth2color.py``);
- a file (``.db3``, or a ROS1 ``.bag`` from older librealsense): ``rs.config.enable_device_from_file``
  played in real time, frames stamped on arrival (the recorded times are from the past);
- :class:`SoftwareD455`: librealsense's ``software_device`` with a depth and a colour sensor, fed
  by :class:`EmulatorFeed` with the emulator's renders (or by a test), optionally recorded to a
  ``.db3`` file that the file source plays back.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Any, Callable

import numpy as np

from aecnav_cli.errors import BackendUnavailable
from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.robots.go2.emulator import Captured

log = logging.getLogger("aecnav.robot.bridge")
PINHOLE_MODELS = ("none", "brown_conrady", "inverse_brown_conrady", "modified_brown_conrady")
"""Distortion models whose small coefficients the pinhole workstation may ignore (a D455 reports
inverse Brown-Conrady on colour, Brown-Conrady with zeros on depth)."""
MAX_COEFF = 0.2
"""Largest |coefficient| ignored: a D455's colour lens has |k| of a few hundredths."""
MAX_FRAME_SKEW_S = 5.0
"""A host-domain timestamp further than this from now is not trusted (a wrong clock)."""


def pyrealsense() -> Any:
    from aecnav_plugins.robots.go2.hardware import _require

    return _require("pyrealsense2", "pip install pyrealsense2 (x86_64) or build librealsense with Python bindings")


def check_distortion(model: str, coeffs: list[float]) -> None:
    """Refuse a lens model the pinhole workstation cannot take; ignoring a D455's small terms is fine."""
    name = str(model).split(".")[-1]
    big = max((abs(float(c)) for c in coeffs), default=0.0)
    if name not in PINHOLE_MODELS or big > MAX_COEFF:
        raise BackendUnavailable(f"camera distortion {name} {list(coeffs)}: the workstation assumes a pinhole camera "
                                 f"(a D455 reports {'/'.join(PINHOLE_MODELS[1:3])} with |k| < {MAX_COEFF}); "
                                 "rectify the stream or use a D455")
    if big > 0:
        log.info("camera: ignoring %s distortion %s (pinhole model on the workstation)", name, [round(c, 4) for c in coeffs])


def capture_time_ns(ts_ms: float, domain: Any, rs: Any, now_ns: int, arrival: bool = False) -> tuple[int, bool]:
    """(CLOCK_REALTIME ns of the capture, whether it came from the frame): host-clock domains give
    the frame's own time; the hardware clock (before librealsense's global time has synced), a
    recording or an implausible value give the arrival time."""
    host = domain in (rs.timestamp_domain.global_time, rs.timestamp_domain.system_time)
    t_ns = int(ts_ms * 1e6)
    if arrival or not host or not math.isfinite(ts_ms) or abs(now_ns - t_ns) > MAX_FRAME_SKEW_S * 1e9:
        return now_ns, False
    return min(t_ns, now_ns), True


def _same_view(depth_profile: Any, color_profile: Any) -> bool:
    """Depth already in the colour camera's view (same intrinsics, identity extrinsics): ``rs.align``
    would only punch rounding holes into it, so it is skipped (a real D455's depth always needs it)."""
    a = depth_profile.as_video_stream_profile().get_intrinsics()
    b = color_profile.as_video_stream_profile().get_intrinsics()
    e = depth_profile.get_extrinsics_to(color_profile)
    same = (a.width, a.height, a.fx, a.fy, a.ppx, a.ppy) == (b.width, b.height, b.fx, b.fy, b.ppx, b.ppy)
    return same and np.allclose(e.rotation, np.eye(3).ravel()) and np.allclose(e.translation, 0.0)


class SoftwareD455:
    """A D455 made with librealsense's ``software_device``: push RGB and depth, read framesets.

    Depth units 0.001 m (a D455's), identity depth-to-colour extrinsics (the frames are already
    aligned), timestamps in the system-time domain. ``record_to`` (a ``.db3`` path) records every
    frame pushed with librealsense's own recorder.
    """

    def __init__(self, camera: CameraIntrinsics, fps: int = 30, depth_scale: float = 0.001, record_to: str | None = None,
                 rs: Any = None):
        rs = rs or pyrealsense()
        self.rs, self.camera, self.depth_scale = rs, camera, float(depth_scale)
        self.device = rs.software_device()
        self._depth_sensor, self._color_sensor = self.device.add_sensor("Depth"), self.device.add_sensor("Color")
        intr = rs.intrinsics()
        intr.width, intr.height, intr.fx, intr.fy = camera.width, camera.height, camera.fx, camera.fy
        intr.ppx, intr.ppy, intr.model, intr.coeffs = camera.cx, camera.cy, rs.distortion.brown_conrady, [0.0] * 5
        self._depth_profile = self._depth_sensor.add_video_stream(self._stream(rs.stream.depth, rs.format.z16, 2, 0, fps, intr))
        self._color_profile = self._color_sensor.add_video_stream(self._stream(rs.stream.color, rs.format.rgb8, 3, 1, fps, intr))
        self._depth_sensor.add_read_only_option(rs.option.depth_units, self.depth_scale)
        ext = rs.extrinsics()
        ext.rotation, ext.translation = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], [0.0, 0.0, 0.0]
        self._depth_profile.register_extrinsics_to(self._color_profile, ext)
        self.device.create_matcher(rs.matchers.dlr_c)
        self._recorder = rs.recorder(record_to, self.device) if record_to else None
        sensors = self._recorder.query_sensors() if self._recorder else [self._depth_sensor, self._color_sensor]
        self._sensors = sensors
        self._sync = rs.syncer()
        for sensor, profile in zip(sensors, (self._depth_profile, self._color_profile)):
            sensor.open(profile)
            sensor.start(self._sync)
        self._lock = threading.Lock()
        self.pushed = 0

    def _stream(self, kind, fmt, bpp, uid, fps, intr):
        v = self.rs.video_stream()
        v.type, v.index, v.uid, v.width, v.height, v.fps, v.bpp, v.fmt, v.intrinsics = (
            kind, 0, uid, self.camera.width, self.camera.height, int(fps), bpp, fmt, intr)
        return v

    def color_intrinsics(self) -> Any:
        return self._color_profile.as_video_stream_profile().get_intrinsics()

    def push(self, rgb: np.ndarray, depth_units: np.ndarray, frame_no: int, t_ms: float | None = None) -> None:
        """One frame pair: (H, W, 3) uint8 RGB and (H, W) uint16 depth in depth units."""
        rs = self.rs
        t_ms = time.time() * 1000.0 if t_ms is None else float(t_ms)
        with self._lock:
            for sensor, profile, arr, bpp in ((self._depth_sensor, self._depth_profile, depth_units, 2),
                                              (self._color_sensor, self._color_profile, rgb, 3)):
                f = rs.software_video_frame()
                f.pixels = np.ascontiguousarray(arr)
                f.stride, f.bpp, f.timestamp = self.camera.width * bpp, bpp, t_ms
                f.domain, f.frame_number = rs.timestamp_domain.system_time, int(frame_no)
                f.profile = profile.as_video_stream_profile()
                sensor.on_video_frame(f)
            self.pushed += 1

    def wait_for_frames(self, timeout_ms: int) -> Any:
        """The next frameset with both streams, or None within ``timeout_ms``."""
        deadline = time.monotonic() + timeout_ms / 1000.0
        while time.monotonic() < deadline:
            ok, fs = self._sync.try_wait_for_frames(max(1, int((deadline - time.monotonic()) * 1000)))
            if ok and fs.size() >= 2:
                return fs
        return None

    def close(self) -> None:
        for sensor in self._sensors:
            try:
                sensor.stop()
                sensor.close()
            except Exception:
                pass
        self._recorder = None  # the recorder writes its file when released


class RealSenseCamera:
    """D455 colour and depth, depth aligned to colour, from a device, a file or a :class:`SoftwareD455`.

    A capture thread keeps only the newest frameset, so the bridge never serves a queued old frame.
    ``sidecar(frame_no)`` (the emulator feed's) may add the pose at capture and EMULATOR-ONLY truth.
    """

    def __init__(self, width: int = 640, height: int = 480, fps: int = 30, depth_max_m: float = 6.0, rs: Any = None,
                 file: str | None = None, software: SoftwareD455 | None = None,
                 sidecar: Callable[[int], tuple | None] | None = None):
        rs = rs or (software.rs if software is not None else pyrealsense())
        self.rs, self.software, self.sidecar = rs, software, sidecar
        self._arrival = file is not None
        self._pipe = None
        if software is not None:
            self.depth_scale = software.depth_scale
            intr = software.color_intrinsics()
            self._wait = software.wait_for_frames
        else:
            self._pipe, cfg = rs.pipeline(), rs.config()
            if file is not None:
                rs.config.enable_device_from_file(cfg, str(file), repeat_playback=True)
                cfg.enable_stream(rs.stream.depth)
                cfg.enable_stream(rs.stream.color)
            else:
                cfg.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
                cfg.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
            try:
                profile = self._pipe.start(cfg)
            except RuntimeError as exc:
                raise BackendUnavailable(f"realsense: {exc}") from None
            device = profile.get_device()
            if file is not None:
                device.as_playback().set_real_time(True)
            self.depth_scale = float(device.first_depth_sensor().get_depth_scale())
            intr = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
            self._wait = self._pipe_wait
        if hasattr(intr, "model"):
            check_distortion(str(intr.model), list(getattr(intr, "coeffs", [])))
        self.camera = CameraIntrinsics(int(intr.width), int(intr.height), float(intr.fx), float(intr.fy),
                                       float(intr.ppx), float(intr.ppy), 0.3, float(depth_max_m))
        self._align = rs.align(rs.stream.color)
        self._needs_align: bool | None = None
        self._latest: Captured | None = None
        self.frames = 0
        self._warned_clock = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="d455-capture", daemon=True)
        self._thread.start()

    def _pipe_wait(self, timeout_ms: int) -> Any:
        ok, fs = self._pipe.try_wait_for_frames(timeout_ms)
        return fs if ok else None

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                fs = self._wait(500)
                if fs is None:
                    continue
                self._take(fs)
            except Exception as exc:  # a dropped USB frame: log and keep capturing
                log.warning("realsense: %s", exc)
                self._stop.wait(0.1)

    def _take(self, fs: Any) -> None:
        rs = self.rs
        now_ns, now_mono = time.time_ns(), time.monotonic()
        d, c = fs.get_depth_frame(), fs.get_color_frame()
        if not d or not c:
            return
        if self._needs_align is None:
            self._needs_align = not _same_view(d.get_profile(), c.get_profile())
        if self._needs_align:
            aligned = self._align.process(fs)
            d, c = aligned.get_depth_frame(), aligned.get_color_frame()
            if not d or not c:
                return
        t_ns, from_frame = capture_time_ns(fs.get_timestamp(), fs.get_frame_timestamp_domain(), rs, now_ns, self._arrival)
        if not from_frame and not self._arrival and not self._warned_clock:
            self._warned_clock = True  # the first frames before librealsense's global clock syncs
            log.info("realsense: timestamp domain %s is not the host clock; stamping frames on arrival",
                     fs.get_frame_timestamp_domain())
        frame_no = int(c.get_frame_number())
        extra = self.sidecar(frame_no) if self.sidecar is not None else None
        pose, t_pose_ns, truth = extra if extra is not None else (None, 0, None)
        shot = Captured(frame_no, t_ns, now_mono - max(0.0, (now_ns - t_ns) / 1e9),
                        np.asanyarray(c.get_data()).copy(), np.asanyarray(d.get_data()).astype(np.uint16), self.camera,
                        self.depth_scale, pose, t_pose_ns, truth)
        with self._lock:
            self._latest = shot
            self.frames += 1

    def latest(self) -> Captured | None:
        with self._lock:
            return self._latest

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for part in (self._pipe, self.software):
            try:
                if part is not None:
                    part.stop() if part is self._pipe else part.close()
            except Exception:
                pass


class EmulatorFeed:
    """EMULATOR ONLY: renders the DDS-level Go2's house at the pose it publishes into a SoftwareD455.

    ``scenario()`` returns the newest :data:`dds_go2.TRUTH_TOPIC` payload; ``pose()`` the odometry the
    bridge receives. The render pose and ground truth of each frame number are kept for the camera's
    ``sidecar`` (the oracle perception needs them; a real bridge has neither).
    """

    def __init__(self, scenario: dict[str, Any], pose: Callable[[], Any], fps: float = 20.0,
                 record_to: str | None = None, rs: Any = None, latest: Callable[[], dict | None] = lambda: None):
        from aecnav_plugins.sims.procedural.settings import ProceduralSettings
        from aecnav_plugins.sims.procedural.world import ProceduralWorld

        self.scenario = scenario
        self.world = ProceduralWorld(ProceduralSettings(**scenario["settings"]))
        self.scene = self.world.scene(scenario["scene_id"])
        self.goal = scenario.get("goal")
        self.camera = self.world.camera
        self.camera_height = float(self.world.settings.camera_height)
        self.device = SoftwareD455(self.camera, fps=int(round(fps)), record_to=record_to, rs=rs)
        self._pose, self.fps, self._latest = pose, float(fps), latest
        self._frames: dict[int, tuple] = {}
        self._lock = threading.Lock()
        self._frame_no = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="d455-emulator-feed", daemon=True)
        self._thread.start()

    def categories(self) -> list[str]:
        return list(self.scenario.get("categories") or [])

    def _run(self) -> None:
        period = 1.0 / self.fps
        while not self._stop.is_set():
            t0 = time.monotonic()
            sample = self._pose()
            if sample is not None:
                try:
                    self._render(*sample)
                except Exception as exc:
                    log.warning("emulator feed: %s", exc)
            self._stop.wait(max(0.0, period - (time.monotonic() - t0)))

    def _render(self, pose: Any, t_mono: float) -> None:
        from aecnav_plugins.robots.go2.emulator import render_view

        xy = np.array([pose.x, pose.y])
        rgb, units, truth = render_view(self.scene, self.camera, self.camera_height, xy, pose.yaw, self.goal,
                                        float(self.world.settings.success_distance),
                                        int((self._latest() or self.scenario).get("collisions", 0)))
        self._frame_no += 1
        t_pose_ns = time.time_ns() - int((time.monotonic() - t_mono) * 1e9)
        with self._lock:
            self._frames[self._frame_no] = (pose, t_pose_ns, truth)
            for old in [k for k in self._frames if k < self._frame_no - 16]:
                del self._frames[old]
        self.device.push(rgb, units, self._frame_no)

    def sidecar(self, frame_no: int) -> tuple | None:
        with self._lock:
            return self._frames.get(frame_no)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
