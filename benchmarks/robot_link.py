"""The robot link on loopback: round-trip time, 640x480 RGB-D frames per second, the decision rate of
the whole loop against the emulator with the oracle perception, and the stop after a client's SIGKILL.

    python benchmarks/robot_link.py [--seconds 5] [--decisions 60] [--kills 5] [--time-scale 4]

1. rtt / frames: a bridge serving 640x480 RGB-D (JPEG colour + 16-bit PNG depth, the defaults) as
   fast as it can; the frame is rendered once by the emulator and re-stamped for every send
   (``ReplayCamera``), so the number is the link's (encode, send, receive), not the renderer's. The
   RTT is the PING/PONG round trip measured by the workstation client while the frames stream.
2. decision_hz: ``--decisions`` steps of the AECNav loop (EpisodeRunner + Go2World + oracle
   perception) against the emulator at 640x480, ``1000 / median`` of the per-decision latency:
   sensing (from the end of the robot's motion to the next frame, decoded) + perception + evidence
   + mapping + planning + scheduling. The robot's execution of each action is not a decision cost
   and is reported apart (``motion_ms_median``, ``steps_per_s`` of wall time).
3. stop_after_kill_ms: a client process arms the emulated robot, commands motion at 10 Hz and is
   SIGKILLed; the time until the emulated robot's commanded velocity is zero (median of ``--kills``).

Prints one line per part, then one JSON line: rtt_ms_median, frames_per_s, decision_hz,
stop_after_kill_ms (and the details).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from aecnav_plugins.robots.go2.bridge import BridgeThread

ROOT = Path(__file__).resolve().parents[1]

TOKEN = "bench"
DRIVER = """
import sys, time
from aecnav_plugins.robots.go2 import protocol as P
from aecnav_plugins.robots.go2.client import LinkClient
c = LinkClient(sys.argv[1], sys.argv[2]).start(); c.wait_connected(20); c.send(P.CmdMode(P.Mode.ARM))
said = False
while True:
    c.send(P.CmdVel(0.2, 0.0, 0.5, ttl_ms=300))
    if not said and c.wait_status(lambda s: s.state == P.BridgeState.VEL, 0.1):
        print("moving", flush=True); said = True
    time.sleep(0.1)
"""


class ReplayCamera:
    """Stand-in camera for part 1: the emulated robot's motion and odometry, one rendered frame re-sent."""

    emulated = True

    def __init__(self, robot):
        self.robot, self.camera, self.goal = robot, robot.camera, robot.goal
        self._shot = robot.capture()
        self._n = 0

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def capture(self):
        from dataclasses import replace

        self._n += 1
        return replace(self._shot, frame_no=self._n, t_capture_ns=time.time_ns(), t_capture_mono=time.monotonic(), truth=None)


def link_part(robot, seconds: float) -> dict:
    from aecnav_plugins.robots.go2.client import LinkClient

    b = BridgeThread(ReplayCamera(robot), token=TOKEN, frame_hz=200.0).start()
    client = LinkClient(b.url, TOKEN).start()
    try:
        client.wait_connected(10)
        time.sleep(0.5)
        n0, t0 = client.health.frames, time.monotonic()
        sizes = []
        last = None
        while time.monotonic() - t0 < seconds:
            f = client.frame
            if f is not None and f is not last:
                sizes.append(len(f.color) + len(f.depth))
                last = f
            time.sleep(0.002)
        fps = (client.health.frames - n0) / (time.monotonic() - t0)
        rtts = list(client.health.rtts_ms)[-int(seconds * 10):]
    finally:
        client.close()
        b.close()
    return {"rtt_ms_median": round(float(np.median(rtts)), 3), "rtt_ms_p95": round(float(np.percentile(rtts, 95)), 3),
            "frames_per_s": round(fps, 2), "frame_kib_median": round(float(np.median(sizes)) / 1024, 1) if sizes else None}


def decision_part(robot, decisions: int) -> dict:
    from aecnav_cli.episode.runner import EpisodeRunner, _default_agent_factory
    from aecnav_cli.config import build_config
    from aecnav_cli.commands.robot_panel import PanelAgent

    b = BridgeThread(robot, token=TOKEN, frame_hz=15.0).start()
    os.environ["AECNAV_ROBOT_TOKEN"] = TOKEN
    cfg = build_config({"robot": {"type": "go2", "url": b.url, "truth": True, "target": robot.goal},
                        "encoder": {"type": "oracle"}, "detector": {"type": "oracle"},
                        "nav": {"control": {"max_steps": decisions}}, "run": {"workers": 1}})
    agents = []

    def factory(nav, enc, det):
        agents.append(PanelAgent(_default_agent_factory(nav, enc, det)))
        return agents[-1]

    try:
        with EpisodeRunner(cfg, agent_factory=factory) as runner:
            t0 = time.perf_counter()
            result = runner.run(runner.episodes()[0])
            wall = time.perf_counter() - t0
            acts = np.asarray(runner.world.act_ms or [(0.0, 0.0)])
    finally:
        b.close()
    if result.get("error"):
        raise SystemExit(f"decision run failed: {result['error']}")
    compute = [sum(v for k, v in d.items() if k != "sensing") for d in agents[0].decision_ms]
    frame_ms = float(np.median(acts[:, 1]))
    per_decision = float(np.median(compute)) + frame_ms
    return {"decision_hz": round(1000.0 / per_decision, 2), "decision_ms_median": round(per_decision, 2),
            "compute_ms_median": round(float(np.median(compute)), 2), "frame_wait_ms_median": round(frame_ms, 2),
            "motion_ms_median": round(float(np.median(acts[:, 0])), 2), "steps": result["steps"],
            "steps_per_s": round(result["steps"] / wall, 2)}


def kill_part(url: str, robot, kills: int) -> dict:
    times = []
    for _ in range(kills):
        proc = subprocess.Popen([sys.executable, "-c", DRIVER, url, TOKEN], cwd=ROOT, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        try:
            if proc.stdout.readline().strip() != "moving":
                raise SystemExit("the driver client did not start moving the robot")
            while robot.commanded() == (0.0, 0.0, 0.0):
                time.sleep(0.002)
            proc.send_signal(signal.SIGKILL)
            t = time.monotonic()
            while robot.commanded() != (0.0, 0.0, 0.0) and time.monotonic() - t < 5:
                time.sleep(0.0005)
            times.append((time.monotonic() - t) * 1e3)
        finally:
            proc.kill()
            proc.wait()
        time.sleep(0.3)
    return {"stop_after_kill_ms": round(float(np.median(times)), 2), "stop_after_kill_ms_max": round(max(times), 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="how long part 1 streams frames")
    ap.add_argument("--decisions", type=int, default=60, help="steps of the AECNav loop in part 2")
    ap.add_argument("--kills", type=int, default=5, help="SIGKILLed clients in part 3")
    ap.add_argument("--time-scale", type=float, default=4.0, help="emulator motion speed-up in part 2 (motion is not a decision cost)")
    args = ap.parse_args()
    from aecnav_plugins.robots.go2.emulator import EmulatedRobot
    from aecnav_plugins.sims.procedural.settings import ProceduralSettings

    robot = EmulatedRobot(ProceduralSettings(num_scenes=4, episodes_per_scene=4), time_scale=args.time_scale).start()
    out = {"load_avg_1m": float(open("/proc/loadavg").read().split()[0]) if os.path.exists("/proc/loadavg") else None,
           "width": 640, "height": 480}
    try:
        link = link_part(robot, args.seconds)
        print(f"link: rtt median {link['rtt_ms_median']} ms (p95 {link['rtt_ms_p95']}), {link['frames_per_s']} frames/s "
              f"of 640x480 RGB-D, {link['frame_kib_median']} KiB per frame (JPEG + PNG-16)", flush=True)
        robot.set_goal(None)
        dec = decision_part(robot, args.decisions)
        print(f"loop: {dec['decision_hz']} decisions/s ({dec['decision_ms_median']} ms: compute {dec['compute_ms_median']}, "
              f"frame {dec['frame_wait_ms_median']}); motion {dec['motion_ms_median']} ms per action, "
              f"{dec['steps_per_s']} steps/s of wall time", flush=True)
        b = BridgeThread(robot, token=TOKEN).start()
        try:
            kill = kill_part(b.url, robot, args.kills)
        finally:
            b.close()
        print(f"stop after SIGKILL: median {kill['stop_after_kill_ms']} ms, max {kill['stop_after_kill_ms_max']} ms", flush=True)
    finally:
        robot.close()
    out.update(link, **dec, **kill)
    keys = ("rtt_ms_median", "frames_per_s", "decision_hz", "stop_after_kill_ms")
    print(json.dumps({**{k: out[k] for k in keys}, **{k: v for k, v in out.items() if k not in keys}}))


if __name__ == "__main__":
    main()
