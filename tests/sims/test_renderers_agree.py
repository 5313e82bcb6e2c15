"""The rasteriser (``sim.renderer: raster``, the default) draws the ray caster's frames: on 300 poses of
the default set's houses, planar depth within 3 mm on 99.5 % of the pixels, instance ids equal but at
instance edges, room ids equal but where walls meet, the colour the same textures and shading within
a few levels; and the ray caster stays selectable."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from aecnav_cli.datasets.frames import level_camera_pose
from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.sims.procedural.glrender import GLRenderer, gl_available, make_renderer
from aecnav_plugins.sims.procedural.house import generate_house
from aecnav_plugins.sims.procedural.mesh import build_mesh
from aecnav_plugins.sims.procedural.navgrid import NavGrid
from aecnav_plugins.sims.procedural.render import Renderer
from aecnav_plugins.sims.procedural.scene import full_height_walls

HOUSES = (0, 3, 5, 7, 9)
POSES_PER_HOUSE = 60
CAM = CameraIntrinsics.from_hfov(160, 120, 79.0, 0.5, 5.0)

pytestmark = pytest.mark.skipif(not gl_available()[0], reason=f"no OpenGL through EGL here: {gl_available()[1]}")


def edges(ids: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels whose 3 x 3 neighbourhood holds more than one id."""
    return ndimage.maximum_filter(ids, 3) != ndimage.minimum_filter(ids, 3)


def frame_pairs():
    """(raycast frame, raster frame) of POSES_PER_HOUSE random navigable level poses in each house of HOUSES."""
    rng = np.random.default_rng(32)
    for k in HOUSES:
        house = generate_house(0, k)
        mesh, nav = build_mesh(house), NavGrid(house)
        old = Renderer(mesh, house.grid, 1, True)
        new = make_renderer("raster", mesh, house.grid, 1, True, full_height_walls(house), house.wall_height)
        assert isinstance(new, GLRenderer)
        cells = np.argwhere(nav.navigable)
        for _ in range(POSES_PER_HOUSE):
            x, y = nav.to_xy(cells[rng.integers(len(cells))])
            T = level_camera_pose(x, y, 0.88, rng.uniform(-math.pi, math.pi))
            yield old.render(CAM, T), new.render(CAM, T)


@pytest.fixture(scope="module")
def stats():
    out = {"depth_ok": [], "inst_same": [], "inst_off_edge": [], "room_same": [], "rgb_within_8": [], "rgb_mean_abs": [], "n": 0}
    for a, b in frame_pairs():
        out["n"] += 1
        out["depth_ok"].append(np.mean(np.abs(a["depth_m"] - b["depth_m"]) <= 3e-3))
        differ = a["instance_ids"] != b["instance_ids"]
        out["inst_same"].append(1 - differ.mean())
        # an edge of either frame: the adaptive ray caster can miss a feature under 2 px that the rasteriser draws
        out["inst_off_edge"].append(int((differ & ~(edges(a["instance_ids"]) | edges(b["instance_ids"]))).sum()))
        out["room_same"].append(np.mean(a["room_ids"] == b["room_ids"]))
        d = np.abs(a["rgb"].astype(np.int16) - b["rgb"].astype(np.int16)).max(-1)
        out["rgb_within_8"].append(np.mean(d <= 8))
        out["rgb_mean_abs"].append(float(np.abs(a["rgb"].astype(np.int16) - b["rgb"]).mean()))
        for ch, dtype in (("depth_m", np.float32), ("instance_ids", np.int32), ("room_ids", np.int16), ("rgb", np.uint8)):
            assert b[ch].dtype == dtype and b[ch].shape == a[ch].shape
    return {k: np.asarray(v) for k, v in out.items()}


def test_three_hundred_poses_were_compared(stats):
    assert stats["n"] == len(HOUSES) * POSES_PER_HOUSE == 300


def test_depth_is_within_three_millimetres_on_almost_every_pixel(stats):
    assert stats["depth_ok"].mean() >= 0.995 and stats["depth_ok"].min() >= 0.98


def test_instance_ids_are_equal_but_at_instance_edges(stats):
    assert stats["inst_same"].mean() >= 0.998
    assert stats["inst_off_edge"].sum() <= 1e-5 * stats["n"] * CAM.width * CAM.height


def test_room_ids_are_equal_but_where_walls_meet(stats):
    assert stats["room_same"].mean() >= 0.995


def test_the_colour_keeps_the_textures_and_shading(stats):
    assert stats["rgb_within_8"].mean() >= 0.99 and stats["rgb_mean_abs"].mean() < 1.0


def test_the_ray_caster_stays_selectable_and_an_unknown_renderer_is_named():
    house = generate_house(0, 0)
    mesh = build_mesh(house)
    assert type(make_renderer("raycast", mesh, house.grid)) is Renderer
    with pytest.raises(ValueError, match="unknown renderer 'vulkan'"):
        make_renderer("vulkan", mesh, house.grid)


def test_the_wall_cull_drops_nothing_a_pixel_sees_and_a_tilted_camera_draws_everything():
    """Frames with the cull of what full-height walls hide equal, bit for bit, the frames of every triangle
    drawn; a camera that is not level (the cull does not apply) still draws the ray caster's frame."""
    rng = np.random.default_rng(7)
    house = generate_house(0, 7)
    mesh, nav = build_mesh(house), NavGrid(house)
    culled = make_renderer("raster", mesh, house.grid, 1, True, full_height_walls(house), house.wall_height)
    plain, old = make_renderer("raster", mesh, house.grid, 1, True), Renderer(mesh, house.grid, 1, True)
    cells = np.argwhere(nav.navigable)
    drawn = []
    for _ in range(40):
        x, y = nav.to_xy(cells[rng.integers(len(cells))])
        T = level_camera_pose(x, y, 0.88, rng.uniform(-math.pi, math.pi))
        a, b = culled.render(CAM, T), plain.render(CAM, T)
        drawn.append(culled._counts.sum() / plain._counts.sum())
        for ch in a:
            assert np.array_equal(a[ch], b[ch]), ch
    assert np.mean(drawn) < 0.6  # the cull does drop what the walls hide
    for pitch in (-0.35, 0.3):
        x, y = nav.to_xy(cells[rng.integers(len(cells))])
        T = level_camera_pose(x, y, 0.88, rng.uniform(-math.pi, math.pi))
        c, s = math.cos(pitch), math.sin(pitch)
        T[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # about the camera's x axis
        a, b = old.render(CAM, T), culled.render(CAM, T)
        assert culled._counts.sum() == plain._counts.sum()
        assert np.mean(np.abs(a["depth_m"] - b["depth_m"]) <= 3e-3) > 0.99
        assert np.mean(a["instance_ids"] == b["instance_ids"]) > 0.99


def test_the_rasteriser_draws_with_its_own_context_while_another_is_current():
    """Another library in the process (habitat-sim's renderer) makes its own EGL context current; a house drawn
    after that (new buffers, then depth and colour) must come from the rasteriser's context, not fail in the other's
    ("cannot create buffer") or draw into it."""
    import moderngl

    house = generate_house(0, 1)
    mesh, nav = build_mesh(house), NavGrid(house)
    x, y = nav.to_xy(np.argwhere(nav.navigable)[0])
    T = level_camera_pose(x, y, 0.88, 0.3)
    first = make_renderer("raster", mesh, house.grid, 1, True)
    want = first.render(CAM, T)
    other = moderngl.create_standalone_context(require=330, backend="egl")  # current in this thread from now on
    again = make_renderer("raster", mesh, house.grid, 1, True)
    try:
        got = again.render(CAM, T)
        for key in ("depth_m", "instance_ids", "room_ids", "rgb"):
            np.testing.assert_array_equal(np.asarray(got[key]), np.asarray(want[key]), err_msg=key)
    finally:
        again.release_buffers()
        other.release()
