"""benchmarks/semantic_headroom.py: its perfect priors really replace S(f) in the explorer."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.episode.runner import EpisodeRunner
from aecnav_cli.config import load_config

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def headroom():
    spec = importlib.util.spec_from_file_location("semantic_headroom", ROOT / "benchmarks" / "semantic_headroom.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("source", ["true", "room"])
def test_the_perfect_priors_are_the_s_the_explorer_scores(headroom, source):
    cfg = load_config(ROOT / "configs" / "default.yaml", ["sim.width=64", "sim.height=48", "nav.control.max_steps=40"])
    with EpisodeRunner(cfg) as runner:
        make = headroom._true_semantic_explorer if source == "true" else headroom._room_prior_explorer
        runner.agent.explorer = make(cfg.nav, runner.world)
        seen = []
        real = runner.agent.explorer.semantic_values
        runner.agent.explorer.semantic_values = lambda maps, targets: seen.append((maps, targets.copy())) or real(maps, targets)
        episode = runner.episodes()[0]
        result = runner.run(episode)
        assert result["error"] is None and seen, "the explorer never asked for S"
        frontiers = runner.agent.explorer.frontiers
        assert frontiers
        maps, _ = seen[-1]
        world = runner.world
        for f in frontiers:
            xy = maps.cell_to_world(f.target_cell)
            if source == "true":
                d = world.geodesic_to_goal(xy)
                expected = -d if np.isfinite(d) else -headroom.UNREACHABLE_M
            else:
                expected = headroom.ROOM_PRIOR_S.get(world.goal_room_hops(xy), 0.0)
            assert f.semantic == pytest.approx(expected)
        if source == "true":  # a geodesic distance, not a value-map reading in [0, 1]
            assert min(f.semantic for f in frontiers) < -0.5
