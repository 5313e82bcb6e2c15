"""Known layouts for the procedural world's tests."""

from __future__ import annotations

import numpy as np

from aecnav_plugins.sims.procedural.floorplan import FloorPlan
from aecnav_plugins.sims.procedural.house import House, house_from_plan


def empty_room(cols: int = 4, rows: int = 4, height: float = 2.7) -> House:
    """One empty living room of cols x rows metres; walls' inner faces at 0.06 m from the cell edges."""
    plan = FloorPlan(np.zeros((rows, cols), np.int16), ["living_room"], [])
    return house_from_plan(plan, np.random.default_rng(0), furnished=False, wall_height=height)


def two_rooms(door: bool = True) -> House:
    """Two 3 x 3 m rooms side by side (x in [0, 3] and [3, 6]); a 1 m door at x = 3, y in [1.0, 2.0]."""
    grid = np.array([[0, 0, 0, 1, 1, 1]] * 3, np.int16)
    doors = [(0, 1, (3.0, 1.0), (3.0, 2.0))] if door else []
    plan = FloorPlan(grid, ["living_room", "bedroom"], doors)
    return house_from_plan(plan, np.random.default_rng(0), furnished=False, wall_height=2.7)
