"""The shipped baseline configs and ablation grids validate, and paper.yaml has every paper row."""

from __future__ import annotations

from pathlib import Path

import pytest

from aecnav_cli.bench.ablate import _overrides, expand, load_grid
from aecnav_cli.config import apply_overrides_to_data, read_yaml
from aecnav_cli.nav.params import NavConfig

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
GRIDS = sorted((CONFIGS / "ablations").glob("*.yaml"))
BASELINES = sorted((CONFIGS / "baselines").glob("*.yaml"))


@pytest.mark.parametrize("path", GRIDS, ids=lambda p: p.name)
def test_every_grid_row_gives_a_valid_nav_config(path):
    for row in expand(load_grid(path)):
        data = apply_overrides_to_data({"nav": {}}, _overrides(row, path))
        NavConfig.model_validate(data["nav"])  # raises on a misspelt field or a bad value


def test_paper_grid_has_every_runnable_row_of_tables_iii_to_v_and_the_fig4_grid():
    rows = expand(load_grid(CONFIGS / "ablations" / "paper.yaml"))
    sets = [r.set for r in rows]
    for expected in (
        {"nav.gate.enabled": False}, {"nav.gate.tau_gate": 0.12}, {"nav.gate.tau_gate": 0.10}, {"nav.gate.tau_gate": 0.08},
        {"nav.evidence.fusion": "none"}, {"nav.explore.lambda_info": 0.0, "nav.explore.lambda_dist": 0.0},
        {"nav.evidence.use_confuser": False, "nav.evidence.use_miss": False},
        {"nav.evidence.use_miss": False}, {"nav.evidence.use_confuser": False},
    ):
        assert expected in sets, expected
    cells = [(r.set["nav.explore.lambda_info"], r.set["nav.explore.lambda_dist"]) for r in rows if r.group == "Fig. 4"]
    assert cells == [(a, b) for a in (0.0, 0.5, 1.0, 2.0) for b in (0.0, 0.5, 1.0, 1.5, 2.0)]


def test_perception_grid_names_the_paper_backends():
    rows = expand(load_grid(CONFIGS / "ablations" / "paper-perception.yaml"))
    types = {(r.set.get("encoder.type"), r.set.get("detector.type")) for r in rows[1:]}
    assert types == {("blip2", "yolo-mobilesam"), ("c-radio-v4", "sam3")}


def _registry_or_skip():
    from aecnav_cli.registry import get_registry

    reg = get_registry()
    missing = [(k, n) for k, n in (("sim", "procedural"), ("encoder", "oracle"), ("detector", "oracle")) if n not in reg.names(k)]
    if missing:
        pytest.skip(f"built-in backends not registered yet: {missing}")
    return reg


@pytest.mark.parametrize("path", BASELINES, ids=lambda p: p.name)
def test_baseline_configs_load(path):
    from aecnav_cli.config import load_config

    reg = _registry_or_skip()
    cfg = load_config(path, registry=reg)
    assert cfg.world.type == "procedural"
    assert cfg.nav != NavConfig()  # a baseline differs from the full method


@pytest.mark.parametrize("path", sorted((CONFIGS / "sets").glob("*.yaml")), ids=lambda p: p.name)
def test_episode_set_configs_load_and_spread_over_more_houses(path):
    from aecnav_cli.config import load_config

    cfg = load_config(path, registry=_registry_or_skip())
    data = cfg.to_data()["sim"]
    assert data["num_scenes"] * data["episodes_per_scene"] >= cfg.run.episodes and data["episodes_per_scene"] <= 2
    assert cfg.nav == NavConfig()  # the method is the default one: only the episode set differs


def test_baselines_grid_swaps_in_each_baseline_config():
    path = CONFIGS / "ablations" / "baselines.yaml"
    rows = expand(load_grid(path))
    swapped = {Path(r.config).name for r in rows if r.config}
    assert swapped == {p.name for p in BASELINES}
    vlfm = next(r for r in rows if r.config and r.config.endswith("vlfm.yaml"))
    assert "nav.explore.lambda_info=0.0" in _overrides(vlfm, path) and "nav.gate.enabled=false" in _overrides(vlfm, path)


def test_baseline_configs_are_the_documented_variations():
    vlfm = read_yaml(CONFIGS / "baselines" / "vlfm.yaml")["nav"]
    assert vlfm["explore"]["lambda_info"] == vlfm["explore"]["lambda_dist"] == 0 and vlfm["evidence"]["fusion"] == "none"
    nearest = read_yaml(CONFIGS / "baselines" / "nearest-frontier.yaml")["nav"]
    assert nearest["explore"]["selection"] == "nearest" and nearest["explore"]["use_semantic"] is False
    assert read_yaml(CONFIGS / "baselines" / "apexnav-fusion.yaml")["nav"]["evidence"]["fusion"] == "average"
