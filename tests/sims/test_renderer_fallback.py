"""Where OpenGL through EGL is unavailable (macOS, a machine without Mesa's EGL), ``sim.renderer: raster``
falls back to the ray caster with a one-line notice, once per process, and the world still runs."""

import numpy as np
import pytest

from aecnav_plugins.sims.procedural import glcontext, glrender
from aecnav_plugins.sims.procedural.house import generate_house
from aecnav_plugins.sims.procedural.mesh import build_mesh
from aecnav_plugins.sims.procedural.render import Renderer
from aecnav_plugins.sims.procedural.world import ProceduralWorld


def _no_gl(monkeypatch):
    monkeypatch.setattr(glcontext, "_CTX", {})
    monkeypatch.setattr(glcontext, "_FAILED", ["OSError: libEGL.so.1: cannot open shared object file"])
    monkeypatch.setattr(glrender, "_NOTICED", [])


def test_raster_falls_back_to_the_ray_caster_with_one_notice(monkeypatch, capsys):
    _no_gl(monkeypatch)
    house = generate_house(0, 0)
    mesh = build_mesh(house)
    assert glrender.gl_available() == (False, "OSError: libEGL.so.1: cannot open shared object file")
    first = glrender.make_renderer("raster", mesh, house.grid)
    second = glrender.make_renderer("raster", mesh, house.grid)
    assert type(first) is Renderer and type(second) is Renderer
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("notice: sim.renderer 'raster' needs OpenGL 3.3 through EGL")
    assert "libEGL.so.1" in err[0] and "sim.renderer: raycast" in err[0]


@pytest.mark.slow  # builds a world of its own (about 10 s)
def test_the_world_runs_on_the_fallback(monkeypatch, capsys, small_settings):
    _no_gl(monkeypatch)
    world = ProceduralWorld(small_settings)
    try:
        ep = world.episodes()[0]
        obs = world.reset(ep, 0)
        assert type(world.scene(ep.scene_id).renderer) is Renderer
        assert obs.rgb.shape == (120, 160, 3) and np.isfinite(obs.depth_m).all()
    finally:
        world.close()
    assert "notice: sim.renderer 'raster'" in capsys.readouterr().err


def test_a_frame_asked_for_from_another_thread_comes_from_the_ray_caster():
    """A GL context is current in one thread; the Go2 emulator renders from its link's thread."""
    import threading

    from aecnav_cli.datasets.frames import level_camera_pose
    from aecnav_cli.kinds import CameraIntrinsics
    from aecnav_plugins.sims.procedural.scene import full_height_walls

    if not glrender.gl_available()[0]:
        pytest.skip("no OpenGL through EGL here")
    from aecnav_plugins.sims.procedural.navgrid import NavGrid

    house = generate_house(0, 0)
    mesh, nav = build_mesh(house), NavGrid(house)
    r = glrender.make_renderer("raster", mesh, house.grid, 1, True, full_height_walls(house), house.wall_height)
    x, y = nav.to_xy(np.argwhere(nav.navigable)[0])  # a pose the agent can take (not inside a piece of furniture)
    cam, T = CameraIntrinsics.from_hfov(64, 48, 79.0), level_camera_pose(x, y, 0.88, 0.3)
    here = r.render(cam, T)
    late = r.render_deferred(cam, T)  # drawn here, its colour read in the other thread
    there = {}
    t = threading.Thread(target=lambda: there.update(frame=r.render(cam, T), late=late["rgb"].array()))
    t.start()
    t.join(60)
    want = Renderer(mesh, house.grid, 1, True).render(cam, T)
    for ch in want:
        assert np.array_equal(there["frame"][ch], want[ch]), ch
    assert np.array_equal(there["late"], want["rgb"])
    assert np.mean(here["instance_ids"] == want["instance_ids"]) > 0.99  # and this thread's frame is the rasteriser's
