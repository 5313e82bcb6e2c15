"""The camera model: depth of a known wall, back-projection to the right world points, orientation, clipping."""

import math

import numpy as np
import pytest

from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.sims.procedural.mesh import build_mesh
from aecnav_plugins.sims.procedural.placement import WALL_HALF_M
from aecnav_plugins.sims.procedural.glrender import GLRenderer, gl_available, make_renderer
from aecnav_plugins.sims.procedural.render import Renderer
from aecnav_plugins.sims.procedural.scene import full_height_walls
from aecnav_plugins.sims.procedural.parts import Instance, box
from aecnav_cli.datasets.frames import level_camera_pose
from tests.sims.layouts import empty_room

CAM = CameraIntrinsics.from_hfov(160, 120, 79.0)
KIND = "raycast"


@pytest.fixture(autouse=True, params=["raycast", "raster"])
def renderer_kind(request):
    """Every camera test runs on both renderers (the rasteriser where OpenGL through EGL is available)."""
    global KIND
    if request.param == "raster" and not gl_available()[0]:
        pytest.skip(f"no OpenGL through EGL here: {gl_available()[1]}")
    KIND = request.param
    yield request.param
    KIND = "raycast"


def _render(house, x, y, yaw, cam=CAM):
    r = make_renderer(KIND, build_mesh(house), house.grid, 1, True, full_height_walls(house), house.wall_height)
    assert type(r) is (GLRenderer if KIND == "raster" else Renderer)
    T = level_camera_pose(x, y, 0.88, yaw)
    return r.render(cam, T), T


def _backproject(depth, cam, T):
    v, u = np.nonzero(depth > 0)
    z = depth[v, u]
    p_cam = np.stack([(u - cam.cx) * z / cam.fx, (v - cam.cy) * z / cam.fy, z], 1)
    return p_cam @ T[:3, :3].T + T[:3, 3], v, u


def test_wall_straight_ahead_has_planar_depth_of_its_distance():
    house = empty_room(4, 8)  # 8 m wide, so the whole image row sees the far wall
    out, _ = _render(house, 1.0, 4.0, 0.0)
    wall_x = 4.0 - WALL_HALF_M
    rows = slice(CAM.height // 2 - 10, CAM.height // 2 + 10)
    cols = slice(CAM.width // 2 - 10, CAM.width // 2 + 10)
    np.testing.assert_allclose(out["depth_m"][rows, cols], wall_x - 1.0, atol=2e-3)  # planar z, not ray length
    # a pixel near the image edge sees the same wall farther along the ray, but at the same planar depth
    assert abs(out["depth_m"][CAM.height // 2, 2] - (wall_x - 1.0)) < 2e-3


def test_wall_pixels_back_project_onto_the_wall_plane():
    house = empty_room(4, 4)
    out, T = _render(house, 1.0, 1.5, 0.0)
    pts, v, u = _backproject(out["depth_m"], CAM, T)
    on_far_wall = (pts[:, 0] > 3.5) & (pts[:, 2] > 0.1) & (pts[:, 2] < 2.6) & (np.abs(pts[:, 1] - 2.0) < 1.7)
    assert on_far_wall.sum() > 1000
    np.testing.assert_allclose(pts[on_far_wall, 0], 4.0 - WALL_HALF_M, atol=3e-3)
    floor_px = (v > 0.8 * CAM.height) & (np.abs(u - CAM.cx) < 20)  # these pixels look down at the floor
    assert floor_px.sum() > 100
    np.testing.assert_allclose(pts[floor_px, 2], 0.0, atol=3e-3)  # the floor back-projects to z = 0


def test_image_orientation_left_is_left_and_floor_is_down():
    house = empty_room(4, 4)
    # a tall box 1 m ahead and 0.6 m to the left of a camera at (1, 2) looking along +x
    house.instances.append(Instance(1, "cabinet", 0, (2.0, 2.6, 0.0), 0.0, [box(2.0, 2.6, 0.0, 0.3, 0.3, 2.0, (1, 0, 0))]))
    out, _ = _render(house, 1.0, 2.0, 0.0)
    v, u = np.nonzero(out["instance_ids"] == 1)
    assert len(u) > 0 and u.max() < CAM.cx  # left of the optical axis in the world -> left half of the image
    assert out["rgb"][v[0], u[0], 0] > 100 and out["rgb"][v[0], u[0], 1] < 60
    # the floor (z = 0, below the camera) fills the bottom rows, the ceiling the top rows
    pts_bottom = out["depth_m"][-1, CAM.width // 2]
    assert abs(pts_bottom - 0.88 / math.tan(math.atan((CAM.height - 1 - CAM.cy) / CAM.fy))) < 0.02


def test_depth_is_clipped_like_habitat():
    house = empty_room(8, 3)
    far, _ = _render(house, 0.5, 1.5, 0.0)  # the far wall is 7.4 m away
    assert abs(far["depth_m"][CAM.height // 2, CAM.width // 2] - CAM.depth_max_m) < 1e-6
    near, _ = _render(house, 3.7, 1.5, math.pi / 2)  # the wall ahead is 1.44 m away; walls left/right farther
    close, _ = _render(house, 7.6, 1.5, 0.0)  # 0.34 m from the wall: closer than depth_min reads invalid
    assert close["depth_m"][CAM.height // 2, CAM.width // 2] == 0.0
    assert near["depth_m"].max() <= CAM.depth_max_m and near["depth_m"][CAM.height // 2, CAM.width // 2] > 0.5


def test_custom_resolution_and_fov_change_the_intrinsics_not_the_geometry():
    house = empty_room(4, 4)
    cam = CameraIntrinsics.from_hfov(64, 48, 60.0)
    out, _ = _render(house, 1.0, 2.0, 0.0, cam)
    assert out["depth_m"].shape == (48, 64)
    assert abs(out["depth_m"][24, 32] - (4.0 - WALL_HALF_M - 1.0)) < 2e-3
    assert abs(cam.hfov_deg - 60.0) < 1e-9


def test_adaptive_rays_render_the_same_frame_as_one_ray_per_pixel(renderer_kind):
    if renderer_kind != "raycast":
        pytest.skip("the ray caster's own option")
    from aecnav_plugins.sims.procedural.house import generate_house
    from aecnav_plugins.sims.procedural.navgrid import NavGrid

    house = generate_house(0, 2)
    mesh, nav = build_mesh(house), NavGrid(house)
    full, adaptive = Renderer(mesh, house.grid, 1, adaptive=False), Renderer(mesh, house.grid, 1, adaptive=True)
    cam = CameraIntrinsics.from_hfov(320, 240, 79.0)
    cells = np.argwhere(nav.navigable)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, y = nav.to_xy(cells[rng.integers(len(cells))])
        T = level_camera_pose(x, y, 0.88, rng.uniform(-math.pi, math.pi))
        a, b = full.render(cam, T), adaptive.render(cam, T)
        same = a["instance_ids"] == b["instance_ids"]
        assert same.mean() > 0.999
        assert np.mean(np.abs(a["depth_m"] - b["depth_m"]) < 1e-3) > 0.999  # only sub-2-px features may differ
        assert np.abs(a["rgb"].astype(int) - b["rgb"].astype(int))[same].mean() < 2.0
        assert adaptive.last_ray_share < 0.6
