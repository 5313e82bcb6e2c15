"""The real embedded world and agent through run_benchmark, two workers, then a resume (slow)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.episode.runner import CLOCK_FIELDS

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.mark.slow
def test_default_config_runs_resumes_and_reports(tmp_path):
    from aecnav_cli.config import load_config
    from aecnav_cli.registry import get_registry

    reg = get_registry()
    for kind, name in (("sim", "procedural"), ("encoder", "oracle"), ("detector", "oracle")):
        if name not in reg.names(kind):
            pytest.skip(f"{kind} '{name}' is not registered")
    cfg = load_config(CONFIGS / "default.yaml", ["run.episodes=3", "run.workers=2", "nav.control.max_steps=150"])
    out = tmp_path / "run"
    summary = run_benchmark(cfg, out, resume=False)
    assert summary["n_episodes"] == 3 and summary["n_errors"] == 0, (out / "episodes.jsonl").read_text()[:2000]
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    for r in recs:
        assert 0 < r["steps"] <= 150
        assert r["stage_ms"]["perception"]["n"] == r["steps"]
        assert (r["failure_cause"] is None) == r["success"]
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text(lines[0] + "\n")
    again = run_benchmark(None, out, resume=True)
    drop = CLOCK_FIELDS
    rerun = {json.loads(x)["episode_id"]: json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()}
    first = {r["episode_id"]: r for r in recs}
    diffs = {k: [f for f in r if f not in drop and r[f] != first[k].get(f)] for k, r in rerun.items()}
    assert not any(diffs.values()), f"resumed episodes differ from the first run in: {diffs}"
    assert again["sr"] == summary["sr"]
    from aecnav_cli.bench.report import write_report

    assert "Per-stage latency" in write_report(out).read_text()
