"""Paired bootstrap, grid files, ablation tables and the offline report."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from aecnav_cli.bench.ablate import expand, load_grid, run_ablation
from aecnav_cli.bench.report import write_report
from aecnav_cli.bench.stats import clustered_bootstrap, paired_bootstrap
from aecnav_cli.errors import AecnavError

from . import bench_fakes as F


def test_paired_bootstrap_on_a_hand_made_example():
    base = np.array([1, 0, 0, 1, 0, 1, 0, 0, 1, 0] * 4)
    variant = base.copy()
    variant[[1, 2, 4, 6]] = 1  # 4 of 40 episodes flip to success: +10 points
    d = paired_bootstrap(base, variant, samples=4000, seed=3)
    assert d.diff == pytest.approx(0.1) and d.n == 40
    assert 0.0 <= d.lo < 0.1 < d.hi <= 0.2  # never below 0: no episode got worse
    again = paired_bootstrap(base, variant, samples=4000, seed=3)
    assert (again.lo, again.hi) == (d.lo, d.hi)  # seeded
    same = paired_bootstrap(base, base, samples=500, seed=0)
    assert (same.diff, same.lo, same.hi) == (0.0, 0.0, 0.0)


def test_clustered_bootstrap_widens_with_the_house_effect_and_reduces_to_the_episode_bootstrap():
    rng = np.random.default_rng(1)
    house = np.repeat(np.arange(10), 10)
    d = rng.normal(0.0, 1.0, 10)[house] + rng.normal(0.0, 0.3, 100)  # episodes of a house move together
    zero = np.zeros(100)
    naive = paired_bootstrap(zero, d, seed=0)
    by_house = clustered_bootstrap(zero, d, house, seed=0)
    assert by_house.diff == pytest.approx(d.mean()) and by_house.n == 100
    assert (by_house.hi - by_house.lo) > 2.5 * (naive.hi - naive.lo)
    # one episode per house: the same spread as the episode bootstrap
    single = clustered_bootstrap(zero, d, np.arange(100), seed=0)
    assert (single.hi - single.lo) == pytest.approx(naive.hi - naive.lo, rel=0.15)
    # houses with no episode-level spread: every resample of one house gives its mean
    same = clustered_bootstrap(np.zeros(4), np.array([1.0, 1.0, 3.0, 3.0]), ["a", "a", "b", "b"], samples=400, seed=2)
    assert 1.0 <= same.lo <= same.hi <= 3.0 and same.diff == 2.0
    again = clustered_bootstrap(zero, d, house, seed=0)
    assert (again.lo, again.hi) == (by_house.lo, by_house.hi)  # seeded
    with pytest.raises(ValueError, match="equal length"):
        clustered_bootstrap([1, 0], [1, 0], ["a"])


def test_paired_bootstrap_refuses_unpaired_inputs():
    with pytest.raises(ValueError, match="equal length"):
        paired_bootstrap([1, 0], [1, 0, 1])


GRID = """
base: full
bootstrap_samples: 500
variants:
  - {name: no gate, group: Table III, set: {nav.gate.enabled: false}}
  - {name: short budget, group: budget, set: {nav.control.max_steps: 10}}
grid:
  name: Fig. 4
  axes:
    nav.explore.lambda_info: [0.0, 1.0]
    nav.explore.lambda_dist: [0.5, 1.0]
"""


def test_grid_file_expands_base_variants_and_grid_cells(tmp_path):
    path = tmp_path / "grid.yaml"
    path.write_text(GRID)
    rows = expand(load_grid(path))
    assert [r.name for r in rows[:3]] == ["full", "no gate", "short budget"]
    cells = [r.set for r in rows[3:]]
    assert cells == [{"nav.explore.lambda_info": a, "nav.explore.lambda_dist": b} for a in (0.0, 1.0) for b in (0.5, 1.0)]
    assert all(r.group == "Fig. 4" for r in rows[3:])


@pytest.mark.parametrize("text, match", [
    ("variants: [{name: a, sett: {}}]", "sett"),
    ("variants: [{name: a}, {name: a}]", "unique"),
    ("grid: {axes: {}}", "at least one axis"),
    ("variants: [oops", "not valid YAML"),
    ("seeds: []", "seeds"),
    ("seeds: [1, 1]", "each seed once"),
    ("seeds: [a]", "seeds"),
])
def test_bad_grid_files_fail_in_one_line(tmp_path, text, match):
    path = tmp_path / "grid.yaml"
    path.write_text(text)
    with pytest.raises(AecnavError, match=match) as info:
        load_grid(path)
    assert "\n" not in str(info.value)


@pytest.fixture(scope="module")
def ablation(tmp_path_factory):
    out = tmp_path_factory.mktemp("abl")
    grid = out / "grid.yaml"
    grid.write_text(GRID)
    seen = []
    table = run_ablation(F.fake_config(max_steps=30), grid, episodes=6, out_dir=out / "result",
                         progress=lambda name, d, t, r: seen.append(name),
                         registry=F.fake_registry(), runner_factory=F.make_runner)
    return out / "result", table, seen


def test_ablation_runs_every_distinct_variant_once_on_the_same_episodes(ablation):
    out, table, seen = ablation
    manifest = json.loads((out / "ablation.json").read_text())
    folders = [r["folder"] for r in manifest["rows"]]
    # lambda_info=1, lambda_dist=1 is the base config: it shares the base's run
    assert folders[-1] == folders[0] and len(set(folders)) == len(folders) - 1
    for folder in set(folders):
        ids = [json.loads(x)["episode_id"] for x in (out / folder / "episodes.jsonl").read_text().splitlines()]
        assert sorted(ids) == [f"ep{i:03d}" for i in range(6)]
    assert "no gate" in seen and "full" in seen


def test_ablation_table_has_the_columns_and_the_paired_difference(ablation):
    out, table, _ = ablation
    text = table.read_text()
    assert ("| group | variant | n | SR | SPL | steps | first sighting (median / mean) | never sighted % | s/episode | ms/step "
            "| gate skip % | dSR vs base [95% CI] | dSPL vs base [95% CI] | d first sighting vs base [95% CI] |") in text
    assert "house-clustered bootstrap" in text and "(2 houses," in text  # the table names its interval
    rows = {r["variant"]: r for r in csv.DictReader((out / "table.csv").open())}
    assert rows["full"]["d_sr"] == ""  # the base has no difference to itself
    short = rows["short budget"]
    assert float(short["d_sr_lo"]) <= float(short["d_sr"]) <= float(short["d_sr_hi"])
    base_eps = {json.loads(x)["episode_id"]: json.loads(x) for x in (out / rows["full"]["folder"] / "episodes.jsonl").read_text().splitlines()}
    var_eps = {json.loads(x)["episode_id"]: json.loads(x) for x in (out / short["folder"] / "episodes.jsonl").read_text().splitlines()}
    expect = np.mean([var_eps[k]["success"] - base_eps[k]["success"] for k in base_eps])
    assert float(short["d_sr"]) == pytest.approx(expect)
    assert max(int(float(json.loads(x)["steps"])) for x in (out / short["folder"] / "episodes.jsonl").read_text().splitlines()) <= 10


def test_ablation_table_reports_the_first_sighting_from_the_world(ablation):
    out, _, _ = ablation
    rows = {r["variant"]: r for r in csv.DictReader((out / "table.csv").open())}
    eps = [json.loads(x) for x in (out / rows["full"]["folder"] / "episodes.jsonl").read_text().splitlines()]
    seen = [e["first_sighting_step"] for e in eps if e["first_sighting_step"] is not None]
    assert float(rows["full"]["sighting_mean"]) == pytest.approx(np.mean(seen))
    assert float(rows["full"]["sighting_median"]) == pytest.approx(np.median(seen))
    assert float(rows["full"]["never_sighted"]) == pytest.approx(1 - len(seen) / len(eps))
    short = rows["short budget"]  # 10 steps: later sightings are cut off, counted at that run's budget of 10
    var = {json.loads(x)["episode_id"]: json.loads(x) for x in (out / short["folder"] / "episodes.jsonl").read_text().splitlines()}
    base = {e["episode_id"]: e for e in eps}
    expect = np.mean([(10 if var[k]["first_sighting_step"] is None else var[k]["first_sighting_step"])
                      - (30 if base[k]["first_sighting_step"] is None else base[k]["first_sighting_step"]) for k in base])
    assert float(short["d_sighting"]) == pytest.approx(expect)


def test_a_variant_can_swap_in_a_whole_config_and_keeps_the_base_episodes(tmp_path):
    from aecnav_cli.bench.ablate import _overrides

    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "method.yaml").write_text(
        "sim: {type: fake, n_episodes: 2}\nnav: {gate: {enabled: false}, control: {max_steps: 12}}\nrun: {episodes: 1}\n")
    grid = tmp_path / "grid.yaml"
    grid.write_text("base: full\nvariants:\n  - {name: other, config: other/method.yaml, set: {nav.control.max_steps: 9}}\n")
    variant = load_grid(grid).variants[0]
    assert _overrides(variant, grid) == ['nav.gate.enabled=false', 'nav.control.max_steps=12', 'nav.control.max_steps=9']
    out = tmp_path / "result"
    run_ablation(F.fake_config(max_steps=30), grid, episodes=4, out_dir=out, registry=F.fake_registry(), runner_factory=F.make_runner)
    rows = {r["variant"]: r for r in csv.DictReader((out / "table.csv").open())}
    assert rows["other"]["n"] == rows["full"]["n"] == "4"  # the base's sim and run, not the file's
    cfg = (out / rows["other"]["folder"] / "config.yaml").read_text()
    assert "max_steps: 9" in cfg and "n_episodes: 6" in cfg
    grid.write_text("variants:\n  - {name: gone, config: nowhere.yaml}\n")
    with pytest.raises(AecnavError, match="config nowhere.yaml not found"):
        run_ablation(F.fake_config(), grid, episodes=1, out_dir=tmp_path / "r2", registry=F.fake_registry(),
                     runner_factory=F.make_runner)


def test_ablation_heatmap_is_written_for_a_two_axis_grid(ablation):
    pytest.importorskip("matplotlib")
    out, _, _ = ablation
    assert (out / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rerunning_an_ablation_resumes_instead_of_rerunning(ablation, tmp_path):
    out, table, _ = ablation
    grid = out.parent / "grid.yaml"
    before = {p: p.stat().st_size for p in out.glob("runs/*/episodes.jsonl")}
    seen = []
    run_ablation(F.fake_config(max_steps=30), grid, episodes=6, out_dir=out, progress=lambda n, d, t, r: seen.append(r),
                 registry=F.fake_registry(), runner_factory=F.make_runner)
    assert all(r is None for r in seen)  # only the "already done" calls
    assert {p: p.stat().st_size for p in out.glob("runs/*/episodes.jsonl")} == before


def _offline(html: str) -> None:
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.I), "the report must not load anything remote"


def test_run_report_is_self_contained(tmp_path):
    from aecnav_cli.bench.benchmark import run_benchmark

    out = tmp_path / "run"
    run_benchmark(F.fake_config(sim_fail_ids=["ep003"]), out, resume=False, registry=F.fake_registry(), runner_factory=F.make_runner)
    html = write_report(out).read_text()
    _offline(html)
    for heading in ("Summary", "Per goal category", "Steps and path length", "Per-stage latency", "Failure causes", "Errors"):
        assert f"<h2>{heading}</h2>" in html
    assert "boom in ep003" in html
    try:
        import matplotlib  # noqa: F401
        assert html.count('src="data:image/png;base64,') >= 4
    except ImportError:
        assert "tables only" in html


def test_ablation_report_has_the_table_and_heatmap(ablation):
    out, _, _ = ablation
    html = write_report(out).read_text()
    _offline(html)
    assert "no gate" in html and "dSR vs base" in html and "Base run: full" in html


def test_report_of_a_folder_that_is_no_run_fails_in_one_line(tmp_path):
    with pytest.raises(AecnavError, match="not a results folder"):
        write_report(tmp_path)


def test_summary_reports_first_sighting_over_the_episodes_that_sighted_the_goal():
    from aecnav_cli.bench.summary import first_sighting, summarize_records

    recs = [{"episode_id": "a", "object_category": "bed", "first_sighting_step": 10},
            {"episode_id": "b", "object_category": "bed", "first_sighting_step": 30},
            {"episode_id": "c", "object_category": "bed", "first_sighting_step": None},
            {"episode_id": "d", "object_category": "bed", "first_sighting_step": 5, "error": "boom"}]
    fs = first_sighting(recs)
    assert fs == {"first_sighting_median": 20.0, "first_sighting_mean": 20.0, "never_sighted": pytest.approx(1 / 3)}
    assert summarize_records(recs)["never_sighted"] == pytest.approx(1 / 3)
    # a world that does not report the metric: unknown, not "never sighted"
    assert first_sighting([{"episode_id": "a", "object_category": "bed"}]) == {
        "first_sighting_median": None, "first_sighting_mean": None, "never_sighted": None}


def test_clustered_interval_of_a_median():
    from aecnav_cli.bench.stats import clustered_interval

    values = np.array([1.0, 1.0, 1.0, 5.0, 5.0, 5.0])
    lo, hi = clustered_interval(values, ["a", "a", "a", "b", "b", "b"], np.median, samples=500)
    assert lo == 1.0 and hi == 5.0  # resampling houses can give all-a or all-b
    lo, hi = clustered_interval(values, list("abcdef"), np.median, samples=500)
    assert 1.0 <= lo <= hi <= 5.0
