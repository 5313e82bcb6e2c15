"""The rasteriser draws a frame's colour with its geometry, in one pass, when the frame before it had its colour
read, and the frame is the same bits as the two passes (geometry, then colour over its depth) give it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aecnav_cli.datasets.frames import level_camera_pose
from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.sims.procedural.glrender import GLRenderer, gl_available, make_renderer
from aecnav_plugins.sims.procedural.house import generate_house
from aecnav_plugins.sims.procedural.mesh import build_mesh
from aecnav_plugins.sims.procedural.navgrid import NavGrid
from aecnav_plugins.sims.procedural.scene import full_height_walls

CAM = CameraIntrinsics.from_hfov(160, 120, 79.0, 0.5, 5.0)
CHANNELS = ("rgb", "depth_m", "instance_ids", "room_ids")

pytestmark = pytest.mark.skipif(not gl_available()[0], reason=f"no OpenGL through EGL here: {gl_available()[1]}")


@pytest.fixture(scope="module")
def house_poses():
    house = generate_house(0, 3)
    nav = NavGrid(house)
    cells = np.argwhere(nav.navigable)
    rng = np.random.default_rng(7)
    poses = []
    for _ in range(24):
        x, y = nav.to_xy(cells[rng.integers(len(cells))])
        poses.append(level_camera_pose(x, y, 0.88, rng.uniform(-math.pi, math.pi)))
    return house, poses


def _renderer(house) -> GLRenderer:
    r = make_renderer("raster", build_mesh(house), house.grid, 1, True, full_height_walls(house), house.wall_height)
    assert isinstance(r, GLRenderer)
    return r


def _passes(monkeypatch) -> list:
    """Record every draw's (geometry, colour) switches."""
    drawn, draw = [], GLRenderer._draw

    def recorded(self, geo, col, reverse=False):
        drawn.append((geo, col))
        return draw(self, geo, col, reverse)

    monkeypatch.setattr(GLRenderer, "_draw", recorded)
    return drawn


def test_frames_read_one_after_another_take_one_pass_and_equal_two_pass_frames(house_poses, monkeypatch):
    house, poses = house_poses
    drawn = _passes(monkeypatch)
    ahead = _renderer(house)
    one_pass = []
    for T in poses:
        f = ahead.render_deferred(CAM, T)
        one_pass.append({**f, "rgb": f["rgb"].array()})
    # the first frame's colour is drawn when read; every later one with its geometry, and its read draws nothing
    assert drawn == [(True, False), (False, True)] + [(True, True)] * (len(poses) - 1)

    drawn.clear()
    two = _renderer(house)
    x, y = poses[0][:2, 3]
    elsewhere = level_camera_pose(float(x), float(y), 0.88, 0.0)
    for T, want in zip(poses, one_pass):
        two.render_deferred(CAM, elsewhere)  # a frame nobody reads: the next one is drawn in two passes
        f = two.render_deferred(CAM, T)
        got = {**f, "rgb": f["rgb"].array()}
        for ch in CHANNELS:
            assert got[ch].dtype == want[ch].dtype and np.array_equal(got[ch], want[ch]), ch
    assert (True, True) in drawn and drawn.count((False, True)) == len(poses)  # the reference did take two passes
    assert one_pass[0]["rgb"].shape == (CAM.height, CAM.width, 3) and one_pass[0]["rgb"].flags.c_contiguous
    assert len({f["rgb"].tobytes() for f in one_pass}) == len(poses)  # real frames, not one image repeated


def test_a_frame_drawn_ahead_and_read_late_is_its_own_colour(house_poses, monkeypatch):
    """Its colour target was drawn over by the frames after it: the late read draws the colour again."""
    house, poses = house_poses
    r = _renderer(house)
    r.render_deferred(CAM, poses[0])["rgb"].array()
    late = r.render_deferred(CAM, poses[1])  # drawn with its colour, not read
    drawn = _passes(monkeypatch)
    after = r.render_deferred(CAM, poses[2])  # its predecessor unread: the geometry alone
    assert drawn == [(True, False)]
    rgb_late, rgb_after = late["rgb"].array(), after["rgb"].array()
    fresh = _renderer(house)
    assert np.array_equal(rgb_late, fresh.render(CAM, poses[1])["rgb"])
    assert np.array_equal(rgb_after, fresh.render(CAM, poses[2])["rgb"])
    assert not np.array_equal(rgb_late, rgb_after)


def test_surfaces_at_the_same_depth_show_the_first_drawn_in_ids_and_colour_whichever_pass_draws(house_poses, monkeypatch):
    """Every structure triangle twice, the copy (same corners, drawn after it) another instance and colour: each pass
    shows the first, as the geometry pass always did, so the ids stay those of the frames before one-pass drawing."""
    import dataclasses

    house, poses = house_poses
    mesh = build_mesh(house)
    twin = np.flatnonzero(mesh.tri_instance == 0)
    n_v = len(mesh.vertices)
    doubled = dataclasses.replace(
        mesh, vertices=np.concatenate([mesh.vertices, mesh.vertices]),
        triangles=np.concatenate([mesh.triangles, mesh.triangles[twin] + n_v]).astype(mesh.triangles.dtype),
        tri_instance=np.concatenate([mesh.tri_instance, np.full(len(twin), 999, mesh.tri_instance.dtype)]),
        tri_color=np.concatenate([mesh.tri_color, np.tile(np.float32([1.0, 0.0, 1.0]), (len(twin), 1))]),
        tri_tex=np.concatenate([mesh.tri_tex, mesh.tri_tex[twin]]),
        tri_part=None if mesh.tri_part is None else np.concatenate([mesh.tri_part, mesh.tri_part[twin]]))
    make = lambda m: make_renderer("raster", m, house.grid, 1, True, full_height_walls(house), house.wall_height)
    plain, r = make(mesh), make(doubled)
    drawn = _passes(monkeypatch)
    for k, T in enumerate(poses[:8]):
        want = plain.render(CAM, T)
        if k % 2:
            r.render_deferred(CAM, poses[-1])  # unread: this frame takes two passes, the colour drawn in reverse
        f = r.render_deferred(CAM, T)
        got = {**f, "rgb": f["rgb"].array()}
        assert not (got["instance_ids"] == 999).any()
        for ch in CHANNELS:
            assert np.array_equal(got[ch], want[ch]), (k, ch)
    assert {(True, True), (False, True)} <= set(drawn)  # both the one-pass and the two-pass frames were checked
