"""What `aecnav run` tells the user: exit codes, the first error, the confuser table check, advice."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.errors import AecnavError

from . import faults

ROOT = Path(__file__).resolve().parents[2]
TINY = {"width": 64, "height": 48, "num_scenes": 1, "episodes_per_scene": 3}


@pytest.fixture
def plugin_path(tmp_path) -> str:
    """A PYTHONPATH on which the fault plugin is an installed aecnav plugin (an entry point), for
    the real CLI and the worker processes it spawns."""
    dist = tmp_path / "site" / "aecnav_test_faults-0.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: aecnav-test-faults\nVersion: 0.0\n")
    (dist / "entry_points.txt").write_text("[aecnav]\ntest-faults = tests.robustness.faults\n")
    return os.pathsep.join([str(tmp_path / "site"), str(ROOT), os.environ.get("PYTHONPATH", "")])


def _cli(args: list[str], pythonpath: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "PYTHONPATH": pythonpath, "COLUMNS": "200", **env})


def _config(tmp_path: Path, sim: dict, encoder: dict, real_world: bool = False) -> Path:
    """A config file: the fast fake world (``sim faulty``) by default, the embedded world with
    ``real_world``; the agent is always the real one (the CLI's)."""
    if real_world:
        data = {"sim": {"type": "faulty-procedural", **TINY, **sim}, "encoder": {"type": "oracle", **encoder},
                "detector": {"type": "oracle"}}
    else:
        data = {"sim": {"type": "faulty", "n_episodes": 3, **sim}, "encoder": {"type": "faulty", **encoder},
                "detector": {"type": "fake"}}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({**data, "nav": {"control": {"max_steps": 12}}}))
    return path


def _check_one_faulty_episode(done: subprocess.CompletedProcess, out: Path, ids: list[str], cause: str, says: str) -> None:
    assert done.returncode == 1, done.stderr[-3000:]
    recs = {r["episode_id"]: r for r in map(json.loads, (out / R.EPISODES_FILE).read_text().splitlines())}
    assert sorted(recs) == ids
    assert recs[ids[1]]["failure_cause"] == cause and says in recs[ids[1]]["error"]
    assert all(recs[k]["error"] is None for k in (ids[0], ids[2]))
    err = done.stderr.strip().splitlines()
    assert err[-1].startswith(f"error: 1 of 3 episodes ended in an error; first, '{ids[1]}'") and says in err[-1]
    assert "--retry-errors" in err[-1] and "Traceback (most recent call last)" not in done.stderr
    assert "AECNav" in done.stdout  # the summary table was printed, and written
    assert json.loads((out / R.SUMMARY_FILE).read_text())["n_errors"] == 1


@pytest.mark.parametrize("workers, sim, nan, cause, says", [
    (1, {"fault": "segfault", "fault_episode": "ep001"}, False, "crashed", "SIGSEGV"),
    (2, {}, True, "error", "FaultyEncoder: scene_score=nan"),
])
def test_the_real_cli_and_agent_survive_a_faulty_episode_and_exit_1_naming_it(
        tmp_path, plugin_path, workers, sim, nan, cause, says):
    from aecnav_cli.episode.runner import episode_seed

    encoder = {"nan_seed": episode_seed(0, "ep001")} if nan else {}
    out = tmp_path / "run"
    done = _cli(["run", "-c", str(_config(tmp_path, sim, encoder)), "-o", str(out), "-w", str(workers)], plugin_path)
    _check_one_faulty_episode(done, out, ["ep000", "ep001", "ep002"], cause, says)


@pytest.mark.slow  # the embedded world and the oracle encoder: open3d in every process
def test_the_real_cli_on_the_embedded_world_survives_a_nan_encoder_and_a_segfault(tmp_path, plugin_path):
    from aecnav_cli.episode.runner import episode_seed

    ids = ["000_000", "000_001", "000_002"]
    cfg = _config(tmp_path, {}, {"type": "faulty-oracle", "nan_seed": episode_seed(0, ids[1])}, real_world=True)
    done = _cli(["run", "-c", str(cfg), "-o", str(tmp_path / "nan"), "-w", "2"], plugin_path)
    _check_one_faulty_episode(done, tmp_path / "nan", ids, "error", "FaultyOracleEncoder: scene_score=nan")
    cfg = _config(tmp_path, {"fault": "segfault", "fault_episode": ids[1]}, {}, real_world=True)
    done = _cli(["run", "-c", str(cfg), "-o", str(tmp_path / "segv"), "-w", "1"], plugin_path)
    _check_one_faulty_episode(done, tmp_path / "segv", ids, "crashed", "SIGSEGV")


def test_a_run_whose_workers_cannot_start_prints_one_line_no_bar_and_leaves_no_folder(tmp_path, plugin_path):
    out = tmp_path / "run"
    cfg = str(_config(tmp_path, {"broken_in_workers": True}, {}))
    done = _cli(["run", "-c", cfg, "-o", str(out), "-w", "2"], plugin_path)
    assert done.returncode == 2, done.stderr[-2000:]
    assert done.stderr.strip().splitlines() == ["error: faulty world: weights missing; download them first"]
    assert "0/" not in done.stdout and not out.exists()  # so the same --out is not refused next time


def test_retry_errors_without_resume_is_a_one_line_error(tmp_path):
    with pytest.raises(AecnavError, match=r"--retry-errors .* use it with --resume DIR"):
        run_benchmark(faults.faulty_config(), tmp_path / "run", resume=False, retry_errors=True,
                      registry=faults.faulty_registry(), runner_factory=faults.make_runner)
    assert not (tmp_path / "run").exists()


def _table(path: Path, confusers: list[str]) -> Path:
    path.write_text(json.dumps({"format": 1, "targets": {"chair": {"confusers": confusers, "source": "hand"}}}))
    return path


def test_the_confuser_table_is_recorded_and_a_resume_with_another_is_refused(tmp_path, monkeypatch):
    kw = {"registry": faults.faulty_registry(), "runner_factory": faults.make_runner}
    table = _table(tmp_path / "mine.json", ["bench", "stool"])
    monkeypatch.setenv("AECNAV_CONFUSERS", str(table))
    out = tmp_path / "run"
    run_benchmark(faults.faulty_config(episodes=2), out, resume=False, **kw)
    rec = R.read_versions(out)["confusers"]
    assert rec["path"] == str(table) and rec["from"] == "AECNAV_CONFUSERS" and len(rec["sha256"]) == 64
    table.write_text(json.dumps(json.loads(table.read_text()), indent=4))  # reformatted: the same content
    run_benchmark(faults.faulty_config(episodes=3), out, resume=True, **kw)
    _table(table, ["bench", "sofa"])  # an entry changed
    with pytest.raises(AecnavError, match=r"confuser table .*mine\.json \(from AECNAV_CONFUSERS\), sha256 [0-9a-f]{12} "
                                          r"but this run would use .*mine\.json .*sha256 [0-9a-f]{12}") as info:
        run_benchmark(faults.faulty_config(episodes=4), out, resume=True, **kw)
    assert "\n" not in str(info.value)
    assert R.read_config_data(out)["run"]["episodes"] == 3  # the refused resume changed nothing
    monkeypatch.delenv("AECNAV_CONFUSERS")
    if R.confuser_record()["sha256"] != rec["sha256"]:
        with pytest.raises(AecnavError, match="confuser table"):
            run_benchmark(None, out, resume=True, **kw)


def test_a_resume_with_only_set_is_not_told_to_drop_config(tmp_path):
    from typer.testing import CliRunner

    from aecnav_cli.commands.cli import app
    from aecnav_cli.config import load_config

    out = tmp_path / "run"
    out.mkdir()
    cfg = load_config(ROOT / "configs" / "default.yaml")
    (out / R.CONFIG_FILE).write_text(cfg.to_yaml())
    result = CliRunner().invoke(app, ["run", "--resume", str(out), "--set", "nav.control.max_steps=7"])
    assert isinstance(result.exception, AecnavError), result.output
    message = str(result.exception)
    assert "nav.control.max_steps" in message and "drop that --set" in message and "--config" not in message


def test_the_progress_bar_is_drawn_only_once_episodes_run():
    from rich.console import Console

    from aecnav_cli.bench.progress import benchmark_progress

    buf = io.StringIO()
    with benchmark_progress(Console(file=buf, force_terminal=True, width=100)):
        pass  # the run failed while starting up
    assert buf.getvalue() == ""
    with benchmark_progress(Console(file=buf, force_terminal=True, width=100)) as cb:
        cb(0, 3, None)
        cb(1, 3, {"success": True})
    assert "1/3" in buf.getvalue()


def test_ctrl_c_stops_the_run_and_its_workers_in_one_line_and_keeps_what_finished(tmp_path, plugin_path):
    import signal
    import time

    from tests.signals import as_foreground

    from .test_run_processes import _alive, _children

    out = tmp_path / "run"
    cfg = _config(tmp_path, {"fault": "hang", "fault_episode": "ep001"}, {})
    proc = subprocess.Popen([sys.executable, "-m", "aecnav_cli.commands.cli", "run", "-c", str(cfg), "-o", str(out), "-w", "1"],
                            cwd=ROOT, env={**os.environ, "PYTHONPATH": plugin_path}, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=as_foreground)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not ((out / R.EPISODES_FILE).exists() and _children(proc.pid)):
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            time.sleep(0.05)
        time.sleep(0.5)  # inside the hanging episode
        workers = _children(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole foreground group
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr[-2000:]
    assert stderr.strip().splitlines()[-1].startswith("interrupted: the finished episodes are saved; continue with")
    assert "Traceback (most recent call last)" not in stderr
    assert json.loads((out / R.SUMMARY_FILE).read_text())["n_episodes"] == 1
    deadline = time.time() + 5
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.05)
    assert not [(w, Path(f"/proc/{w}/cmdline").read_bytes()[:200]) for w in workers if _alive(w)]
