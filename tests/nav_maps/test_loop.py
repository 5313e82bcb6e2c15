"""Maps + explorer + controller in a closed loop through a box house (ideal kinematics, collisions)."""

from __future__ import annotations

import numpy as np

from aecnav_cli.kinds import Action
from aecnav_cli.nav._grid_frames import box_house, pose_from_xy_yaw, render_depth
from aecnav_cli.nav.control import Controller
from aecnav_cli.nav.explore import Explorer
from aecnav_cli.nav.maps import TopDownMaps
from aecnav_cli.nav.params import ControlConfig, ExploreConfig, MapConfig

from .grids import CAMERA, step


def collides(boxes: np.ndarray, xy: np.ndarray, radius: float = 0.18) -> bool:
    for b in boxes:
        dx = max(b[0] - xy[0], 0.0, xy[0] - b[1])
        dy = max(b[2] - xy[1], 0.0, xy[1] - b[3])
        if dx * dx + dy * dy < radius * radius:
            return True
    return False


def test_exploration_covers_the_box_house_without_collisions_or_stop():
    boxes = box_house()  # 10 m x 8 m, three rooms and doors
    map_cfg = MapConfig(size_cells=300)
    maps, explorer, ctrl = TopDownMaps(map_cfg), Explorer(ExploreConfig(), map_cfg), Controller(ControlConfig(), map_cfg)
    xy, yaw = np.array([-3.5, -3.0]), 0.3
    bumps, max_x = 0, -10.0
    for _ in range(220):
        T = pose_from_xy_yaw(xy[0], xy[1], yaw)
        maps.integrate(render_depth(boxes, CAMERA, T), CAMERA, T, 0.2)
        f = explorer.best_frontier(maps, xy, yaw, blocked=ctrl.overlay)
        a = ctrl.toward(None if f is None else maps.cell_to_world(f.target_cell), maps, xy, yaw)
        assert a != Action.STOP
        new_xy, yaw = step(xy, yaw, a)
        if collides(boxes, new_xy):
            bumps += 1
        else:
            xy = new_xy
        max_x = max(max_x, xy[0])
    house_cells = (10.0 * 8.0) / map_cfg.cell_size**2
    assert maps.explored.sum() > 0.85 * house_cells
    assert bumps <= 3
    assert max_x > 1.0  # it went through the door into the east rooms
