"""TopDownMaps: obstacles, explored cone, navigable erosion, value fusion, incremental updates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from aecnav_cli.kinds import CameraIntrinsics
from aecnav_cli.nav._grid_frames import pose_from_xy_yaw, render_depth
from aecnav_cli.nav.maps import TopDownMaps, cell_to_world, world_to_cell
from aecnav_cli.nav.params import MapConfig

from .grids import CAMERA, box_room, mapped, spin_frames

ROOM = box_room(2.0, 1.5)


@pytest.fixture(scope="module")
def spun():
    return mapped(ROOM, spin_frames(ROOM, 0.3, -0.2))


def test_cell_conventions_round_trip():
    rc = world_to_cell(np.array([[0.0, 0.0], [0.07, -0.12]]), 0.05, 200)
    assert rc.tolist() == [[100, 100], [97, 101]]  # row from y, col from x
    xy = cell_to_world(rc, 0.05, 200)
    assert np.allclose(xy, [[0.025, 0.025], [0.075, -0.125]])


def test_walls_of_a_box_room_become_obstacles(spun):
    rc = np.argwhere(spun.obstacles)
    xy = spun.cell_to_world(rc)
    # every obstacle cell lies on a wall (inner faces at |x| = 2.0, |y| = 1.5, 0.1 m thick)
    on_wall = (np.abs(np.abs(xy[:, 0]) - 2.05) < 0.1) | (np.abs(np.abs(xy[:, 1]) - 1.55) < 0.1)
    assert on_wall.all()
    # and each wall's inner face is covered along its length
    for axis, face, other in ((0, 2.0, 1.5), (1, 1.5, 2.0)):
        for sign in (-1, 1):
            along = np.linspace(-other + 0.2, other - 0.2, 20)
            pts = np.zeros((20, 2))
            pts[:, axis] = sign * (face + 0.025)
            pts[:, 1 - axis] = along
            cells = spun.world_to_cell(pts)
            hit = [spun.obstacles[r - 1 : r + 2, c - 1 : c + 2].any() for r, c in cells]
            assert np.mean(hit) > 0.9


def test_unknown_cells_beyond_the_walls_are_neither_obstacle_nor_explored(spun):
    r, c = spun.world_to_cell(np.array([3.0, 0.0]))
    assert not spun.explored[r, c] and not spun.obstacles[r, c] and not spun.navigable[r, c]


def test_explored_area_is_the_field_of_view_cone_clipped_by_walls():
    T = pose_from_xy_yaw(-1.5, 0.0, 0.0)
    maps = mapped(ROOM, [(render_depth(ROOM, CAMERA, T), T)])
    half_fov = math.radians(CAMERA.hfov_deg) / 2

    def seen(angle, dist):
        r, c = maps.world_to_cell(np.array([-1.5 + dist * math.cos(angle), dist * math.sin(angle)]))
        return maps.explored[r, c]

    assert seen(0.0, 3.0) and seen(0.8 * half_fov, 1.5) and seen(-0.8 * half_fov, 1.5)
    assert not seen(1.3 * half_fov, 1.5) and not seen(math.pi, 1.0)  # outside the cone
    assert not seen(0.0, 3.8)  # behind the wall at x = 2.0
    # the cone stops at the wall: the wall cells are seen, nothing of the far side
    r, c = maps.world_to_cell(np.array([2.025, 0.0]))
    assert maps.obstacles[r - 1 : r + 2, c - 1 : c + 2].any()
    cols_seen = np.nonzero(maps.explored.any(axis=0))[0]
    assert maps.cell_to_world(np.array([[0, cols_seen.max()]]))[0, 0] < 2.2


def test_navigable_is_explored_free_space_eroded_by_the_agent_radius(spun):
    radius_cells = spun.cfg.agent_radius / spun.cfg.cell_size + 0.5  # + half a cell of discretisation
    dist_to_obstacle = distance_transform_edt(~spun.obstacles)
    expected = spun.explored & (dist_to_obstacle > radius_cells + 1e-9)
    assert np.array_equal(spun.navigable, expected)
    # concretely: cells 0.1 m and 0.18 m from a wall are not navigable, one 0.4 m away is
    for x, ok in ((1.9, False), (1.82, False), (1.6, True)):
        r, c = spun.world_to_cell(np.array([x, 0.0]))
        assert spun.navigable[r, c] == ok


def test_cells_around_the_start_are_navigable_from_the_first_frame():
    T = pose_from_xy_yaw(0.0, 0.0, 0.0)
    maps = mapped(ROOM, [(render_depth(ROOM, CAMERA, T), T)])
    for dx, dy in ((0.0, 0.0), (-0.4, 0.0), (0.0, 0.4), (0.3, -0.3)):  # behind and beside the camera too
        r, c = maps.world_to_cell(np.array([dx, dy]))
        assert maps.navigable[r, c]


def test_value_fusion_by_hand_computed_numbers():
    from aecnav_cli.nav._grid_kernels import fuse_value_box

    def fuse(value, conf, new, score, min_conf):
        fuse_value_box(value, conf, new, np.float32(score), np.float32(min_conf))

    value = np.zeros((1, 3), np.float32)
    conf = np.zeros((1, 3), np.float32)
    fuse(value, conf, np.array([[1.0, 0.25, 0.3]], np.float32), 0.5, 0.35)
    assert np.allclose(value, 0.5) and np.allclose(conf, [[1.0, 0.25, 0.3]])
    fuse(value, conf, np.array([[0.5, 0.3, 0.2]], np.float32), 1.0, 0.35)
    # cell 0: (0.5 * 1 + 1 * 0.5) / 1.5, (1 + 0.25) / 1.5
    # cell 1: 0.3 < 0.35 but above the stored 0.25, kept: (0.5 * 0.25 + 0.3) / 0.55, (0.0625 + 0.09) / 0.55
    # cell 2: 0.2 < 0.35 and below the stored 0.3: dropped
    assert np.allclose(value, [[1.0 / 1.5, 0.425 / 0.55, 0.5]], atol=1e-6)
    assert np.allclose(conf, [[1.25 / 1.5, 0.1525 / 0.55, 0.3]], atol=1e-6)


def test_the_compiled_value_fusion_equals_the_numpy_one_to_the_bit_and_boxes_what_it_changed():
    from aecnav_cli.nav._grid_kernels import fuse_value_box

    from .grids import fuse_value

    rng = np.random.default_rng(0)
    for trial in range(20):
        h, w = int(rng.integers(1, 40)), int(rng.integers(1, 40))
        value = rng.random((h, w)).astype(np.float32)
        conf = np.where(rng.random((h, w)) < 0.5, 0, rng.random((h, w))).astype(np.float32)
        new = np.where(rng.random((h, w)) < 0.7, 0, rng.random((h, w))).astype(np.float32)
        new[rng.random((h, w)) < 0.1] = np.float32(0.35)  # ties with min_conf, compared in float32
        score, min_conf = float(rng.random()), 0.35
        want_v, want_c = value.copy(), conf.copy()
        fuse_value(want_v, want_c, new, score, min_conf)
        got_v, got_c = value.copy(), conf.copy()
        box = fuse_value_box(got_v, got_c, new, np.float32(score), np.float32(min_conf))
        assert np.array_equal(got_v, want_v) and np.array_equal(got_c, want_c)
        changed = (want_v != value) | (want_c != conf)
        if changed.any():
            rows, cols = np.nonzero(changed)
            assert box[0] <= rows.min() and rows.max() < box[1] and box[2] <= cols.min() and cols.max() < box[3]
        else:
            assert box == (-1, -1, -1, -1) or not ((new > 0) & ~((new < np.float32(min_conf)) & (new < conf))).any()


def test_cone_confidence_falls_off_as_cos_squared_of_the_angle():
    big = box_room(4.5, 4.5)
    T = pose_from_xy_yaw(-4.0, 0.0, 0.0)
    maps = mapped(big, [(render_depth(big, CAMERA, T), T)], size_cells=200)
    half_fov = math.radians(CAMERA.hfov_deg) / 2
    for frac in (0.0, 0.5, 0.9):
        a = frac * half_fov
        r, c = maps.world_to_cell(np.array([-4.0 + 3.0 * math.cos(a), 3.0 * math.sin(a)]))
        expected = 0.25 + 0.75 * math.cos(frac * math.pi / 2) ** 2
        assert maps.confidence[r, c] == pytest.approx(expected, abs=0.03)
        assert maps.value[r, c] == pytest.approx(0.3)


def test_incremental_updates_equal_a_full_recompute():
    # a 1.5 m sensor in a 7 m room: each frame's window covers a small part of the map
    cam = CameraIntrinsics.from_hfov(160, 120, 79.0, depth_max_m=1.5)
    room = box_room(3.5, 1.0)
    walk = [pose_from_xy_yaw(-3.0 + 0.5 * i, 0.2 * math.sin(i), 0.5 * math.sin(0.7 * i)) for i in range(13)]
    frames = spin_frames(room, -3.0, 0.0, n=6, camera=cam) + [(render_depth(room, cam, T), T) for T in walk]
    inc = mapped(room, frames, size_cells=200, camera=cam)
    full = mapped(room, frames, size_cells=200, full_window=True, camera=cam)
    assert inc.last_window[3] - inc.last_window[2] < 100  # the window really is a part of the map
    for name in ("obstacles", "explored", "navigable"):
        assert np.array_equal(getattr(inc, name), getattr(full, name)), name
    assert np.allclose(inc.value, full.value) and np.allclose(inc.confidence, full.confidence)
    assert np.array_equal(inc.navigable, inc.recompute_navigable())
    r0, r1, c0, c1 = inc.bounds
    outside = np.ones_like(inc.explored)
    outside[r0:r1, c0:c1] = False
    assert not (inc.explored & outside).any()


def test_integrate_rejects_bad_shapes_with_a_clear_error():
    maps = TopDownMaps(MapConfig(size_cells=100))
    with pytest.raises(ValueError, match="depth_m"):
        maps.integrate(np.zeros((2, 3, 4)), CAMERA, np.eye(4), 0.0)
    with pytest.raises(ValueError, match="pose_world_from_cam"):
        maps.integrate(np.zeros((120, 160)), CAMERA, np.eye(3), 0.0)


def test_reinflation_reaches_past_the_changed_window():
    # an obstacle on the edge of the changed window inflates cells outside it
    maps = TopDownMaps(MapConfig(size_cells=60))
    maps.explored[:] = True
    maps.navigable[:] = maps.recompute_navigable()
    maps.obstacles[20, 39] = True
    maps._update_navigable((10, 40, 10, 40))
    assert not maps.navigable[20, 41]  # 2 cells outside the window, within the 0.18 m radius
    assert np.array_equal(maps.navigable, maps.recompute_navigable())
