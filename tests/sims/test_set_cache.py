"""The procedural world's disk cache of generated episode sets (plugins/sims/procedural/setcache.py)."""

from __future__ import annotations

import numpy as np
import pytest

from aecnav_cli.kinds import Action
from aecnav_plugins.sims.procedural import ProceduralSettings, setcache
from aecnav_plugins.sims.procedural import house as house_mod
from aecnav_plugins.sims.procedural import world as world_mod
from aecnav_plugins.sims.procedural.world import ProceduralWorld

SMALL = dict(num_scenes=2, episodes_per_scene=3, width=96, height=72)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(setcache.CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache" / "procedural-sets"


def _no_generation(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("a house was generated although the set is cached")

    monkeypatch.setattr(world_mod, "generate_house", refuse)
    monkeypatch.setattr(house_mod, "generate_house", refuse)


def _walk(world, episode, actions=(Action.MOVE_FORWARD, Action.TURN_LEFT, Action.MOVE_FORWARD, Action.TURN_RIGHT)):
    obs = [world.reset(episode, 0)]
    for a in actions:
        obs.append(world.act(a))
    return obs, world.metrics()


def test_a_cached_set_gives_the_generated_houses_episodes_and_frames_to_the_bit(cache, monkeypatch):
    settings = ProceduralSettings(**SMALL)
    made = ProceduralWorld(settings)
    episodes = made.episodes()
    assert len(list(cache.iterdir())) == 1  # written once generated
    _no_generation(monkeypatch)
    read = ProceduralWorld(settings)
    again = read.episodes()
    assert read._set_source() is not None and read._set_source().parent.parent == cache
    assert [(e.episode_id, e.scene_id, e.object_category) for e in again] == [(e.episode_id, e.scene_id, e.object_category) for e in episodes]
    for a, b in zip(episodes, again):
        assert a.start_position == b.start_position and a.start_yaw_rad == b.start_yaw_rad  # exact, not approximately
    ga, gb = made.episode_set().goals_by_category, read.episode_set().goals_by_category
    assert set(ga) == set(gb)
    for k in ga:
        for x, y in zip(ga[k], gb[k], strict=True):
            assert x.object_id == y.object_id and np.array_equal(x.position, y.position) and np.array_equal(x.view_points, y.view_points)
    for ep_a, ep_b in zip(episodes[:2], again[:2]):
        obs_a, m_a = _walk(made, ep_a)
        obs_b, m_b = _walk(read, ep_b)
        for oa, ob in zip(obs_a, obs_b):
            assert np.array_equal(oa.rgb, ob.rgb) and np.array_equal(oa.depth_m, ob.depth_m)
            assert np.array_equal(oa.pose_world_from_cam, ob.pose_world_from_cam)
        assert m_a == m_b


def test_the_key_follows_what_shapes_the_set_and_not_the_image_size():
    base = ProceduralSettings(**SMALL)
    assert setcache.set_key(base) == setcache.set_key(base.model_copy(update={"width": 640, "height": 480, "frame_cache_mb": 0.0}))
    for change in ({"seed": 1}, {"num_scenes": 3}, {"layout": "hm3d"}, {"agent_radius": 0.2}, {"goal_categories": ("chair",)}):
        assert setcache.set_key(base.model_copy(update=change)) != setcache.set_key(base), change


def test_a_broken_cached_set_is_generated_again_and_replaced(cache, monkeypatch):
    settings = ProceduralSettings(**SMALL)
    first = ProceduralWorld(settings).episodes()
    (folder,) = cache.iterdir()
    (folder / setcache.SET_FILE).write_bytes(b"not gzip")
    world = ProceduralWorld(settings)
    assert [e.episode_id for e in world.episodes()] == [e.episode_id for e in first]
    (folder,) = cache.iterdir()  # replaced by a readable copy
    _no_generation(monkeypatch)
    assert [e.start_yaw_rad for e in ProceduralWorld(settings).episodes()] == [e.start_yaw_rad for e in first]


def test_the_cache_can_be_turned_off_and_is_not_used_for_an_episode_file(tmp_path, monkeypatch):
    monkeypatch.setenv(setcache.CACHE_ENV, "off")
    assert setcache.cache_root() is None
    world = ProceduralWorld(ProceduralSettings(**SMALL))
    world.episodes()
    path = world.write_episodes(tmp_path / "set" / "val.json.gz")
    monkeypatch.setenv(setcache.CACHE_ENV, str(tmp_path / "cache"))
    from_file = ProceduralWorld(ProceduralSettings(**SMALL, episodes_file=str(path)))
    from_file.episodes()
    assert not (tmp_path / "cache").exists()


def test_a_second_writer_keeps_the_first_copy_and_leaves_no_temporary_folder(cache):
    settings = ProceduralSettings(**SMALL)
    a = ProceduralWorld(settings)
    a.episodes()  # generates and files the set
    (folder,) = cache.iterdir()
    stamp = (folder / setcache.SET_FILE).stat().st_mtime_ns
    assert setcache.store(a) == folder / setcache.SET_FILE  # a second writer finds the set there
    assert (folder / setcache.SET_FILE).stat().st_mtime_ns == stamp
    assert [p.name for p in cache.iterdir()] == [setcache.set_key(settings)]  # no ".KEY-*" left behind


def test_a_cache_folder_that_cannot_be_written_does_not_stop_the_world(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache folder would go")
    monkeypatch.setenv(setcache.CACHE_ENV, str(blocker))
    world = ProceduralWorld(ProceduralSettings(**SMALL))
    assert len(world.episodes()) == SMALL["num_scenes"] * SMALL["episodes_per_scene"]
    assert setcache.store(world) is None and blocker.read_text().startswith("a file")
