"""The default episode set is hard in the ways the paper is about (world-side preconditions)."""

import numpy as np
import pytest

from aecnav_plugins.detectors.oracle.similarity import similarity
from aecnav_plugins.sims.procedural import ProceduralSettings
from aecnav_plugins.sims.procedural.world import ProceduralWorld


@pytest.fixture(scope="module")
def default_world():
    return ProceduralWorld(ProceduralSettings(width=64, height=48))


def test_default_set_has_100_episodes_over_many_goal_categories(default_world):
    eps = default_world.episodes()
    assert len(eps) == 100
    cats = {e.object_category for e in eps}
    assert len(cats) >= 10 and {"chair", "bed", "plant", "toilet", "tv_monitor", "sofa"} <= cats


def test_confusers_are_often_closer_to_the_start_than_the_goal(default_world):
    """A policy that stops at the first goal-like thing it meets is fooled when a confuser comes first."""
    fooled = 0
    eps = default_world.episodes()
    for e in eps:
        scene = default_world.scene(e.scene_id)
        start = np.array(e.start_position[:2])
        goal_geo = scene.geodesic(e.object_category, start)
        for inst in scene.house.instances:
            if inst.category != e.object_category and similarity(inst.category, e.object_category) >= 0.4:
                c = inst.center()[:2]
                cell = scene.nav.to_cell(c)
                # geodesic from the start to the confuser's surroundings: the best navigable cell within 1 m
                field = scene.nav.distance_field(scene.nav.to_cell(start[None]))
                r0, c0 = max(cell[0] - 20, 0), max(cell[1] - 20, 0)
                near = field[r0:cell[0] + 20, c0:cell[1] + 20]
                if np.isfinite(near).any() and near[np.isfinite(near)].min() < goal_geo:
                    fooled += 1
                    break
    assert fooled / len(eps) > 0.25


def test_every_start_needs_a_search(default_world):
    eps = default_world.episodes()
    geo = np.array([e.info["geodesic_distance"] for e in eps])
    assert np.median(geo) > 4.0 and geo.min() >= 2.0
