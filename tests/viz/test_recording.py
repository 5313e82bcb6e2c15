"""Step log round trip, killed recordings, MP4 and GIF output, replay."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from aecnav_cli.errors import AecnavError
from aecnav_cli.kinds import Action
from aecnav_cli.viz import recorder as recorder_mod
from aecnav_cli.viz import replay as replay_mod
from aecnav_cli.viz import steplog as S
from aecnav_cli.viz import video as video_mod
from aecnav_cli.viz.frame import frame_size
from aecnav_cli.viz.recorder import EpisodeRecorder
from aecnav_cli.viz.replay import iter_frames, render_step, replay

from . import viz_fakes as F

needs_ffmpeg = pytest.mark.skipif(not video_mod.have_ffmpeg(), reason="imageio-ffmpeg is not installed")


def _read_png(path):
    return cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def _no_ffmpeg(monkeypatch):
    for mod in (recorder_mod, replay_mod, video_mod):
        monkeypatch.setattr(mod, "have_ffmpeg", lambda: False)


def test_step_log_round_trips_the_record(tmp_path):
    rec = EpisodeRecorder(tmp_path, "ep/1", video=False)
    F.record_episode(rec, n_steps=3)
    paths = rec.close()
    assert paths == {"log": tmp_path / "ep_1"}
    records = list(S.iter_records(paths["log"]))
    assert [r["step"] for r in records] == [0, 1, 2]
    last, live = records[-1], rec.last_record
    for key in S.ARRAY_KEYS:
        if live[key] is None:
            assert last[key] is None
        else:
            assert np.array_equal(last[key], live[key]), key
    assert np.array_equal(last["trajectory_xy"], live["trajectory_xy"])
    assert last["clusters"] == live["clusters"] and last["frontiers"] == live["frontiers"]
    assert last["detections"][1]["cluster_id"] == 1 and last["detections"][1]["confuser_label"] == "sofa"
    # the map crop holds the known obstacle at its cell
    r0, _, c0, _ = last["map"]["crop"]
    assert last["map_obstacles"][F.OBSTACLE_CELL[0] - r0, F.OBSTACLE_CELL[1] - c0]
    assert not last["map_obstacles"][F.GOAL_CELL[0] - r0, F.GOAL_CELL[1] - c0]


def test_replayed_frame_is_pixel_identical_to_the_live_frame(tmp_path):
    if not video_mod.have_ffmpeg():
        pytest.skip("live frames are rendered in MP4 mode")
    rec = EpisodeRecorder(tmp_path, "ep", video=True)
    F.record_episode(rec, n_steps=4)
    live = rec.last_frame.copy()
    rec.close()
    png = replay(rec.log_dir, frame=3)
    assert png == rec.log_dir / "frame_000003.png"
    assert np.array_equal(_read_png(png), live)


def test_killed_recording_replays_up_to_the_last_complete_step(tmp_path):
    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    F.record_episode(rec, n_steps=3)  # never closed: the process "died"
    log = rec.log_dir
    # the kill hit step 3 after its arrays were written, mid-way through its JSON line
    (log / S.ARRAYS_DIR / "000003.npz").write_bytes((log / S.ARRAYS_DIR / "000002.npz").read_bytes())
    with open(log / S.STEPS_NAME, "a") as f:
        f.write('{"step":3,"action":"MOVE_FO')
    frames = list(iter_frames(log))
    assert len(frames) == 3
    assert np.array_equal(render_step(log, 2), frames[-1])
    with pytest.raises(AecnavError, match=r"no step 3; the log holds steps 0\.\.2"):
        render_step(log, 3)


def test_a_step_line_without_its_arrays_ends_the_log(tmp_path):
    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    F.record_episode(rec, n_steps=3)
    rec.close()
    (rec.log_dir / S.ARRAYS_DIR / "000002.npz").unlink()
    assert [ln["step"] for ln in S.read_lines(rec.log_dir)] == [0, 1]


@needs_ffmpeg
def test_mp4_video_has_one_frame_per_step(tmp_path):
    import imageio.v2 as iio

    rec = EpisodeRecorder(tmp_path, "ep", video=True)
    F.record_episode(rec, n_steps=5)
    paths = rec.close()
    assert paths["video"] == tmp_path / "ep.mp4"
    reader = iio.get_reader(str(paths["video"]))
    frames = [f for f in reader]
    reader.close()
    assert len(frames) == 5 and frames[0].shape == (*frame_size(rec.header), 3)
    assert not list(tmp_path.glob(".*tmp*")), "the temp file was moved into place"


def test_gif_fallback_without_imageio_ffmpeg(tmp_path, monkeypatch):
    from PIL import Image

    _no_ffmpeg(monkeypatch)
    rec = EpisodeRecorder(tmp_path, "ep", video=True)
    F.record_episode(rec, n_steps=4)
    paths = rec.close()
    assert paths["video"] == tmp_path / "ep.gif"
    with Image.open(paths["video"]) as im:
        assert im.n_frames == 4
        h, w = frame_size(rec.header)
        assert im.size == (int(w * video_mod.GIF_SCALE), int(h * video_mod.GIF_SCALE))
    assert replay(rec.log_dir).suffix == ".gif"  # replay falls back too


def test_mp4_replay_without_imageio_ffmpeg_is_a_clear_error(tmp_path, monkeypatch):
    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    F.record_episode(rec, n_steps=2)
    rec.close()
    _no_ffmpeg(monkeypatch)
    with pytest.raises(AecnavError, match="imageio-ffmpeg"):
        replay(rec.log_dir, out=tmp_path / "x.mp4")
    assert not (tmp_path / "x.mp4").exists()


@needs_ffmpeg
def test_replay_renders_the_whole_video(tmp_path):
    import imageio.v2 as iio

    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    F.record_episode(rec, n_steps=3)
    rec.close()
    out = replay(rec.log_dir / S.STEPS_NAME, out=tmp_path / "again.mp4")
    reader = iio.get_reader(str(out))
    assert sum(1 for _ in reader) == 3
    reader.close()


def test_replay_of_a_folder_that_is_no_log_is_a_one_line_error(tmp_path):
    with pytest.raises(AecnavError, match="not a step log"):
        replay(tmp_path, frame=0)


def test_re_recording_an_episode_starts_a_fresh_log(tmp_path):
    for n in (4, 2):
        rec = EpisodeRecorder(tmp_path, "ep", video=False)
        F.record_episode(rec, n_steps=n)
        rec.close()
    assert [ln["step"] for ln in S.read_lines(tmp_path / "ep")] == [0, 1]


def test_steps_jsonl_is_plain_json_with_the_documented_fields(tmp_path):
    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    F.record_episode(rec, n_steps=1)
    rec.close()
    line = json.loads((rec.log_dir / S.STEPS_NAME).read_text().splitlines()[0])
    for key in ("step", "action", "stage_ms", "pose", "gate", "map", "frontiers", "frontier_path", "viewpoints",
                "plan_path", "clusters", "detections", "goals_xy", "reason", "scene_score", "stamp_s"):
        assert key in line, key
    assert line["action"] == "MOVE_FORWARD" and line["gate"]["open"] is True
    header = json.loads((rec.log_dir / S.HEADER_NAME).read_text())
    assert header["format"] == S.FORMAT and header["goal"] == "chair"


class _Encoder:
    def __init__(self):
        self.calls = 0

    def encode(self, obs):
        from aecnav_cli.kinds import Features

        self.calls += 1
        return Features(0.1, np.full((3, 4), 0.3 if self.calls % 2 else 0.01, np.float32))


class _Detector:
    def detect(self, obs, features):
        agent_det = F.FakeAgent().last_detections
        return agent_det[:1]


class _TappedAgent(F.FakeAgent):
    """An agent that keeps no last_detections/last_features: the recorder taps its backends."""

    def __init__(self):
        super().__init__()
        del self.last_features, self.last_detections
        self.encoder, self.detector = _Encoder(), _Detector()
        self.evidence.last_assignments = None  # forces the re-association fallback

    def step(self, obs):
        f = self.encoder.encode(obs)
        if f.patch_score > 0.08:  # gate
            self.detector.detect(obs, f)
        return Action.MOVE_FORWARD


def test_tap_fallback_sees_this_steps_detections_and_is_removed_at_close(tmp_path):
    agent = _TappedAgent()
    enc, det = agent.encoder, agent.detector
    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    seen = []
    for k in range(4):
        obs = F.make_obs(k)
        agent.step(obs)
        rec.add_step(k, obs, agent, Action.MOVE_FORWARD, {}, None)
        seen.append(len(rec.last_record["detections"]))
    rec.close()
    assert agent.encoder is enc and agent.detector is det
    # step 0 happens before the tap exists; then the gate opens on odd encoder calls only
    assert seen == [0, 0, 1, 0]


def test_a_run_that_does_not_record_imports_no_recording_code():
    import subprocess
    import sys

    code = ("import sys, aecnav_cli.episode.runner, aecnav_cli.bench.executors; "
            "bad = [m for m in sys.modules if m.startswith('aecnav_cli.viz.') or m.startswith('imageio')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def _recording_peak(tmp_path, n_steps: int, video: bool) -> int:
    import gc
    import tracemalloc

    agent = F.FakeAgent()
    rec = EpisodeRecorder(tmp_path / f"n{n_steps}", "ep", video=video)
    F.record_episode(rec, 2, agent)  # the first steps open the log and the video writer
    gc.collect()
    tracemalloc.start()
    try:
        for k in range(2, n_steps):
            rec.add_step(k, F.make_obs(k % 4), agent, Action.MOVE_FORWARD, {"sensing": 1.0}, None)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
        rec.close()
    return peak


@pytest.mark.parametrize("video", [False, True])
def test_recording_memory_does_not_grow_with_episode_length(tmp_path, video):
    if video and not video_mod.have_ffmpeg():
        pytest.skip("imageio-ffmpeg is not installed")
    p_short, p_long = _recording_peak(tmp_path, 6, video), _recording_peak(tmp_path, 26, video)
    # One retained frame (RGB panel + rendered video frame) is over 0.5 MB here: keeping the 20 extra
    # steps' frames would add 10 MB. The recorder keeps a pose per step (about 100 bytes).
    assert p_long - p_short < 1_000_000, (p_short, p_long)
