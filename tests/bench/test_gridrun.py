"""Rows of an ablation run episode by episode on shared worlds: the results of rows run one by one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aecnav_cli.bench import ablate
from aecnav_cli.bench.ablate import run_ablation
from aecnav_cli.bench.gridrun import GridRunner, VariantTask, group_key
from aecnav_cli.config import apply_overrides, load_config
from aecnav_cli.episode.runner import CLOCK_FIELDS

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["sim.width=64", "sim.height=48", "sim.num_scenes=2", "sim.episodes_per_scene=2", "nav.control.max_steps=40",
         "run.workers=2"]
GRID = """
base: full
variants:
  - {name: no gate, set: {nav.gate.enabled: false}}
  - {name: no info gain, set: {nav.explore.lambda_info: 0.0}}
  - {name: small frame cache, set: {sim.frame_cache_mb: 8}}
"""
TIMING = CLOCK_FIELDS  # clock readings, the only fields two runs of an episode may differ in


def _records(folder: Path) -> dict[str, dict]:
    out = {}
    for line in (folder / "episodes.jsonl").read_text().splitlines():
        rec = json.loads(line)
        out[rec["episode_id"]] = {k: v for k, v in rec.items() if k not in TIMING}
    return out


@pytest.fixture(scope="module")
def two_ways(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("grid")
    grid = tmp / "grid.yaml"
    grid.write_text(GRID)
    cfg = load_config(ROOT / "configs" / "default.yaml", SMALL)
    shared, alone = tmp / "shared", tmp / "alone"
    groups: list[list[str]] = []
    with pytest.MonkeyPatch.context() as mp:
        real = ablate.run_group
        mp.setattr(ablate, "run_group", lambda cfgs, folders, **kw: (groups.append([f.name for f in folders]), real(cfgs, folders, **kw)))
        run_ablation(cfg, grid, episodes=2, out_dir=shared)  # then resumed and extended to 3 below
        seen: list[tuple[str, int]] = []
        run_ablation(cfg, grid, episodes=3, out_dir=shared, progress=lambda name, d, t, r: seen.append((name, d)))
        run_ablation(cfg, grid, episodes=3, out_dir=alone, share_frames=False)
    assert groups == [["full", "no_gate", "no_info_gain"]] * 2  # the row with other sim settings ran alone, as did every row of `alone`
    return shared, alone, seen


def test_rows_run_episode_by_episode_give_the_results_of_rows_run_one_by_one(two_ways):
    shared, alone, _ = two_ways
    folders = sorted(p.name for p in (alone / "runs").iterdir())
    assert folders == sorted(p.name for p in (shared / "runs").iterdir()) and len(folders) == 4
    for name in folders:
        got, want = _records(shared / "runs" / name), _records(alone / "runs" / name)
        assert len(want) == 3 and got == want, name
        got_s, want_s = (json.loads((d / "runs" / name / "summary.json").read_text()) for d in (shared, alone))
        assert got_s["n_episodes"] == 3 and (got_s["sr"], got_s["spl"]) == (want_s["sr"], want_s["spl"])


def test_a_resumed_grid_runs_only_the_missing_episodes_and_reports_each_row(two_ways):
    _, _, seen = two_ways
    names = {n for n, _ in seen}
    assert {"full", "no gate", "no info gain", "small frame cache"} <= names
    # the three rows that share a world started at 2 of 3 episodes and got one more each
    for name in ("full", "no gate", "no info gain"):
        assert [d for n, d in seen if n == name] == [2, 3]


def test_rows_that_differ_outside_nav_do_not_share_a_world():
    cfg = load_config(ROOT / "configs" / "default.yaml", SMALL)
    assert group_key(cfg) == group_key(apply_overrides(cfg, ["nav.gate.enabled=false"]))
    assert group_key(cfg) != group_key(apply_overrides(cfg, ["sim.frame_cache_mb=8"]))
    assert group_key(cfg) != group_key(apply_overrides(cfg, ["detector.fp_rate=0"]))


def test_a_later_variant_of_an_episode_is_served_the_frames_an_earlier_one_rendered():
    cfg = load_config(ROOT / "configs" / "default.yaml", SMALL)
    cfgs = [cfg, apply_overrides(cfg, ["nav.gate.enabled=false"])]
    runner = GridRunner(cfgs, cache_frames=64)
    try:
        spec = runner.episodes()[0]
        cache = runner.world.frame_cache
        first = runner.run(VariantTask(0, spec))
        renders = cache.misses
        second = runner.run(VariantTask(1, spec))
        assert first["variant"] == 0 and second["variant"] == 1
        assert second["steps"] > 5 and cache.hits > 0
        assert cache.misses - renders < second["steps"]  # some of its frames were the first variant's
    finally:
        runner.close()


def test_the_grid_frames_benchmark_counts_repeats_in_both_orders(capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("grid_frames", ROOT / "benchmarks" / "grid_frames.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.lru_renders(list("abab"), 1) == 4 and bench.lru_renders(list("abab"), 2) == 2
    assert bench.main(["--rows", "2", "--episodes", "1", "--size", "48x36"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["rows"] == ["AECNav (full)", "no gate"] and out["frames"] > 0
    for saved in out["saved"].values():
        assert saved["episode_by_episode"] >= saved["row_after_row"]
    # both rows start with the same turn: the second is served the first's frames
    assert out["saved"]["unbounded"]["episode_by_episode"] > out["saved"]["unbounded"]["row_after_row"]
    assert bench.main(["--size", "big"]) == 2


def test_a_task_that_never_returns_is_recorded_for_its_own_variant():
    """A timed-out or crashed task's result names its variant, so it goes to that row's folder."""
    from aecnav_cli.bench.workers import failed_result

    from aecnav_cli.kinds import EpisodeSpec

    cfg = load_config(ROOT / "configs" / "default.yaml", SMALL)
    episode = EpisodeSpec("e7", "house_3", "chair", (0.0, 0.0, 0.0), 0.0)
    rec = failed_result(cfg, VariantTask(5, episode), "timeout", "ran past its limit", 12.0)
    assert rec["variant"] == 5 and rec["episode_id"] == "e7" and rec["failure_cause"] == "timeout"
    assert failed_result(cfg, episode, "timeout", "ran past its limit", 12.0).get("variant") is None
