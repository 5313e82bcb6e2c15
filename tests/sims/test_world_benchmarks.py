"""The embedded world's benchmarks: the LRU replay of benchmarks/frame_cache.py, and sim_speed end to end."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_lru_replay_counts_hits_per_episode_at_each_capacity():
    fc = _load("frame_cache")
    keys = {"ep0": ["A", "B", "A", "A", "C", "A"], "ep1": ["A"]}  # the LRU starts empty in each episode
    assert fc.lru_hit_rate(keys, 1) == pytest.approx(1 / 7)  # only the immediate repeat
    assert fc.lru_hit_rate(keys, 2) == pytest.approx(3 / 7)  # A-B-A, A-A, then A after C
    assert fc.lru_hit_rate(keys, 256) == pytest.approx(3 / 7)


def test_rounded_key_recovers_the_pose_in_mm_and_microradians():
    from aecnav_plugins.sims.procedural.framecache import FrameCache
    from aecnav_cli.datasets.frames import level_camera_pose

    fc = _load("frame_cache")
    scene, x_mm, y_mm, yaw_urad = fc._rounded(FrameCache.key("s", level_camera_pose(1.2344, 2.5, 0.88, -2.75)))
    assert (scene, x_mm, y_mm, yaw_urad) == ("s", 1234, 2500, -2750000)


@pytest.mark.slow
def test_sim_speed_runs_and_matches_the_renderer_of_head():
    out = subprocess.run([sys.executable, str(BENCH / "sim_speed.py"), "--width", "48", "--height", "36", "--steps", "4",
                          "--scenes", "1", "--against", "HEAD", "--compare", "raster,raycast,naive"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["benchmark"] == "sim_speed" and result["steps"] == 4 and result["frame_cache_mb"] == 0
    assert result["against"]["identical_frames"] is True and result["against"]["renders"] == 4
    c = result["compare"]  # the renderers side by side, each the class it names
    want = {"raster": "GLRenderer", "raycast": "Renderer", "naive": "Renderer"}
    if result["renderer_class"] != "GLRenderer":  # no OpenGL through EGL here: the rasteriser fell back
        want["raster"] = "Renderer"
    assert {k: c[k]["renderer_class"] for k in want} == want
    assert c["step_over_naive"] == pytest.approx(c["raster"]["step_ms_median"] / c["naive"]["step_ms_median"], abs=2e-3)
    assert all(c[k]["step_ms_median"] > 0 for k in want)


def test_sim_speed_names_an_unknown_renderer_to_compare():
    out = subprocess.run([sys.executable, str(BENCH / "sim_speed.py"), "--compare", "raster,vulkan"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--compare: unknown renderer(s) ['vulkan']" in out.stderr


def _last_json(args: list[str]) -> dict:
    out = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600, cwd=BENCH.parent)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_renderer_diff_counts_fewer_differences_when_the_ray_caster_casts_every_pixel():
    pytest.importorskip("moderngl")
    from aecnav_plugins.sims.procedural.glcontext import gl_available

    if not gl_available()[0]:
        pytest.skip("the rasteriser needs OpenGL through EGL")
    args = [str(BENCH / "renderer_diff.py"), "--layout", "flat", "--houses", "2", "--poses", "6"]
    adaptive, exact = _last_json(args), _last_json(args + ["--every-pixel"])
    assert adaptive["pixels"] == exact["pixels"] == 2 * 6 * 160 * 120
    assert 0 <= exact["ids_differ"] <= adaptive["ids_differ"] < 0.01 * adaptive["pixels"]
    assert sum(c for _, _, c in adaptive["pairs"]) <= adaptive["ids_differ"]


def test_diagnostics_cost_times_every_step_of_the_episodes():
    got = _last_json([str(BENCH / "diagnostics_cost.py"), "--episodes", "1", "--size", "96x72"])
    assert got["steps"] > 0 and 0 < got["add_step_ms_median"] <= got["add_step_ms_p95"]
    assert 0 < got["share_of_episode_cpu"] < 1
