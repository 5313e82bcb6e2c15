"""The embedded world shades a frame's colour when something reads ``obs.rgb``, and only then."""

from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.config import load_config
from aecnav_cli.datasets.frames import level_camera_pose
from aecnav_cli.kinds import Action, DeferredObservation, Observation
from aecnav_plugins.sims.procedural import glrender as G
from aecnav_plugins.sims.procedural import render as R
from aecnav_plugins.sims.procedural.framecache import FrameCache
from aecnav_plugins.sims.procedural.world import ProceduralWorld

ROOT = Path(__file__).resolve().parents[2]


def _count_shading(monkeypatch) -> list:
    """Count colour shadings of either renderer: the ray caster's kernel, the rasteriser's colour pass."""
    calls = []
    kernel, colour = R.color_kernel, G.GLRenderer.colour

    def counted(*args):
        calls.append(1)
        return kernel(*args)

    def counted_pass(self, *args):
        calls.append(1)
        return colour(self, *args)

    monkeypatch.setattr(R, "color_kernel", counted)
    monkeypatch.setattr(G.GLRenderer, "colour", counted_pass)
    return calls


@pytest.fixture(scope="module", params=["raster", "raycast"])
def world(request, small_settings):
    w = ProceduralWorld(small_settings.model_copy(update={"renderer": request.param}))
    want = G.GLRenderer if request.param == "raster" else R.Renderer
    assert type(w.scene(w.episodes()[0].scene_id).renderer) is want
    yield w
    w.close()


def test_the_source_runs_on_the_first_read_only_and_an_assignment_replaces_it():
    made = []

    def source():
        made.append(1)
        return np.full((2, 3, 3), 7, np.uint8)

    obs = DeferredObservation(source, np.zeros((2, 3), np.float32), None, np.eye(4))
    assert isinstance(obs, Observation) and made == []
    assert obs.rgb[0, 0, 0] == 7 and obs.rgb is obs.rgb and made == [1]
    other = DeferredObservation(source, np.zeros((2, 3), np.float32), None, np.eye(4))
    other.rgb = np.zeros((2, 3, 3), np.uint8)
    assert other.rgb.sum() == 0 and made == [1]


def test_a_colour_read_late_is_the_colour_of_its_own_pose(world, monkeypatch):
    """Frames rendered in between (other poses, the renderer's buffers reused) leave an unread colour as it was."""
    calls = _count_shading(monkeypatch)
    world.frame_cache.clear()
    ep = world.episodes()[1]
    first = world.reset(ep, 0)
    scene = world.scene(ep.scene_id)
    x, y, yaw = world.agent_pose_house()
    T0 = level_camera_pose(x, y, world.settings.camera_height, yaw)
    later = [world.act(a) for a in [Action.TURN_LEFT, Action.MOVE_FORWARD, Action.TURN_RIGHT, Action.TURN_RIGHT, Action.TURN_LEFT]]
    assert calls == []  # nothing read a colour yet
    assert np.array_equal(first.rgb, scene.renderer.render(world.camera, T0)["rgb"])
    assert len(calls) == 2  # the late read, then the fresh render
    x, y, yaw = world.agent_pose_house()
    fresh = scene.renderer.render(world.camera, level_camera_pose(x, y, world.settings.camera_height, yaw))
    assert np.array_equal(later[-1].rgb, fresh["rgb"]) and first.rgb.dtype == np.uint8


def test_a_cached_frame_serves_its_colour_unshaded_and_the_cache_counts_its_hits_bytes(world, monkeypatch):
    ep = world.episodes()[0]
    world.reset(ep, 0)
    scene = world.scene(ep.scene_id)
    x, y, yaw = world.agent_pose_house()
    T = level_camera_pose(x, y, world.settings.camera_height, yaw)
    cache = FrameCache(10 * 2**20)
    frame = cache.get(FrameCache.key(scene.scene_id, T), lambda: scene.renderer.render_deferred(world.camera, T))
    n = world.camera.width * world.camera.height
    # the ray caster keeps its hits (8 bytes a pixel), the rasteriser its pose; depth 4, instance 4, room 2 bytes a pixel
    held = 8 * n if world.settings.renderer == "raycast" else 96
    assert frame["rgb"].nbytes == held and cache.nbytes == 10 * n + held
    calls = _count_shading(monkeypatch)
    hit = cache.get(FrameCache.key(scene.scene_id, T), lambda: pytest.fail("a hit must not render"))
    assert calls == []
    assert np.array_equal(hit["rgb"].array(), frame["rgb"].array()) and len(calls) == 2
    assert hit["rgb"].array() is not frame["rgb"].array()  # copies: a caller's writes stay its own
    assert frame["rgb"].nbytes == 3 * n


@pytest.mark.parametrize("renderer", ["raster", "raycast"])
def test_a_run_with_oracle_perception_never_shades(tmp_path, monkeypatch, renderer):
    from aecnav_cli.episode.runner import EpisodeRunner

    calls = _count_shading(monkeypatch)
    draw = G.GLRenderer._draw
    passes = []  # the colour switch of every rasteriser pass: a one-pass frame shades with its geometry

    def recorded(self, geo, col, reverse=False):
        passes.append(col)
        return draw(self, geo, col, reverse)

    monkeypatch.setattr(G.GLRenderer, "_draw", recorded)
    cfg = load_config(ROOT / "configs" / "default.yaml", ["run.episodes=1", "sim.num_scenes=1", "sim.episodes_per_scene=1",
                                                "sim.width=160", "sim.height=120", "nav.control.max_steps=40",
                                                f"sim.renderer={renderer}"])
    runner = EpisodeRunner(cfg)
    try:
        result = runner.run(runner.episodes()[0])
    finally:
        runner.close()
    assert result["steps"] > 0 and calls == [] and not any(passes)
    assert (0 < len(passes) <= result["steps"] + 1) if renderer == "raster" else passes == []  # frames drawn (the cache serves some)
