"""The Ray executor gives the same per-episode results as the local one (skips without Ray)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.episode.runner import CLOCK_FIELDS

from . import bench_fakes as F

ROOT = Path(__file__).resolve().parents[2]


def _results(out: Path) -> dict:
    drop = (*CLOCK_FIELDS, "traceback")
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    return {r["episode_id"]: {k: v for k, v in r.items() if k not in drop} for r in recs}


def test_ray_executor_matches_the_local_executor(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}})
    try:
        kw = dict(registry=F.fake_registry(), runner_factory=F.make_runner)
        run_benchmark(F.fake_config(sim_n_episodes=6, sim_fail_ids=["ep004"]), tmp_path / "local", resume=False, **kw)
        run_benchmark(F.fake_config(sim_n_episodes=6, sim_fail_ids=["ep004"], executor="ray", workers=2),
                      tmp_path / "ray", resume=False, **kw)
    finally:
        ray.shutdown()
    local, remote = _results(tmp_path / "local"), _results(tmp_path / "ray")
    assert local == remote and len(local) == 6
    assert remote["ep004"]["failure_cause"] == "error"


def test_ray_executor_without_ray_fails_in_one_line(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *a, **k):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real_import(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    from aecnav_cli.errors import AecnavError

    with pytest.raises(AecnavError, match=r"pip install 'aecnav\[ray\]'"):
        run_benchmark(F.fake_config(executor="ray", workers=2), tmp_path / "r", resume=False,
                      registry=F.fake_registry(), runner_factory=F.make_runner)
