"""The example third-party plugin (examples/aecnav-example-plugin): its encoder, sim and detector
pass the conformance checker, and the sim and detector run the real agent through `aecnav run`."""

from __future__ import annotations

import importlib
import json
import re
import sys

import numpy as np
import pytest

from aecnav_cli.checker import check_backend, check_observation
from aecnav_cli.kinds import Action, Features
from aecnav_cli.registry import Registry

from tests.foundation.test_cli import REPO, fake_distribution, run_cli

EXAMPLE = REPO / "examples" / "aecnav-example-plugin"


@pytest.fixture
def example(monkeypatch):
    """The example package importable, as an installed plugin would be."""
    monkeypatch.syspath_prepend(str(EXAMPLE))
    for name in [m for m in sys.modules if m == "aecnav_example" or m.startswith("aecnav_example.")]:
        monkeypatch.delitem(sys.modules, name)
    return importlib.import_module("aecnav_example")


@pytest.fixture
def registry(example):
    reg = Registry()
    reg.add_module(example, "example", "aecnav-example-plugin", "0.1.0")
    return reg


@pytest.mark.parametrize("kind, name", [("encoder", "color-prior"), ("sim", "one-room"), ("detector", "color-blob")])
def test_example_backends_pass_the_conformance_checker(registry, kind, name):
    report = check_backend(kind, name, registry=registry)
    assert report.ok, report.failed


def test_one_room_frames_agree_with_their_ground_truth(example):
    """Object pixels, back-projected through depth and pose, land on their object's box."""
    from aecnav_example.room import BOX_HEIGHT_M, OneRoomWorld

    world = OneRoomWorld(example.OneRoomSettings())
    episode = world.episodes()[1]
    obs = world.reset(episode, seed=0)
    assert np.allclose(obs.pose_world_from_cam[:2, 3], 0.0)  # observations are in the episode frame
    room_from_episode = np.linalg.inv(world._ep["ep_from_room"])
    seen = set()
    for _ in range(12):  # a full turn sees every object of the room
        check_observation(obs)
        ids, depth, cam = obs.truth.instance_ids, obs.depth_m, obs.camera
        v, u = np.nonzero((ids > 0) & (depth > 0))
        z = depth[v, u]
        pts_cam = np.stack([(u - cam.cx) / cam.fx * z, (v - cam.cy) / cam.fy * z, z, np.ones_like(z)])
        pts = (room_from_episode @ obs.pose_world_from_cam @ pts_cam)[:3].T
        box = world.boxes[ids[v, u] - 1]
        assert np.all((pts[:, 0] > box[:, 0] - 0.03) & (pts[:, 0] < box[:, 2] + 0.03))
        assert np.all((pts[:, 1] > box[:, 1] - 0.03) & (pts[:, 1] < box[:, 3] + 0.03))
        assert np.all((pts[:, 2] > -0.03) & (pts[:, 2] < BOX_HEIGHT_M + 0.03))
        seen |= set(np.unique(ids[v, u]).tolist())
        obs = world.act(Action.TURN_LEFT)
    assert {obs.truth.categories[i] for i in seen} == set(example.OneRoomSettings().objects)


def test_color_blob_finds_the_goal_and_only_the_goal(example):
    from aecnav_example.detector import ColorBlobDetector
    from aecnav_example.room import OneRoomWorld

    world = OneRoomWorld(example.OneRoomSettings())
    detector = ColorBlobDetector(example.ColorBlobSettings())
    detector.reset("Chair", ["plant"], 0)
    obs = world.reset(world.episodes()[0], seed=0)
    found = 0
    for _ in range(12):
        chair = [i for i, c in obs.truth.categories.items() if c == "chair"][0]
        for det in detector.detect(obs, Features(scene_score=0.0)):
            assert np.mean(obs.truth.instance_ids[det.mask] == chair) > 0.9
            assert det.goal_score > det.confuser_score + 0.1
            found += 1
        obs = world.act(Action.TURN_LEFT)
    assert found >= 1


def test_example_sim_and_detector_run_the_agent_with_a_target(tmp_path):
    site = fake_distribution(tmp_path / "site", "aecnav-example-plugin", {"example": "aecnav_example"}, {})
    env = {"PYTHONPATH": f"{site}:{EXAMPLE}"}
    assert run_cli("check", "sim", "one-room", env=env).returncode == 0
    out = tmp_path / "run"
    proc = run_cli("run", "-c", "configs/default.yaml", "--set", "sim.type=one-room", "--set", "detector.type=color-blob",
                   "--target", "plants", "-n", "2", "-w", "1", "--set", "nav.control.max_steps=120", "-o", str(out), env=env)
    assert proc.returncode == 0, proc.stderr
    recs = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert [r["object_category"] for r in recs] == ["plant", "plant"]
    assert all(r["error"] is None for r in recs)
    assert any(r["success"] for r in recs), [r["failure_cause"] for r in recs]


def test_plugins_md_links_resolve_and_name_the_example_backends():
    doc = REPO / "docs" / "plugins.md"
    text = doc.read_text()
    for link in re.findall(r"\]\(([^)#]+)", text):
        assert (doc.parent / link).exists(), link
    for name in ("color-blob", "one-room", "color-prior", "target_categories", "soft_spl", "instance_ids"):
        assert name in text
