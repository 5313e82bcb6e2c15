"""The planner takes the same decisions as before the incremental planner, on recorded episodes.

``golden/decisions.npz`` holds four episodes of the default procedural set at 160x120 (frames and
the decisions the code of 2026-12-15 took on them; ``golden/make_decision_trace.py`` wrote it).
Replayed through today's maps, explorer and controller with the settings of that code (max readout,
min-max S, every frontier scored), every frame must choose the same frontier target and action, and
score the same frontiers with the same G, C and S. The two long episodes are in the slow job.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.nav.params import ExploreConfig

from .replay import camera_of, replay

GOLDEN = Path(__file__).with_name("golden") / "decisions.npz"


def old_rule() -> ExploreConfig:
    """The selection rule the golden was recorded with (issue 14 made median + floored the default; issue 13
    counted the viewpoints back from the frontier end and capped the frontiers scored)."""
    fields = ExploreConfig.model_fields
    kw = {k: v for k, v in (("semantic_readout", "max"), ("semantic_norm", "minmax"), ("viewpoint_anchor", "agent"),
                            ("max_candidates", 0)) if k in fields}
    return ExploreConfig(**kw)


def _check(eid: str) -> None:
    z = np.load(GOLDEN)
    p = f"{eid}/"
    ep = {k[len(p):]: z[k] for k in z.files if k.startswith(p)}
    got = replay(ep["depth_mm"].astype(np.float32) / 1000.0, ep["pose"], ep["scene_score"], camera_of(ep), old_rule())
    differ = np.flatnonzero((got["target"] != ep["target"]).any(axis=1) | (got["action"] != ep["action"]))
    assert differ.size == 0, f"{eid}: {differ.size} of {len(ep['action'])} frames decide differently, first at frame {differ[:5]}"
    assert np.array_equal(got["n_frontiers"], ep["n_frontiers"])
    want, have = ep["frontiers"], got["frontiers"]
    assert have.shape == want.shape
    assert np.array_equal(have[:, :3], want[:, :3])  # frame and target cell
    np.testing.assert_allclose(have[:, 3:], want[:, 3:], rtol=0, atol=1e-6)  # G, C (m), S


@pytest.mark.parametrize("eid", ["000_000", "007_003"])
def test_replayed_episodes_take_the_recorded_decisions(eid):
    _check(eid)


@pytest.mark.slow
@pytest.mark.parametrize("eid", ["004_007", "008_003"])
def test_long_replayed_episodes_take_the_recorded_decisions(eid):
    _check(eid)


def test_the_replay_notices_a_different_rule():
    """The comparison has teeth: a planner without the path-cost term decides differently."""
    z = np.load(GOLDEN)
    p = "007_003/"
    ep = {k[len(p):]: z[k] for k in z.files if k.startswith(p)}
    n = 60
    cfg = old_rule().model_copy(update={"lambda_dist": 0.0})
    got = replay(ep["depth_mm"][:n].astype(np.float32) / 1000.0, ep["pose"][:n], ep["scene_score"][:n], camera_of(ep), cfg)
    assert (got["target"] != ep["target"][:n]).any()
