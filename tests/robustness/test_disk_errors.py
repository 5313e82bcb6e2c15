"""A full disk, a read-only folder and a vanished folder: one line each, an exit code of its own
(docs/exit-codes.md), the lock released, and a resume afterwards loses no episode.

The disks are real: a tiny tmpfs filled by the run itself, and a tmpfs remounted read-only (root
ignores permission bits, so a chmod would prove nothing). Where mounting is not permitted (an
unprivileged container) these tests skip, saying so; every mount is unmounted at teardown.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from aecnav_cli.bench import results as R
from aecnav_cli.errors import EXIT_DISK_FULL, EXIT_READ_ONLY, EXIT_VANISHED

from .test_cli_outcomes import ROOT, plugin_path  # noqa: F401 -- the fixture

IDS = ["ep000", "ep001", "ep002", "ep003"]


def _mount(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["mount", *args], capture_output=True, text=True, timeout=30)


@pytest.fixture
def tmpfs(tmp_path):
    """``mount(size) -> folder``: a fresh tmpfs of ``size`` under tmp_path; unmounted at teardown."""
    mounted: list[Path] = []

    def make(size: str) -> Path:
        where = tmp_path / f"mnt{len(mounted)}"
        where.mkdir()
        try:
            done = _mount("-t", "tmpfs", "-o", f"size={size},mode=0755", "tmpfs", str(where))
        except (OSError, subprocess.SubprocessError) as exc:
            pytest.skip(f"cannot mount a tmpfs here ({exc}); the full and read-only disk tests need mount(8) as root")
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip()[:200]}); these tests need a privileged root")
        mounted.append(where)
        return where

    yield make
    for where in reversed(mounted):
        if subprocess.run(["umount", str(where)], capture_output=True, timeout=30).returncode != 0:
            subprocess.run(["umount", "-l", str(where)], capture_output=True, timeout=30)


def _read_only(where: Path, on: bool) -> None:
    done = _mount("-o", f"remount,{'ro' if on else 'rw'}", str(where))
    assert done.returncode == 0, done.stderr


def _config(tmp_path: Path, n_episodes: int = 4, **sim) -> Path:
    data = {"sim": {"type": "faulty", "n_episodes": n_episodes, **sim}, "encoder": {"type": "faulty"}, "detector": {"type": "fake"},
            "nav": {"control": {"max_steps": 12}}}
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _cli(args: list[str], pythonpath: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "PYTHONPATH": pythonpath, "COLUMNS": "200"})


def _records(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / R.EPISODES_FILE).read_text().splitlines()]


def _one_line(done: subprocess.CompletedProcess) -> str:
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr[-3000:]
    return lines[0]


def test_a_run_that_fills_the_disk_exits_3_in_one_line_and_a_resume_with_space_loses_nothing(
        tmp_path, tmpfs, plugin_path):  # noqa: F811
    disk = tmpfs("2m")
    out, filler = disk / "run", disk / "filler"
    # from ep001 on, the disk is filled to the last byte at every episode: the results file's next page fails
    cfg = _config(tmp_path, n_episodes=10, fault="fill", fault_episode="ep001", fault_path=str(filler))
    done = _cli(["run", "-c", str(cfg), "-o", str(out), "-w", "1"], plugin_path)
    assert done.returncode == EXIT_DISK_FULL, done.stderr[-3000:]
    line = _one_line(done)
    assert line.startswith(f"error: {out / R.EPISODES_FILE}: no space left on the device") and f"--resume {out}" in line
    assert not (out / ".aecnav.lock").exists()  # the lock was released
    raw = (out / R.EPISODES_FILE).read_bytes()
    assert raw.endswith(b"\n")  # whole lines only: the torn one was cut back
    first = _records(out)
    assert 1 <= len(first) < 10 and [r["episode_id"] for r in first] == [f"ep{i:03d}" for i in range(len(first))]
    filler.unlink()
    done = _cli(["run", "--resume", str(out)], plugin_path)  # ep001, the fault's trigger, is done: no new filling
    assert done.returncode == 0, done.stderr[-3000:]
    recs = _records(out)
    assert sorted(r["episode_id"] for r in recs) == [f"ep{i:03d}" for i in range(10)]  # none lost, none twice
    assert recs[: len(first)] == first  # what finished before the disk filled is unchanged
    assert json.loads((out / R.SUMMARY_FILE).read_text())["n_episodes"] == 10


def test_a_resume_and_a_report_on_a_read_only_folder_exit_4_in_one_line(tmp_path, tmpfs, plugin_path):  # noqa: F811
    disk = tmpfs("4m")
    out = disk / "run"
    cfg = _config(tmp_path)
    done = _cli(["run", "-c", str(cfg), "-o", str(out), "-n", "2", "-w", "1"], plugin_path)
    assert done.returncode == 0, done.stderr[-3000:]
    before = (out / R.EPISODES_FILE).read_bytes()
    _read_only(disk, True)
    try:
        done = _cli(["run", "--resume", str(out), "-n", "4"], plugin_path)
        assert done.returncode == EXIT_READ_ONLY, done.stderr[-3000:]
        line = _one_line(done)
        assert "read-only file system" in line and str(out) in line and "--resume" in line
        done = _cli(["report", str(out)], plugin_path)
        assert done.returncode == EXIT_READ_ONLY, done.stderr[-3000:]
        assert "read-only file system" in _one_line(done)
    finally:
        _read_only(disk, False)
    assert (out / R.EPISODES_FILE).read_bytes() == before
    done = _cli(["run", "--resume", str(out), "-n", "4"], plugin_path)
    assert done.returncode == 0, done.stderr[-3000:]
    recs = _records(out)
    assert [r["episode_id"] for r in recs] == IDS and (out / R.EPISODES_FILE).read_bytes().startswith(before)


def test_a_results_folder_removed_during_the_run_exits_5_in_one_line(tmp_path, plugin_path):  # noqa: F811
    out = tmp_path / "run"
    cfg = _config(tmp_path, fault="remove", fault_episode="ep001", fault_path=str(out))
    done = _cli(["run", "-c", str(cfg), "-o", str(out), "-w", "1"], plugin_path)
    assert done.returncode == EXIT_VANISHED, done.stderr[-3000:]
    line = _one_line(done)
    assert line.startswith(f"error: {out}: the results folder vanished") and not out.exists()
