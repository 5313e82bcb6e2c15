"""`aecnav run --target` and `aecnav find`: a target by name, mapped to the world's category."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.errors import ConfigError
from aecnav_cli.config.targets import default_config_path, resolve_world_target, world_categories

from tests.foundation.test_cli import REPO, run_cli

# a small, fast world: the target mapping is under test, not the method
FAST = ["--set", "sim.width=64", "--set", "sim.height=48", "--set", "sim.num_scenes=3",
        "--set", "nav.control.max_steps=3", "--workers", "1"]


def _episodes(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def test_run_with_target_runs_episodes_of_that_category(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("run", "--config", "configs/default.yaml", "--target", "Coffee Machines", "--episodes", "3",
                   *FAST, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    recs = _episodes(out)
    assert len(recs) == 3
    assert {r["object_category"] for r in recs} == {"coffee_machine"}
    assert "coffee_machine" in (out / "config.yaml").read_text()


def test_misspelt_target_is_one_line_with_a_suggestion(tmp_path):
    proc = run_cli("run", "--config", "configs/default.yaml", "--target", "cofee machine", "--out", str(tmp_path / "r"))
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "did you mean 'coffee machine'?" in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "r").exists()


def test_find_runs_the_builtin_default_config(tmp_path):
    out = tmp_path / "find"
    proc = run_cli("find", "tv", "--episodes", "1", *FAST, "--out", str(out), cwd=tmp_path)  # no configs/ here
    assert proc.returncode == 0, proc.stderr
    assert [r["object_category"] for r in _episodes(out)] == ["tv_monitor"]


def test_target_with_resume_is_refused(tmp_path):
    proc = run_cli("run", "--resume", str(tmp_path), "--target", "chair")
    assert proc.returncode == 2 and "--target starts a new run" in proc.stderr


def test_builtin_default_is_the_repository_default():
    from aecnav_cli.config import load_config

    assert load_config(default_config_path()).to_data() == load_config(REPO / "configs/default.yaml").to_data()


# --- the convention by which a world offers its categories ------------------------------------


def test_category_outside_the_goal_set_is_accepted_when_the_world_validates_it():
    pytest.importorskip("aecnav_plugins.sims.procedural.settings")
    from aecnav_plugins.sims.procedural.settings import ProceduralSettings

    settings = ProceduralSettings()
    assert "refrigerator" not in settings.goal_categories
    assert resolve_world_target("Fridges", settings) == "refrigerator"
    with pytest.raises(ConfigError, match="did you mean 'coffee machine'"):
        resolve_world_target("cofee machine", settings)


class _Declared(BaseModel):
    model_config = ConfigDict(extra="forbid")
    goal_categories: tuple[str, ...] = Field(("mug",), description="goals")

    def target_categories(self):
        return ("mug", "water_refill_station")


class _NoTargets(BaseModel):
    model_config = ConfigDict(extra="forbid")
    speed: float = Field(1.0, description="speed")


def test_declared_target_categories_win_over_the_goal_set():
    assert world_categories(_Declared()) == ["mug", "water_refill_station"]
    assert resolve_world_target("water refill stations", _Declared()) == "water_refill_station"
    with pytest.raises(ConfigError, match="no category"):
        resolve_world_target("kettle", _Declared())  # a declared list is the whole list: no validator fallback


def test_world_without_goal_categories_takes_no_target():
    with pytest.raises(ConfigError, match="takes no target"):
        world_categories(_NoTargets())


class _Unchecked(BaseModel):
    model_config = ConfigDict(extra="forbid")
    goal_categories: tuple[str, ...] = Field(("chair", "coffee_machine"), description="goals, not checked")


def test_a_validator_that_checks_nothing_cannot_vouch_for_a_misspelling():
    assert resolve_world_target("Coffee machines", _Unchecked()) == "coffee_machine"
    with pytest.raises(ConfigError, match="did you mean 'coffee machine'"):
        resolve_world_target("cofee machine", _Unchecked())
