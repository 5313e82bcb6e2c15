"""--record-frames files are streamed to disk: same .npz as before, memory flat in the episode length."""

from __future__ import annotations

import gc
import tracemalloc

import numpy as np

from aecnav_cli.episode.framefile import FrameFileWriter
from aecnav_cli.kinds import CameraIntrinsics, EpisodeSpec, Observation

CAM = CameraIntrinsics.from_hfov(64, 48, 79.0)


def spec() -> EpisodeSpec:
    return EpisodeSpec("e/1", "s", "chair", (0.0, 0.0, 0.0), 0.0)


def obs(i: int) -> Observation:
    rng = np.random.default_rng(i)
    T = np.eye(4)
    T[0, 3] = 0.1 * i
    return Observation(rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), rng.random((48, 64), dtype=np.float32) * 5,
                       CAM, T)


def test_streamed_file_holds_every_frame_in_the_old_format(tmp_path):
    w = FrameFileWriter(tmp_path / "ep.npz")
    frames = [obs(i) for i in range(7)]
    for i, o in enumerate(frames):
        w.add(o, 0.1 * i if i % 2 else float("nan"))
    assert not (tmp_path / "ep.npz").exists()  # nothing at the target before save
    w.save(tmp_path / "ep.npz", spec())
    with np.load(tmp_path / "ep.npz") as z:
        assert z["depth"].dtype == np.float32 and z["depth"].shape == (7, 48, 64)
        assert np.array_equal(z["depth"], np.stack([o.depth_m for o in frames]))
        assert np.array_equal(z["rgb"], np.stack([o.rgb for o in frames]))
        assert np.array_equal(z["pose"], np.stack([o.pose_world_from_cam for o in frames]))
        assert np.isnan(z["scene_score"][0]) and z["scene_score"][3] == np.float32(0.3)
        assert float(z["fx"]) == CAM.fx and int(z["width"]) == 64 and str(z["episode_id"]) == "e/1"
    assert [p.name for p in tmp_path.iterdir()] == ["ep.npz"], "temp files were left behind"


def test_an_episode_without_frames_still_writes_a_readable_file(tmp_path):
    FrameFileWriter(tmp_path / "ep.npz").save(tmp_path / "ep.npz", spec())
    with np.load(tmp_path / "ep.npz") as z:
        assert z["depth"].shape == (0, 0, 0) and z["rgb"].shape == (0, 0, 0, 3) and z["pose"].shape == (0, 4, 4)


def test_a_writer_dropped_without_save_removes_its_temp_files(tmp_path):
    w = FrameFileWriter(tmp_path / "ep.npz")
    w.add(obs(0), 0.0)
    del w
    gc.collect()
    assert list(tmp_path.iterdir()) == []


def _peak_bytes(tmp_path, n: int) -> int:
    w = FrameFileWriter(tmp_path / f"{n}.npz")
    frames = [obs(i) for i in range(2)]
    gc.collect()
    tracemalloc.start()
    for i in range(n):
        w.add(frames[i % 2], 0.0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    w.abort()
    return peak


def test_memory_does_not_grow_with_the_number_of_frames(tmp_path):
    frame_bytes = 48 * 64 * (3 + 4)
    p20, p200 = _peak_bytes(tmp_path, 20), _peak_bytes(tmp_path, 200)
    # Holding the frames would add 180 frames' worth (about 3.9 MB); streaming adds a float per frame.
    assert p200 - p20 < 10 * frame_bytes, (p20, p200)
