"""Small ablations say when their houses are too few, and a subset can be spread over the houses."""

from __future__ import annotations

from pathlib import Path

import pytest

from aecnav_cli.bench.ablate import MIN_HOUSES, house_warning
from aecnav_cli.episode.runner import select_episodes
from aecnav_cli.kinds import EpisodeSpec

ROOT = Path(__file__).resolve().parents[2]


def _specs(houses: str) -> list[EpisodeSpec]:
    return [EpisodeSpec(f"{h}{i}", h, "chair", (0.0, 0.0, 0.0), 0.0) for i, h in enumerate(houses)]


def test_spread_takes_the_houses_in_turn_and_a_longer_run_extends_a_shorter_one():
    specs = _specs("AAABBC")
    assert [s.episode_id for s in select_episodes(specs, 4)] == ["A0", "A1", "A2", "B3"]
    spread = [s.episode_id for s in select_episodes(specs, 4, spread_houses=True)]
    assert spread == ["A0", "B3", "C5", "A1"]
    assert [s.episode_id for s in select_episodes(specs, None, spread_houses=True)][:4] == spread
    assert len(select_episodes(specs, None, spread_houses=True)) == 6


def test_the_warning_names_the_houses_and_stops_at_enough_of_them():
    few = [{"houses": 1, "n": 4}, {"houses": 1, "n": 4}]
    warn = house_warning(few)
    assert warn is not None and "4 episodes come from 1 house" in warn and "--spread-houses" in warn
    assert house_warning([{"houses": MIN_HOUSES, "n": 10}]) is None


def test_aecnav_ablate_on_four_episodes_of_one_house_warns_in_the_terminal_and_the_report(tmp_path):
    """The default set's first four episodes are all in house 000 (tiny frames, 6-step budget)."""
    from typer.testing import CliRunner

    from aecnav_cli.commands.cli import app

    grid = tmp_path / "grid.yaml"
    grid.write_text("base: full\nvariants:\n  - {name: no gate, set: {nav.gate.enabled: false}}\n")
    out = tmp_path / "abl"
    res = CliRunner().invoke(app, ["ablate", "-c", str(ROOT / "configs" / "default.yaml"), "-g", str(grid), "-n", "4",
                                   "-o", str(out), "--set", "sim.width=64", "--set", "sim.height=48",
                                   "--set", "nav.control.max_steps=6", "--set", "run.workers=1"])
    assert res.exit_code == 0, res.output
    flat = " ".join(res.output.split())
    assert "warning: the 4 episodes come from 1 house" in flat
    assert "warning: the 4 episodes come from 1 house" in (out / "table.md").read_text()
    res = CliRunner().invoke(app, ["report", str(out)])
    assert res.exit_code == 0, res.output
    assert "warning: the 4 episodes come from 1 house" in (out / "report.html").read_text()


@pytest.mark.slow
def test_spread_houses_gives_the_default_set_one_house_per_episode():
    from aecnav_cli.bench.benchmark import list_episodes
    from aecnav_cli.config import load_config

    cfg = load_config(ROOT / "configs" / "default.yaml", ["run.episodes=5", "run.spread_houses=true"])
    assert len({s.scene_id for s in list_episodes(cfg)}) == 5
    plain = load_config(ROOT / "configs" / "default.yaml", ["run.episodes=5"])
    assert len({s.scene_id for s in list_episodes(plain)}) == 1
