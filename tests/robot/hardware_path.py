"""Processes of the hardware-path tests: the DDS-level Go2 and a hardware-mode bridge, on loopback.

Both run the real libraries (unitree_sdk2py over CycloneDDS, pyrealsense2); the DDS domain is derived
from this process's id so parallel sessions cannot hear each other. Every process is killed by
:meth:`Proc.close`, and every wait is bounded in time.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
AECNAV = [sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()"]
TOKEN = "hardware-path-token"
HOUSE = ["--set", "num_scenes=1", "--set", "episodes_per_scene=8", "--set", "start_geodesic_min=1.0",
         "--set", "start_geodesic_max=3.5", "--set", "goal_outside_start_room=false", "--set", "width=160",
         "--set", "height=120"]
"""The one-house emulator of conftest.SMALL: short episodes, 160x120 frames."""
MISSING = [m for m in ("unitree_sdk2py", "cyclonedds", "pyrealsense2") if importlib.util.find_spec(m) is None]
SKIP_REASON = (f"the hardware path needs {', '.join(MISSING)} (docs/robot.md: CycloneDDS binding, the unitree_sdk2py "
               "wheel, pyrealsense2; .ci/run installs them)")


def session_domain() -> int:
    """A DDS domain id for this test session (0..232 are valid; 0 is left to a real robot)."""
    return 1 + os.getpid() % 232


class Proc:
    """A child process whose stdout lines are collected by a thread (JSON lines parsed)."""

    def __init__(self, args: list[str], stdin: bool = False, env: dict | None = None):
        self.p = subprocess.Popen(args, cwd=ROOT, stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.lines: list[str] = []
        self.events: list[dict] = []
        self.err: list[str] = []
        self._lock = threading.Lock()
        threading.Thread(target=self._read, args=(self.p.stdout, True), daemon=True).start()
        threading.Thread(target=self._read, args=(self.p.stderr, False), daemon=True).start()

    def _read(self, stream, out: bool) -> None:
        for line in stream:
            with self._lock:
                if not out:
                    self.err.append(line)
                    del self.err[:-400]
                    continue
                self.lines.append(line)
                if line.startswith("{"):
                    try:
                        self.events.append(json.loads(line))
                    except ValueError:
                        pass

    def wait_line(self, pattern: str, timeout_s: float) -> re.Match | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and self.p.poll() is None:
            with self._lock:
                for line in self.lines:
                    m = re.search(pattern, line)
                    if m:
                        return m
            time.sleep(0.05)
        return None

    def wait_event(self, pred, timeout_s: float, since: float = 0.0) -> dict | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                for e in self.events:
                    if e.get("t", 0.0) >= since and pred(e):
                        return e
            time.sleep(0.01)
        return None

    def send(self, control: dict, timeout_s: float = 5.0) -> None:
        """A control line to the DDS-level Go2, once it has acknowledged it."""
        t0 = time.monotonic()
        self.p.stdin.write(json.dumps(control) + "\n")
        self.p.stdin.flush()
        if self.wait_event(lambda e: e.get("control") == control, timeout_s, since=t0) is None:
            raise RuntimeError(f"the DDS-level Go2 did not take {control}: " + self.tail())

    def tail(self) -> str:
        with self._lock:
            return "".join(self.lines[-30:]) + "".join(self.err[-30:])

    def close(self) -> None:
        if self.p.poll() is None:
            self.p.terminate()
            try:
                self.p.wait(timeout=5)
            except subprocess.TimeoutExpired:  # CycloneDDS's teardown can outlast 5 s on a loaded machine
                self.p.kill()
                self.p.wait(timeout=30)


def start_dds_go2(domain: int, goal: str = "chair", time_scale: float = 3.0, state_hz: float = 100.0, seed: int = 0) -> Proc:
    go2 = Proc(AECNAV + ["robot", "dds-go2", "--domain", str(domain), "--seed", str(seed), "--goal", goal,
                         "--time-scale", str(time_scale),
                         "--state-hz", str(state_hz), "--publish-truth", *HOUSE], stdin=True)
    if go2.wait_line(r'"ready": true', 60) is None:
        go2.close()
        raise RuntimeError("the DDS-level Go2 did not start: " + go2.tail())
    return go2


def start_bridge(domain: int, *extra: str) -> tuple[Proc, str]:
    bridge = Proc(AECNAV + ["robot", "bridge", "--iface", "lo", "--dds-domain", str(domain), "--camera-emulator",
                            "--port", "0", "--token", TOKEN, "--frame-hz", "10", *extra])
    m = bridge.wait_line(r"bridge ready: (ws://127\.0\.0\.1:\d+)", 60)
    if m is None:
        bridge.close()
        raise RuntimeError("the hardware bridge did not start: " + bridge.tail())
    return bridge, m.group(1)
