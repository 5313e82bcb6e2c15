"""`glmesh.triangle_rooms` (summed-area tables) gives each triangle the room of the cells under its box, as a
plain loop over the boxes does, on and off the plan."""

import numpy as np

from aecnav_plugins.sims.procedural.glmesh import LOOKUP_ROOM, outward_corners, triangle_rooms
from aecnav_plugins.sims.procedural.house import generate_house
from aecnav_plugins.sims.procedural.mesh import build_mesh


def _by_loop(corners, room_grid):
    rows, cols = room_grid.shape
    padded = np.full((rows + 2, cols + 2), -1, np.int32)
    padded[1:-1, 1:-1] = room_grid
    lo = np.floor(corners[:, :, :2].min(1) + 1e-4).astype(np.int64)
    hi = np.floor(corners[:, :, :2].max(1) - 1e-4).astype(np.int64)
    out = np.full(len(corners), LOOKUP_ROOM, np.int32)
    for t in range(len(corners)):
        c0, r0 = np.clip(lo[t] + 1, 0, [cols + 1, rows + 1])
        c1, r1 = np.clip(hi[t] + 1, 0, [cols + 1, rows + 1])
        block = padded[r0:r1 + 1, c0:c1 + 1]
        if block.size and (block == block.flat[0]).all():
            out[t] = block.flat[0]
    return out


def test_rooms_of_triangles_equal_a_loop_over_their_boxes():
    house = generate_house(0, 6)
    corners = outward_corners(build_mesh(house))
    got = triangle_rooms(corners, house.grid)
    assert got.dtype == np.int32 and np.array_equal(got, _by_loop(corners, house.grid))
    rooms = {r.id for r in house.rooms}
    assert {*got} >= {LOOKUP_ROOM, -1} and len({*got} & rooms) == len(rooms)  # every case occurs
    shifted = corners + np.random.default_rng(0).uniform(-4, 4, (len(corners), 1, 3)).astype(np.float32)  # off the plan too
    assert np.array_equal(triangle_rooms(shifted, house.grid), _by_loop(shifted, house.grid))
