"""A run killed with SIGKILL mid-way resumes to a jsonl with every episode exactly once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = """
import sys
from pathlib import Path
from tests.bench import bench_fakes as F
from aecnav_cli.bench.benchmark import run_benchmark

if __name__ == "__main__":
    out, mode, workers = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    cfg = F.fake_config(sim_n_episodes=12, sim_step_sleep_s=0.01, workers=workers)
    run_benchmark(None if mode == "resume" else cfg, out, resume=mode == "resume",
                  registry=F.fake_registry(), runner_factory=F.make_runner)
"""


def _ids(path: Path) -> list[str]:
    return [json.loads(line)["episode_id"] for line in path.read_text().splitlines()]


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
@pytest.mark.parametrize("workers", [1, 2])
def test_sigkill_mid_run_then_resume_has_every_episode_exactly_once(tmp_path, workers):
    script = tmp_path / "bench_run.py"
    script.write_text(SCRIPT)
    out = tmp_path / "run"
    jsonl = out / "episodes.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    # own session, so the kill can take the whole process group (the workers too), as a kill of a job does
    proc = subprocess.Popen([sys.executable, str(script), str(out), "new", str(workers)], cwd=ROOT, env=env,
                            start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline:
        if jsonl.exists() and jsonl.read_text().count("\n") >= 3:
            break
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it could be killed (rc {proc.returncode})")
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(10)
    done_before = _ids(jsonl)
    assert 3 <= len(done_before) < 12, "killed mid-way"
    with open(jsonl, "ab") as f:  # and a write torn by the kill
        f.write(b'{"episode_id": "ep0')
    resumed = subprocess.run([sys.executable, str(script), str(out), "resume", str(workers)], cwd=ROOT, env=env,
                             timeout=120, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    ids = _ids(jsonl)  # also fails if a torn line were left in the file
    assert sorted(ids) == [f"ep{i:03d}" for i in range(12)]
    assert ids[: len(done_before)] == done_before
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_episodes"] == 12
