"""The emulator's camera: every frame from the one renderer, whichever thread asks for it."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def _in_new_thread(fn):
    out: list = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join(timeout=60)
    return out[0]


def test_frames_asked_from_any_thread_are_the_same_frames(emulated_robot):
    robot = emulated_robot
    robot.set_goal(None)
    robot.stop()
    here = robot.capture()
    there = _in_new_thread(robot.capture)  # the bridge asks from asyncio's worker threads
    assert there.frame_no == here.frame_no + 1
    np.testing.assert_array_equal(there.rgb, here.rgb)
    np.testing.assert_array_equal(there.depth_units, here.depth_units)
    np.testing.assert_array_equal(there.truth["instance_ids"], here.truth["instance_ids"])


def test_the_camera_thread_asking_for_a_frame_gets_it_at_once(emulated_robot):
    """A frame asked for from the camera's own thread (a scenario change that renders) is rendered
    there, not queued behind the task asking for it (which would never end)."""
    out: list = []
    t = threading.Thread(target=lambda: out.append(emulated_robot._on_camera(emulated_robot.capture)), daemon=True)
    t.start()
    t.join(timeout=30)
    assert not t.is_alive() and out and out[0].rgb.shape == (120, 160, 3)


_PROBE = r"""
import json, threading
import numpy as np
from aecnav_plugins.robots.go2.emulator import EmulatedRobot, render_view
from aecnav_plugins.sims.procedural.glcontext import gl_available, gl_thread
from aecnav_plugins.sims.procedural.settings import ProceduralSettings

robot = EmulatedRobot(ProceduralSettings(num_scenes=1, episodes_per_scene=2, width=96, height=72)).start()
frames = [robot.capture()]
t = threading.Thread(target=lambda: frames.append(robot.capture()))
t.start(); t.join(60)
args = (robot._scene, robot.camera, robot.camera_height, robot._xy.copy(), robot._yaw, robot.goal, 1.0)
raycast_rgb = render_view(*args)[0]  # the main thread: not the GL context's, so the ray caster's frame
print(json.dumps({"gl": gl_available()[0], "camera_thread_has_gl": robot._on_camera(gl_thread), "main_has_gl": gl_thread(),
                  "same": bool(np.array_equal(frames[0].rgb, frames[1].rgb)),
                  "raster_differs_from_raycast": bool(not np.array_equal(frames[0].rgb, raycast_rgb))}))
robot.close()
"""


def test_in_a_process_of_its_own_the_emulator_renders_by_rasterisation_in_its_camera_thread():
    """`aecnav robot bridge --emulate`'s case: the emulator makes the process's GL context, in its camera
    thread, so every frame is the rasteriser's (before, the house was built in the caller's thread and
    the bridge's worker threads got the ray caster's frames)."""
    proc = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["same"]
    if not got["gl"]:
        return  # no EGL here: every frame is the ray caster's, in whichever thread
    assert got["camera_thread_has_gl"] and not got["main_has_gl"]
    assert got["raster_differs_from_raycast"]
