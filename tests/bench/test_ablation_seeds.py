"""`aecnav ablate` under several run seeds: a run per (row, seed), pooled into one paired table."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aecnav_cli.bench.ablate import SEED_COLUMN, load_grid, parse_seeds, run_ablation
from aecnav_cli.bench.report import write_report
from aecnav_cli.errors import AecnavError

from . import bench_fakes as F

ROOT = Path(__file__).resolve().parents[2]
GRID = """
base: full
bootstrap_samples: 500
variants:
  - {name: short budget, set: {nav.control.max_steps: 6}}
"""


def by_seed_of(row: dict) -> list[float]:
    return [float(x) for x in row["sr_by_seed"].split()]


def _episodes(folder: Path) -> dict[str, dict]:
    return {e["episode_id"]: e for e in map(json.loads, (folder / "episodes.jsonl").read_text().splitlines())}


@pytest.fixture(scope="module")
def seeded(tmp_path_factory):
    out = tmp_path_factory.mktemp("seeds")
    grid = out / "grid.yaml"
    grid.write_text(GRID)
    table = run_ablation(F.fake_config(max_steps=30), grid, episodes=4, out_dir=out / "result", seeds=[0, 3],
                         registry=F.fake_registry(), runner_factory=F.make_runner)
    return out / "result", table


def test_every_row_runs_under_each_seed_in_a_folder_of_its_own(seeded):
    out, _ = seeded
    manifest = json.loads((out / "ablation.json").read_text())
    assert manifest["seeds"] == [0, 3]
    base, short = manifest["rows"]
    assert base["folders"] == ["runs/full--seed0", "runs/full--seed3"] and base["folder"] == base["folders"][0]
    assert short["folders"] == ["runs/short_budget--seed0", "runs/short_budget--seed3"]
    for row in manifest["rows"]:
        for seed, folder in zip((0, 3), row["folders"]):
            assert f"seed: {seed}" in (out / folder / "config.yaml").read_text()
            assert sorted(_episodes(out / folder)) == [f"ep{i:03d}" for i in range(4)]
    # the fakes draw everything from (run.seed, episode): the two seeds' runs of a row are not the same run
    a, b = _episodes(out / base["folders"][0]), _episodes(out / base["folders"][1])
    assert [a[k]["steps"] for k in sorted(a)] != [b[k]["steps"] for k in sorted(b)]


def test_the_table_pools_the_seeds_and_pairs_each_episode_with_itself_under_the_same_seed(seeded):
    out, table = seeded
    rows = {r["variant"]: r for r in csv.DictReader((out / "table.csv").open())}
    manifest = json.loads((out / "ablation.json").read_text())
    runs = {r["name"]: [_episodes(out / f) for f in r["folders"]] for r in manifest["rows"]}
    for name, per_seed in runs.items():
        assert rows[name]["n"] == "8"
        pooled = [e["success"] for eps in per_seed for e in eps.values()]
        assert float(rows[name]["sr"]) == pytest.approx(np.mean(pooled))
        by_seed = [float(x) for x in rows[name]["sr_by_seed"].split()]
        assert by_seed == pytest.approx([np.mean([e["success"] for e in eps.values()]) for eps in per_seed])
    expect = np.mean([runs["short budget"][i][k]["success"] - runs["full"][i][k]["success"]
                      for i in range(2) for k in runs["full"][i]])
    assert float(rows["short budget"]["d_sr"]) == pytest.approx(expect)
    text = table.read_text()
    assert f"| SR | {SEED_COLUMN} | SPL |" in text and "run.seed 0, 3" in text
    (base_line,) = [line for line in text.splitlines() if line.startswith("|  | full |")]
    cells = [c.strip() for c in base_line.split("|")]
    assert cells[5] == " / ".join(f"{100 * x:.1f}" for x in by_seed_of(rows["full"]))  # after SR: each seed's SR


def test_the_report_of_a_seeded_ablation_shows_the_seed_column(seeded):
    out, _ = seeded
    html = write_report(out).read_text()
    assert SEED_COLUMN in html and "Base run: full (run.seed 0;" in html


def test_the_grid_files_seeds_run_the_same_and_the_command_line_wins(tmp_path):
    grid = tmp_path / "grid.yaml"
    grid.write_text(GRID + "seeds: [0, 3]\n")
    assert load_grid(grid).seeds == [0, 3]
    run_ablation(F.fake_config(max_steps=30), grid, episodes=2, out_dir=tmp_path / "a", registry=F.fake_registry(),
                 runner_factory=F.make_runner)
    assert json.loads((tmp_path / "a" / "ablation.json").read_text())["seeds"] == [0, 3]
    run_ablation(F.fake_config(max_steps=30), grid, episodes=2, out_dir=tmp_path / "b", seeds=[5],
                 registry=F.fake_registry(), runner_factory=F.make_runner)
    manifest = json.loads((tmp_path / "b" / "ablation.json").read_text())
    assert manifest["seeds"] == [5] and manifest["rows"][0]["folders"] == ["runs/full--seed5"]


def test_without_seeds_the_ablation_is_as_before(tmp_path):
    grid = tmp_path / "grid.yaml"
    grid.write_text(GRID)
    table = run_ablation(F.fake_config(max_steps=30), grid, episodes=2, out_dir=tmp_path / "r", registry=F.fake_registry(),
                         runner_factory=F.make_runner)
    manifest = json.loads((tmp_path / "r" / "ablation.json").read_text())
    assert "seeds" not in manifest and all("folders" not in r for r in manifest["rows"])
    assert manifest["rows"][0]["folder"] == "runs/full" and SEED_COLUMN not in table.read_text()


@pytest.mark.parametrize("text, match", [("0,x", "whole numbers"), ("1,1", "each seed once"), ("", "whole numbers")])
def test_bad_seeds_are_one_line_errors(text, match):
    with pytest.raises(AecnavError, match=match) as info:
        parse_seeds(text)
    assert "\n" not in str(info.value)


def test_the_command_refuses_bad_seeds_before_running_anything(tmp_path):
    out = tmp_path / "never"
    proc = subprocess.run([sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()", "ablate",
                           "--config", "configs/default.yaml", "--grid", "configs/ablations/quick.yaml", "--seeds", "0,one",
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "--seeds" in lines[0] and "whole numbers" in lines[0]
    assert not out.exists()


def test_the_command_runs_real_rows_under_two_seeds_and_warns_in_plain_text(tmp_path):
    """The real world and method through `aecnav ablate --seeds` (rows differing in nav alone share their
    worlds per seed); 2 episodes of one house, so the few-houses warning follows the table, as text."""
    grid = tmp_path / "grid.yaml"
    grid.write_text("base: full\nbootstrap_samples: 200\nvariants:\n  - {name: no gate, set: {nav.gate.enabled: false}}\n")
    out = tmp_path / "abl"
    proc = subprocess.run([sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()", "ablate",
                           "--config", "configs/default.yaml", "--grid", str(grid), "--episodes", "2", "--seeds", "0,1",
                           "--set", "sim.width=96", "--set", "sim.height=72", "--set", "nav.control.max_steps=40",
                           "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "COLUMNS": "250"})
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "warning: the 4 episodes come from 1 house" in proc.stdout and "[bold" not in proc.stdout
    rows = {r["variant"]: r for r in csv.DictReader((out / "table.csv").open())}
    assert rows["full"]["n"] == rows["no gate"]["n"] == "4"
    for name, slug in (("full", "full"), ("no gate", "no_gate")):
        per_seed = [_episodes(out / "runs" / f"{slug}--seed{s}") for s in (0, 1)]
        assert by_seed_of(rows[name]) == pytest.approx([np.mean([e["success"] for e in eps.values()]) for eps in per_seed])
