"""The D455 adapter on librealsense itself (pyrealsense2): frames made with its software_device, a
.db3 recording of them played back through an ordinary pipeline, the timestamp domains and the
distortion check. Skips only where pyrealsense2 is not installed."""

from __future__ import annotations

import time

import numpy as np
import pytest

from aecnav_cli.errors import BackendUnavailable
from aecnav_cli.kinds import CameraIntrinsics

rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 is not installed (pip install pyrealsense2; .ci/run does)")
from aecnav_plugins.robots.go2.realsense import (RealSenseCamera, SoftwareD455, capture_time_ns,  # noqa: E402
                                                 check_distortion)

CAM = CameraIntrinsics(64, 48, 40.0, 41.0, 31.5, 23.5, 0.3, 6.0)


def _frames(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(0)
    return [(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), np.full((48, 64), 1000 + 100 * i, np.uint16))
            for i in range(n)]


def _wait(pred, timeout_s: float = 5.0):
    deadline = time.monotonic() + timeout_s
    while not pred() and time.monotonic() < deadline:
        time.sleep(0.01)
    return pred()


def test_software_d455_frames_come_out_aligned_with_units_intrinsics_and_host_times():
    dev = SoftwareD455(CAM, fps=30)
    cam = RealSenseCamera(software=dev)
    try:
        assert (cam.camera.width, cam.camera.fx, cam.camera.cy) == (64, 40.0, 23.5) and cam.depth_scale == pytest.approx(0.001)
        for i, (rgb, depth) in enumerate(_frames(6), start=1):
            dev.push(rgb, depth, i)
            time.sleep(0.03)
        assert _wait(lambda: cam.latest() is not None and cam.latest().frame_no >= 5)
        shot = cam.latest()
        rgb, depth = _frames(6)[shot.frame_no - 1]
        assert np.array_equal(shot.rgb, rgb) and np.array_equal(shot.depth_units, depth)  # aligned 1:1, nothing lost
        assert 0 <= (time.time_ns() - shot.t_capture_ns) / 1e9 < 2.0  # system-time domain: the frame's own host time
    finally:
        cam.close()


def test_a_db3_recording_plays_back_through_a_pipeline_with_units_and_intrinsics(tmp_path):
    path = tmp_path / "d455.db3"
    dev = SoftwareD455(CAM, fps=30, record_to=str(path))
    for i, (rgb, depth) in enumerate(_frames(12), start=1):
        dev.push(rgb, depth, i)
        time.sleep(0.034)
    dev.close()
    del dev
    assert path.stat().st_size > 10_000
    cam = RealSenseCamera(file=str(path))
    try:
        assert (cam.camera.width, cam.camera.height, cam.camera.fx, cam.camera.fy) == (64, 48, 40.0, 41.0)
        assert cam.depth_scale == pytest.approx(0.001)
        assert _wait(lambda: cam.latest() is not None)
        shot = cam.latest()
        assert shot.depth_units[0, 0] in {1000 + 100 * i for i in range(12)}
        assert abs(time.time_ns() - shot.t_capture_ns) < 2e9  # a replay is stamped on arrival, not in the past
    finally:
        cam.close()


def test_hardware_clock_frames_are_stamped_on_arrival_and_host_clock_frames_by_their_time():
    now = time.time_ns()
    own = now - 30_000_000
    for domain in (rs.timestamp_domain.global_time, rs.timestamp_domain.system_time):
        t, from_frame = capture_time_ns(own / 1e6, domain, rs, now)
        assert from_frame and abs(t - own) < 1000  # the frame's own time (ms as a double: sub-microsecond rounding)
    assert capture_time_ns(12345.0, rs.timestamp_domain.hardware_clock, rs, now) == (now, False)  # before global sync
    assert capture_time_ns((now - 60e9) / 1e6, rs.timestamp_domain.global_time, rs, now) == (now, False)  # implausible


def test_the_d455_lens_models_pass_and_others_are_refused():
    check_distortion("distortion.inverse_brown_conrady", [-0.055, 0.066, 0.0003, 0.0007, -0.021])  # a D455 colour
    check_distortion("distortion.brown_conrady", [0.0] * 5)
    with pytest.raises(BackendUnavailable, match="pinhole"):
        check_distortion("distortion.kannala_brandt4", [0.1, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(BackendUnavailable, match="pinhole"):
        check_distortion("distortion.brown_conrady", [0.5, 0.0, 0.0, 0.0, 0.0])
