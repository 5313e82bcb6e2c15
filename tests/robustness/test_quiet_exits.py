"""Handled events print no traceback: a --trust-remote-code refusal, a Ctrl-C during start-up, a
worker stopped by its parent; and a worker that dies during start-up is replaced, not fatal."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.bench.workers import MAX_STARTS
from aecnav_cli.errors import AecnavError
from tests.signals import as_foreground

from . import faults
from .test_cli_outcomes import ROOT, plugin_path  # noqa: F401 -- the fixture
from .test_run_processes import _children

NOISE = ("Traceback (most recent call last)", "Exception ignored", "KeyboardInterrupt", "SystemExit")


def _config(tmp_path: Path, **encoder) -> Path:
    data = {"sim": {"type": "faulty", "n_episodes": 3}, "encoder": {"type": "startup", **encoder},
            "detector": {"type": "fake"}, "nav": {"control": {"max_steps": 12}}}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _quiet(stderr: str) -> None:
    for word in NOISE:
        assert word not in stderr, stderr[-3000:]


def test_a_trust_refusal_in_the_workers_is_one_line_and_no_traceback(tmp_path, plugin_path):  # noqa: F811
    """The refusing workers are still in their interpreter's exit (an atexit callback) when the parent stops them."""
    out = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k != "AECNAV_TRUST_REMOTE_CODE"}
    done = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "run", "-c", str(_config(tmp_path, needs_trust=True, atexit_sleep_s=1.0)),
                           "-o", str(out), "-w", "3"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**env, "PYTHONPATH": plugin_path})
    assert done.returncode == 2, done.stderr[-3000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--trust-remote-code" in lines[0], done.stderr[-3000:]
    _quiet(done.stderr)
    assert not out.exists()
    debug = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "--debug", "run", "-c", str(tmp_path / "cfg.yaml"),
                            "-o", str(out), "-w", "1"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                           env={**env, "PYTHONPATH": plugin_path})
    assert debug.returncode == 2 and "Traceback (most recent call last)" in debug.stderr  # asked for: shown
    assert debug.stderr.strip().splitlines()[-1] == lines[0]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from Linux /proc")
@pytest.mark.parametrize("when", ["spawning", "building"])
def test_ctrl_c_during_start_up_prints_one_line_and_no_traceback(tmp_path, plugin_path, when):  # noqa: F811
    """``spawning``: just after the worker processes exist (their interpreters importing aecnav);
    ``building``: while they build their backends (a slow model load)."""
    out = tmp_path / "run"
    cfg = _config(tmp_path, start_sleep_s=30)
    proc = subprocess.Popen([sys.executable, "-m", "aecnav_cli.commands.cli", "run", "-c", str(cfg), "-o", str(out), "-w", "3"],
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": plugin_path}, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=as_foreground)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(_children(proc.pid)) < 3:
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            time.sleep(0.01)
        time.sleep(6 if when == "building" else 0.3)  # inside the 30 s build / the workers' imports
        os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C: the whole foreground group, workers too
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr[-3000:]
    assert stderr.strip().splitlines() == ["interrupted: no episode had finished, nothing was kept"], stderr[-3000:]
    _quiet(stderr)
    assert not out.exists()


def test_a_worker_that_dies_during_start_up_is_replaced_and_the_run_completes(tmp_path, monkeypatch):
    monkeypatch.setenv("AECNAV_TEST_DIE_ONCE", str(tmp_path / "died"))
    out = tmp_path / "run"
    summary = run_benchmark(faults.faulty_config(workers=2), out, resume=False, registry=faults.faulty_registry(),
                            runner_factory=faults.dying_once_runner)
    assert (tmp_path / "died").exists()  # one worker really was killed while it started
    assert summary["n_episodes"] == 4 and summary["n_errors"] == 0
    ids = [json.loads(line)["episode_id"] for line in (out / R.EPISODES_FILE).read_text().splitlines()]
    assert sorted(ids) == ["ep000", "ep001", "ep002", "ep003"]


def test_when_every_start_fails_the_run_says_why_once(tmp_path):
    out = tmp_path / "run"
    t0 = time.monotonic()
    with pytest.raises(AecnavError) as info:
        run_benchmark(faults.faulty_config(workers=2), out, resume=False, registry=faults.faulty_registry(),
                      runner_factory=faults.dying_runner)
    msg = str(info.value)
    assert msg.count("died during start-up (SIGKILL)") == 1 and "\n" not in msg
    assert time.monotonic() - t0 < 120 and MAX_STARTS >= 2
    assert not out.exists()


def test_a_keyboardinterrupt_raised_inside_a_backend_costs_its_episode_and_prints_no_traceback(tmp_path, plugin_path):  # noqa: F811
    out = tmp_path / "run"
    data = {"sim": {"type": "faulty", "n_episodes": 3, "fault": "interrupt", "fault_episode": "ep001"},
            "encoder": {"type": "faulty"}, "detector": {"type": "fake"}, "nav": {"control": {"max_steps": 12}}}
    cfg = tmp_path / "interrupt.yaml"
    cfg.write_text(yaml.safe_dump(data))
    done = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "run", "-c", str(cfg), "-o", str(out), "-w", "1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300, env={**os.environ, "PYTHONPATH": plugin_path})
    assert done.returncode == 1, done.stderr[-3000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: 1 of 3 episodes ended in an error; first, 'ep001' (crashed)")
    _quiet(done.stderr)
    recs = {json.loads(x)["episode_id"]: json.loads(x) for x in (out / R.EPISODES_FILE).read_text().splitlines()}
    assert sorted(recs) == ["ep000", "ep001", "ep002"] and recs["ep001"]["signal"] == "exit code 130"
