"""Done-when: `aecnav robot go2` finds a target in the emulator through the real protocol and the real
CLI on loopback, exits 0 when it stopped at the target, and a wrong token is refused in one line.

The two `aecnav robot go2` processes run at the same time against the fixture's bridge (a real
Bridge over the emulator, in this process); `aecnav robot bridge` itself is started as a process in
its own test.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import TOKEN
from .raw_link import RawSession

ROOT = Path(__file__).resolve().parents[2]
AECNAV = [sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()"]


def _go2(url, out, *extra, token=TOKEN):
    return subprocess.Popen(AECNAV + ["robot", "go2", "--config", "configs/robots/go2-emulator.yaml", "--target", "Trash Can",
                                      "--url", url, "--token", token, "--no-panel", "--out", str(out), *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "COLUMNS": "200"})


def _missed_honestly(proc, stdout: str, out: Path) -> bool:
    """True when a run that exited 1 said why and recorded the miss: the emulator's truth put the robot's
    STOP outside the success distance (the method's own miss, not the stack's)."""
    if proc.returncode != 1 or "did not stop at the target" not in stdout:
        return False
    (result,) = [json.loads(l) for l in (out / "episodes.jsonl").read_text().splitlines()]
    return (not result["stopped_at_target"] and not result["success"] and result["success_source"] == "emulator_truth"
            and result["distance_to_goal"] >= 0.1)


def test_go2_finds_the_target_and_a_wrong_token_is_one_line(bridge, tmp_path):
    out = tmp_path / "run"
    good = _go2(bridge.url, out, "--record", "--set", "robot.color=raw", "--set", "robot.depth=raw")
    bad = _go2(bridge.url, tmp_path / "bad", token="not-the-token")
    bad_out, bad_err = bad.communicate(timeout=120)
    stdout, stderr = good.communicate(timeout=240)

    assert bad.returncode == 2
    lines = [l for l in bad_err.splitlines() if l.strip()]
    assert len(lines) == 1 and "refused" in lines[0] and "wrong token" in lines[0], bad_err
    assert not (tmp_path / "bad" / "episodes.jsonl").exists()

    # The robot moves in wall time, so where each waypoint ends varies from run to run, and so does the
    # path (32 to 98 steps in 45 runs here, none of which missed). Once, in CI, the method stopped
    # beside the can but 0.92 m short of a view point. Such a miss must be reported as one; then one
    # rerun (the bridge puts the robot back at its start) must find the can.
    if good.returncode != 0:
        assert _missed_honestly(good, stdout, out), stdout[-3000:] + stderr[-3000:]
        out = tmp_path / "rerun"
        good = _go2(bridge.url, out, "--record", "--set", "robot.color=raw", "--set", "robot.depth=raw")
        first = stdout[-1500:]
        stdout, stderr = good.communicate(timeout=240)
        stdout = f"(first run missed: {first})\n" + stdout
    assert good.returncode == 0, stdout[-4500:] + stderr[-3000:]
    assert "stopped at the target" in stdout
    (result,) = [json.loads(l) for l in (out / "episodes.jsonl").read_text().splitlines()]
    assert result["stopped_at_target"] and result["success"] and result["success_source"] == "emulator_truth"
    assert result["distance_to_goal"] < 0.1 and result["object_category"] == "trash_can"
    assert result["spl"] is None and result["soft_spl"] is None  # no geodesic distance on a robot: unknown, not 0
    assert 0 <= result["collisions"] <= result["steps"]  # moves that hit something, not the emulator's 20 ms ticks
    assert set(result["stage_ms"]) >= {"sensing", "perception", "mapping", "planning", "scheduling"}
    config = (out / "config.yaml").read_text()
    assert "AECNAV_ROBOT_TOKEN" in config and TOKEN not in config  # the secret never lands in the run folder
    from aecnav_cli.viz.replay import replay  # `aecnav replay` renders the robot's log like a simulated one

    png = replay(out / "recordings" / "go2-trash_can", out=tmp_path / "step0.png", frame=0)
    assert png.stat().st_size > 1000


def test_the_bridge_command_serves_on_loopback_and_stops_the_robot_on_sigterm():
    proc = subprocess.Popen(AECNAV + ["robot", "bridge", "--emulate", "--set", "num_scenes=1", "--set", "episodes_per_scene=2",
                                      "--set", "width=64", "--set", "height=48", "--port", "0", "--token", "cli-test-token"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"ws://127\.0\.0\.1:(\d+)", line)
        assert m, f"bridge did not start: {line!r}"
        assert "the client's target chooses the episode" in line  # not a bare "goal <first episode's>"
        s = RawSession(f"ws://127.0.0.1:{m.group(1)}", "cli-test-token")
        assert s.bridge_hello["emulated"] and s.alive()
        s.close()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0 and "robot stopped" in out, out + err[-2000:]


@pytest.mark.parametrize("args,message", [([], "needs a token"), (["--no-token", "--host", "0.0.0.0"], "must require a token"),
                                          (["--token", "long-enough-token", "--tls-cert", "x.pem"], "--tls-key")])
def test_the_bridge_refuses_unsafe_options_in_one_line(args, message):
    env = {k: v for k, v in os.environ.items() if k != "AECNAV_ROBOT_TOKEN"}
    run = subprocess.run(AECNAV + ["robot", "bridge", "--emulate", *args], cwd=ROOT, capture_output=True, text=True,
                         timeout=60, env=env)
    lines = [l for l in run.stderr.splitlines() if l.strip()]
    assert run.returncode == 2 and len(lines) == 1 and message in lines[0], run.stderr
