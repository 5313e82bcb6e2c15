"""Frames files (load/save/validation) and the step-latency benchmark's summary line."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.nav._grid_frames import load_frames, save_frames, synthetic_walk

from .grids import CAMERA

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "step_latency.py"


def bench_module():
    spec = importlib.util.spec_from_file_location("step_latency", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def small_walk(n: int) -> dict:
    return synthetic_walk(n, width=CAMERA.width, height=CAMERA.height)


def test_frames_round_trip(tmp_path):
    f = small_walk(3)
    path = tmp_path / "walk.npz"
    save_frames(path, f["depth"], f["pose"], f["camera"], f["scene_score"])
    g = load_frames(path)
    assert np.array_equal(g["depth"], f["depth"]) and np.allclose(g["pose"], f["pose"])
    assert g["camera"] == f["camera"] and np.allclose(g["scene_score"], f["scene_score"]) and g["rgb"] is None
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


@pytest.mark.parametrize(
    "arrays, message",
    [
        ({"pose": np.zeros((2, 4, 4)), "fx": 1, "fy": 1, "cx": 0, "cy": 0}, "lacks depth"),
        ({"depth": np.zeros((2, 4, 5)), "pose": np.zeros((3, 4, 4)), "fx": 1, "fy": 1, "cx": 0, "cy": 0}, r"pose must be \(2, 4, 4\)"),
        ({"depth": np.zeros((4, 5)), "pose": np.zeros((4, 4)), "fx": 1, "fy": 1, "cx": 0, "cy": 0}, "depth must be"),
        ({"depth": np.zeros((1, 4, 5)), "pose": np.zeros((1, 4, 4)), "fx": [1, 2], "fy": 1, "cx": 0, "cy": 0}, "fx must be"),
        ({"depth": np.zeros((1, 4, 5)), "pose": np.zeros((1, 4, 4)), "fx": 1, "fy": 1, "cx": 0, "cy": 0,
          "rgb": np.zeros((1, 4, 5), np.uint8)}, "rgb must be"),
    ],
)
def test_bad_frames_files_give_one_line_errors(tmp_path, arrays, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(ValueError, match=message) as e:
        load_frames(path)
    assert "\n" not in str(e.value)


def test_missing_or_unreadable_frames_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_frames(tmp_path / "nope.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        load_frames(tmp_path / "junk.npz")


def test_benchmark_replays_any_valid_file_and_ends_with_a_json_line(tmp_path, capsys):
    f = small_walk(8)
    path = tmp_path / "walk.npz"
    save_frames(path, f["depth"], f["pose"], f["camera"])  # no scene_score, no rgb
    assert bench_module().main([str(path), "--size-cells", "400", "--warmup", "1"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    out = json.loads(last)
    assert out["frames"] == 8 and set(out["stages"]) == {"evidence", "mapping", "planning"}
    for v in out["stages"].values():
        assert 0 <= v["median_ms"] <= v["p95_ms"] <= v["p99_ms"]
    assert out["total_median_ms"] > 0


def test_benchmark_rejects_a_bad_file_with_exit_code_2(tmp_path, capsys):
    assert bench_module().main([str(tmp_path / "missing.npz")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_benchmark_synthesises_its_own_walk(tmp_path, capsys):
    saved = tmp_path / "walk.npz"
    assert bench_module().main(["--synthetic", "6", "--save", str(saved), "--size-cells", "400", "--clock", "cpu"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["frames"] == 6 and out["image"] == [480, 640] and out["clock"] == "cpu"
    assert load_frames(saved)["depth"].shape == (6, 480, 640)


def test_runner_style_frames_files_load(tmp_path):
    # the episode runner's --record-frames names the range depth_min_m / depth_max_m, adds strings,
    # and writes NaN scores for frames the encoder skipped
    f = small_walk(2)
    c = f["camera"]
    path = tmp_path / "episode.npz"
    np.savez_compressed(
        path, depth=f["depth"], pose=f["pose"], rgb=np.zeros((2, c.height, c.width, 3), np.uint8),
        scene_score=np.array([0.2, np.nan], np.float32), fx=c.fx, fy=c.fy, cx=c.cx, cy=c.cy,
        width=c.width, height=c.height, depth_min_m=0.3, depth_max_m=4.0, episode_id="e0", object_category="chair",
    )
    g = load_frames(path)
    assert (g["camera"].depth_min_m, g["camera"].depth_max_m) == (pytest.approx(0.3), pytest.approx(4.0))
    assert g["rgb"].shape == (2, c.height, c.width, 3) and np.isnan(g["scene_score"][1])


def test_a_frame_without_scene_score_leaves_the_value_map_alone():
    from aecnav_cli.nav.maps import TopDownMaps
    from aecnav_cli.nav.params import MapConfig

    f = small_walk(2)
    maps = TopDownMaps(MapConfig(size_cells=300))
    maps.integrate(f["depth"][0], f["camera"], f["pose"][0], 0.4)
    before = maps.value.copy(), maps.confidence.copy()
    maps.integrate(f["depth"][1], f["camera"], f["pose"][1], float("nan"))
    assert np.array_equal(maps.value, before[0]) and np.array_equal(maps.confidence, before[1])
    assert np.isfinite(maps.value).all()
