"""The conformance checker catches contract violations."""

from __future__ import annotations

import sys
import types

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.checker import check_backend
from aecnav_cli.hookspecs import hookimpl
from aecnav_cli.kinds import Detection, Detector, Encoder, Features
from aecnav_cli.registry import Registry


class S(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    wrong: bool = Field(False, description="break the contract on purpose")


class GoodEncoder(Encoder):
    def __init__(self, settings):
        self.settings = settings

    def reset(self, goal, confusers, seed):
        pass

    def encode(self, obs):
        grid = np.zeros((4, 4), np.float32) if not self.settings.wrong else np.zeros(4, np.float32)
        return Features(scene_score=0.1, patch_scores=grid)


class BadMaskDetector(Detector):
    def __init__(self, settings):
        pass

    def reset(self, goal, confusers, seed):
        pass

    def detect(self, obs, features):
        return [Detection(mask=np.zeros((3, 3), bool), goal_score=0.9, confuser_score=0.1)]


def _registry():
    mod = types.ModuleType("checker_fixture")
    mod.GoodEncoder, mod.BadMaskDetector = GoodEncoder, BadMaskDetector
    sys.modules["checker_fixture"] = mod

    @hookimpl
    def register_backends(register):
        register("encoder", "good", settings=S, factory="checker_fixture:GoodEncoder", description="")
        register("detector", "badmask", settings=S, factory="checker_fixture:BadMaskDetector", description="")

    mod.register_backends = register_backends
    reg = Registry()
    reg.add_module(mod, name="fixture")
    return reg


def test_conforming_encoder_passes():
    report = check_backend("encoder", "good", registry=_registry())
    assert report.ok, report.failed


def test_wrong_patch_grid_shape_fails():
    report = check_backend("encoder", "good", {"wrong": True}, registry=_registry())
    assert any("2-D" in line for line in report.failed)


def test_mask_at_wrong_resolution_fails():
    report = check_backend("detector", "badmask", registry=_registry())
    assert any("mask must be (H, W) bool" in line for line in report.failed)


def test_unknown_backend_is_reported_not_raised():
    report = check_backend("encoder", "nope", registry=_registry())
    assert not report.ok and "unknown encoder type 'nope'" in report.failed[0]


class BlindDetector(Detector):
    """Keeps every contract and never detects anything."""

    def __init__(self, settings):
        pass

    def reset(self, goal, confusers, seed):
        pass

    def detect(self, obs, features):
        return []


def test_a_detector_that_never_detects_is_warned_about_on_frames_that_show_its_goal():
    mod = types.ModuleType("checker_blind")
    mod.BlindDetector = BlindDetector
    sys.modules["checker_blind"] = mod

    @hookimpl
    def register_backends(register):
        register("detector", "blind", settings=S, factory="checker_blind:BlindDetector", description="")

    mod.register_backends = register_backends
    reg = Registry()
    reg.add_module(mod, name="blind")
    report = check_backend("detector", "blind", registry=reg)
    assert report.ok  # every contract holds ...
    assert any("frames whose ground truth shows the goal" in p for p in report.passed)
    assert len(report.warnings) == 1 and "returned nothing on 6 of 6 frames" in report.warnings[0]  # ... and it is named


def test_the_goal_frames_show_their_goal_and_the_oracle_detector_finds_it():
    from aecnav_cli.checker import GOAL_FRAMES, MIN_GOAL_FRACTION, goal_fraction, goal_frames
    from aecnav_cli.registry import get_registry

    shots = goal_frames(get_registry())
    assert len(shots) == GOAL_FRAMES and len({g for g, _ in shots}) > 1
    assert all(goal_fraction(obs, goal) >= MIN_GOAL_FRACTION for goal, obs in shots)
    report = check_backend("detector", "oracle")
    assert report.ok and not report.warnings, report.warnings
