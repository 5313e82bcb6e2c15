"""The Ray executor records a crashed and a hung episode and goes on, as the local workers do (skips without Ray)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.episode.runner import CLOCK_FIELDS

from . import faults

ROOT = Path(__file__).resolve().parents[2]
DROP = (*CLOCK_FIELDS, "traceback")


def _records(out: Path) -> dict:
    recs = [json.loads(x) for x in (out / R.EPISODES_FILE).read_text().splitlines()]
    return {r["episode_id"]: {k: v for k, v in r.items() if k not in DROP} for r in recs}


@pytest.mark.slow  # about a minute: three Ray runs, actor restarts
def test_ray_workers_that_crash_or_hang_cost_only_their_episode(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}})
    kw = dict(registry=faults.faulty_registry(), runner_factory=faults.make_runner)
    try:
        run_benchmark(faults.faulty_config(), tmp_path / "clean", resume=False, **kw)
        run_benchmark(faults.faulty_config(fault="segfault", executor="ray", workers=2), tmp_path / "crash", resume=False, **kw)
        run_benchmark(faults.faulty_config(fault="hang", executor="ray", workers=2, episode_timeout_s=3.0),
                      tmp_path / "hang", resume=False, **kw)
    finally:
        ray.shutdown()
    clean = _records(tmp_path / "clean")
    for folder, cause in (("crash", "crashed"), ("hang", "timeout")):
        recs = _records(tmp_path / folder)
        assert sorted(recs) == sorted(clean)
        assert recs.pop("ep001")["failure_cause"] == cause
        assert recs == {k: v for k, v in clean.items() if k != "ep001"}
