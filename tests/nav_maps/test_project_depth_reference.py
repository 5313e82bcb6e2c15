"""`project_depth` (each column's normalised x divided out once, the column counted up) against the
kernel as it was before (a division and an integer division per pixel): the same obstacle cells and
column reaches, bit for bit, on random depth frames, poses and strides."""

import math

import numba as nb
import numpy as np
import pytest

from aecnav_cli.nav import _grid_kernels as K


@nb.njit(nogil=True)
def _reference(depth, stride, fx, fy, cx, cy, R, t, floor_z, h_min, h_max, d_max, cell, half, origin_rc, obstacles, col_range):
    H, W = depth.shape
    oh, ow = obstacles.shape
    best2 = np.zeros(col_range.shape[0])
    for i in range(0, H, stride):
        yn = (i - cy) / fy
        for j in range(0, W, stride):
            d = depth[i, j]
            if not (d > 0.0 and d < d_max):
                continue
            xn = (j - cx) / fx
            px = xn * d
            py = yn * d
            wx = R[0, 0] * px + R[0, 1] * py + R[0, 2] * d
            wy = R[1, 0] * px + R[1, 1] * py + R[1, 2] * d
            wz = R[2, 0] * px + R[2, 1] * py + R[2, 2] * d + t[2]
            h2 = wx * wx + wy * wy
            if h2 > best2[j // stride]:
                best2[j // stride] = h2
            hgt = wz - floor_z
            if hgt >= h_min and hgt <= h_max:
                r = int(math.floor((wy + t[1]) / cell)) + half - origin_rc[0]
                c = int(math.floor((wx + t[0]) / cell)) + half - origin_rc[1]
                if r >= 0 and r < oh and c >= 0 and c < ow:
                    obstacles[r, c] = True
    for k in range(col_range.shape[0]):
        col_range[k] = math.sqrt(best2[k])


def _rotation(rng):
    """A camera looking roughly level (OpenCV axes to z-up world), yawed and tilted at random."""
    yaw, tilt = rng.uniform(-math.pi, math.pi), rng.uniform(-0.3, 0.3)
    base = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float).T  # x right, y down, z forward -> world
    cy, sy, ct, st = math.cos(yaw), math.sin(yaw), math.cos(tilt), math.sin(tilt)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    return np.ascontiguousarray(Rz @ Ry @ base)


@pytest.mark.parametrize("stride", [1, 2, 3])
@pytest.mark.parametrize("shape", [(120, 160), (97, 131)])
def test_project_depth_matches_the_per_pixel_division_kernel(stride, shape):
    rng = np.random.default_rng(stride * 1000 + shape[1])
    h, w = shape
    n_cols = len(range(0, w, stride))
    marked = 0
    for _ in range(8):
        depth = rng.uniform(0.1, 6.0, shape).astype(np.float32)
        depth[rng.random(shape) < 0.1] = 0.0
        depth[rng.random(shape) < 0.05] = 7.5  # beyond d_max
        R, t = _rotation(rng), np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), 0.88])
        fx = fy = w / (2 * math.tan(math.radians(79.0) / 2))
        args = (depth, stride, fx, fy, (w - 1) / 2, (h - 1) / 2, R, t, t[2] - 0.88, 0.15, 1.7, 5.0, 0.05, 200,
                np.array([120, 110]))
        obst_new, obst_ref = np.zeros((170, 190), bool), np.zeros((170, 190), bool)
        col_new, col_ref = np.zeros(n_cols), np.zeros(n_cols)
        K.project_depth(*args, obst_new, col_new)
        _reference(*args, obst_ref, col_ref)
        assert np.array_equal(obst_new, obst_ref) and np.array_equal(col_new, col_ref)
        marked += int(obst_ref.sum())
        assert (col_ref > 0).all()
    assert marked > 100  # obstacle cells were marked, inside the window
