"""The frame cache: a hit is the frame a fresh render gives, callers get copies, the bound holds."""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from aecnav_cli.kinds import Action
from aecnav_plugins.sims.procedural import ProceduralSettings
from aecnav_plugins.sims.procedural.framecache import FrameCache
from aecnav_cli.datasets.frames import level_camera_pose


def _frame(value: int, n: int = 10) -> dict:
    return {"rgb": np.full((n, 3), value, np.uint8), "depth_m": np.full(n, float(value), np.float32)}


def test_a_hit_does_not_render_and_returns_an_independent_copy():
    cache, calls = FrameCache(10_000), []
    key = FrameCache.key("s", np.eye(4))
    first = cache.get(key, lambda: calls.append(1) or _frame(7))
    first["rgb"][:] = 0  # what a caller does to its observation must not reach the cache
    again = cache.get(FrameCache.key("s", np.eye(4)), lambda: calls.append(1) or _frame(9))
    assert len(calls) == 1 and (cache.hits, cache.misses) == (1, 1)
    assert (again["rgb"] == 7).all() and again["rgb"] is not first["rgb"]


def test_keys_are_exact_poses_of_one_scene():
    T = np.eye(4)
    nudged = T.copy()
    nudged[0, 3] = np.nextafter(0.0, 1.0)  # one ulp away is another pose
    assert FrameCache.key("a", T) != FrameCache.key("a", nudged)
    assert FrameCache.key("a", T) != FrameCache.key("b", T)
    assert FrameCache.key("a", T) == FrameCache.key("a", T.astype(np.float32))  # the same pose in another dtype


def test_least_recently_used_frames_go_first_and_the_byte_budget_holds():
    size = sum(v.nbytes for v in _frame(0).values())
    cache = FrameCache(3 * size)
    for k in range(3):
        cache.get(k, lambda k=k: _frame(k))
    cache.get(0, lambda: _frame(99))  # touch 0: now 1 is the oldest
    cache.get(3, lambda: _frame(3))
    assert len(cache) == 3 and cache.nbytes <= cache.budget_bytes
    assert cache.get(0, lambda: _frame(99))["rgb"][0, 0] == 0  # kept
    assert cache.get(1, lambda: _frame(42))["rgb"][0, 0] == 42  # evicted, rendered again


def test_zero_budget_renders_every_time_and_a_frame_over_budget_is_not_kept():
    off = FrameCache(0)
    for _ in range(3):
        off.get("k", lambda: _frame(1))
    assert (off.hits, off.misses, len(off)) == (0, 3, 0)
    small = FrameCache(10)
    small.get("k", lambda: _frame(1))
    assert len(small) == 0 and small.nbytes == 0


def test_the_setting_is_bounded():
    assert ProceduralSettings().frame_cache_mb > 0
    with pytest.raises(ValidationError):
        ProceduralSettings(frame_cache_mb=-1)
    with pytest.raises(ValidationError):
        ProceduralSettings(frame_cache_mb=10_000)


def test_world_frames_from_the_cache_equal_fresh_renders(small_world):
    """Blocked moves and undone turns revisit poses; every observation equals an uncached render of its pose."""
    world = small_world
    ep = world.episodes()[0]
    world.frame_cache.clear()
    hits0 = world.frame_cache.hits
    world.reset(ep, 0)
    scene = world.scene(ep.scene_id)
    x, y, yaw = world.agent_pose_house()
    seen, repeats = {FrameCache.key(scene.scene_id, level_camera_pose(x, y, world.settings.camera_height, yaw))}, 0
    actions = [Action.MOVE_FORWARD] * 40 + [Action.TURN_LEFT, Action.TURN_RIGHT] * 3 + [Action.TURN_LEFT] * 12
    for a in actions:
        obs = world.act(a)
        x, y, yaw = world.agent_pose_house()
        T = level_camera_pose(x, y, world.settings.camera_height, yaw)
        key = FrameCache.key(scene.scene_id, T)
        repeats += key in seen
        seen.add(key)
        fresh = scene.renderer.render(world.camera, T)
        assert np.array_equal(obs.rgb, fresh["rgb"]) and np.array_equal(obs.depth_m, fresh["depth_m"])
        assert np.array_equal(obs.truth.instance_ids, fresh["instance_ids"])
        assert np.array_equal(obs.truth.extra["room_ids"], fresh["room_ids"])
    assert world.metrics()["collisions"] > 0  # 40 steps forward hit a wall: those poses repeat
    assert repeats > 0 and world.frame_cache.hits - hits0 == repeats
    assert not math.isnan(world.frame_cache.hit_rate)
