"""The rasteriser's vertex data: every triangle with its own three corners, turned to face out of its part,
with the flat attributes its pixels read (normal, albedo, texture, instance, room)."""

from __future__ import annotations

import numpy as np

from aecnav_plugins.sims.procedural.mesh import HouseMesh

LOOKUP_ROOM = -2
"""A triangle's room when cells of more than one room lie under it: each pixel looks its hit point's cell up."""


def outward_corners(mesh: HouseMesh) -> np.ndarray:
    """(T, 3, 3) float32 corners of every triangle, ordered so that its normal points out of its part.

    Parts are convex (boxes, cylinders, spheres), so "out" is away from the centre of the part's corners;
    with every triangle facing out, a camera outside every part sees front faces only, and the back faces
    can be culled. Without ``tri_part`` the corners keep the mesh's order.
    """
    v = mesh.vertices[mesh.triangles.astype(np.int64)].astype(np.float64)
    if mesh.tri_part is None:
        return v.astype(np.float32)
    k = mesh.tri_part.astype(np.int64)
    centre = np.zeros((k.max() + 1, 3))
    np.add.at(centre, k, v.mean(1))
    centre /= np.maximum(np.bincount(k, minlength=len(centre)), 1)[:, None]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    flip = np.einsum("ij,ij->i", n, v.mean(1) - centre[k]) < 0
    v[flip] = v[flip][:, [0, 2, 1]]
    return v.astype(np.float32)


def triangle_rooms(corners: np.ndarray, room_grid: np.ndarray) -> np.ndarray:
    """(T,) int32: the room id (-1 none) of every 1 m cell under each triangle's box when they all agree, else
    `LOOKUP_ROOM`. A cell off the plan counts as -1, as the per-pixel look-up counts it."""
    rows, cols = room_grid.shape
    padded = np.full((rows + 2, cols + 2), -1, np.int32)  # a ring of "off the plan" around the grid
    padded[1:-1, 1:-1] = room_grid
    eps = 1e-4  # a corner on a cell edge does not reach into the next cell
    lo = np.floor(corners[:, :, :2].min(1) + eps).astype(np.int64)
    hi = np.floor(corners[:, :, :2].max(1) - eps).astype(np.int64)
    c0, r0 = np.clip(lo[:, 0] + 1, 0, cols + 1), np.clip(lo[:, 1] + 1, 0, rows + 1)
    c1, r1 = np.clip(hi[:, 0] + 1, 0, cols + 1), np.clip(hi[:, 1] + 1, 0, rows + 1)
    # a box is of one room when its cells equal its first cell's on every cell: counted with a summed-area table
    # per room id (the ids are few), four look-ups a triangle instead of a slice
    values, index = np.unique(padded, return_inverse=True)
    index = index.reshape(padded.shape)
    area = np.zeros((len(values), rows + 3, cols + 3), np.int64)
    area[index, *np.indices(padded.shape) + 1] = 1
    area = area.cumsum(1).cumsum(2)
    k = index[np.minimum(r0, rows + 1), np.minimum(c0, cols + 1)]
    same = area[k, r1 + 1, c1 + 1] - area[k, r0, c1 + 1] - area[k, r1 + 1, c0] + area[k, r0, c0]
    whole = (r1 >= r0) & (c1 >= c0)
    uniform = whole & (same == (r1 - r0 + 1) * (c1 - c0 + 1))
    return np.where(uniform, values[k], LOOKUP_ROOM).astype(np.int32)


def vertex_data(mesh: HouseMesh, corners: np.ndarray, rooms: np.ndarray, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-corner (3 T,) records of the triangles in ``order``: position, the triangle's unit normal and albedo
    (9 float32), and (texture, instance, room) (3 int32)."""
    v = corners[order].astype(np.float64)
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    floats = np.concatenate([v, np.repeat(n[:, None], 3, 1), np.repeat(mesh.tri_color[order][:, None], 3, 1)], 2)
    ints = np.repeat(np.stack([mesh.tri_tex[order], mesh.tri_instance[order], rooms[order]], 1)[:, None], 3, 1)
    return np.ascontiguousarray(floats.reshape(-1, 9), np.float32), np.ascontiguousarray(ints.reshape(-1, 3), np.int32)
