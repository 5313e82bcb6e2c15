"""A real recorded episode: the procedural world, oracle perception, the AECNav agent (slow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.viz import steplog as S
from aecnav_cli.viz.frame import frame_size
from aecnav_cli.viz.replay import render_step

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "default.yaml"


@pytest.mark.slow
def test_recorded_default_episode_replays_every_step(tmp_path):
    from aecnav_cli.config import load_config
    from aecnav_cli.episode.record import record_one

    cfg = load_config(CONFIG, ["sim.width=160", "sim.height=120", "run.episodes=1"])
    out = record_one(cfg, tmp_path, episode=0, max_steps=20, video=False)
    header = S.read_header(out["log"])
    lines = S.read_lines(out["log"])
    assert [ln["step"] for ln in lines] == list(range(out["steps"]))
    assert lines[0]["reason"] == "initial spin" and lines[-1]["map"]["crop"] is not None
    assert len(lines[-1]["goals_xy"]) >= 1  # the procedural world reports its goal instances
    frame = render_step(out["log"], lines[-1]["step"])
    assert frame.shape == (*frame_size(header), 3)
    assert np.ptp(frame[:, header["render"]["left_w"]:]) > 100  # the map panel is not blank
