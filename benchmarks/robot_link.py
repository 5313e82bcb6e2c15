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

``--hardware-path`` puts the hardware adapters and the DDS-level Go2 in the loop instead: an
``aecnav robot dds-go2 --publish-truth`` process on loopback DDS (a domain of this run), and in
this process the bridge's own ``UnitreeSport`` (SportClient over CycloneDDS) and ``RealSenseCamera``
(librealsense, fed by the emulator's renders through a software_device at ``--camera-fps``). Part 1
then streams the camera's frames as they come (no re-sent frame), part 3 measures the stop at the
robot (its first zero Move or StopMove after the kill, CLOCK_MONOTONIC on both sides), and a part 0
adds ``dds_move_ms_median``: from ``SportClient.Move`` returning in the bridge to the robot's handler.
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


def _moving_driver(url: str) -> subprocess.Popen:
    """The workstation client of DRIVER, started and past its "moving" line (the one the kill tests kill)."""
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, url, TOKEN], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    if proc.stdout.readline().strip() != "moving":
        proc.kill()
        raise SystemExit("the driver client did not start moving the robot")
    return proc


def kill_part(url: str, robot, kills: int) -> dict:
    times = []
    for _ in range(kills):
        proc = _moving_driver(url)
        try:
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


class DdsGo2Process:
    """``aecnav robot dds-go2`` as a child: its JSON event lines are collected by a thread."""

    def __init__(self, domain: int, state_hz: float, extra: list[str]):
        import threading

        self.p = subprocess.Popen([sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()", "robot", "dds-go2",
                                   "--domain", str(domain), "--state-hz", str(state_hz), "--publish-truth", *extra],
                                  cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        self.events: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()
        deadline = time.monotonic() + 120
        while not any(e.get("ready") for e in self.events[:5]) and time.monotonic() < deadline and self.p.poll() is None:
            time.sleep(0.05)
        if not any(e.get("ready") for e in self.events[:5]):
            self.close()
            raise SystemExit("the DDS-level Go2 did not start")

    def _read(self) -> None:
        for line in self.p.stdout:
            if line.startswith("{"):
                try:
                    self.events.append(json.loads(line))
                except ValueError:
                    pass

    def first(self, pred, since: float, timeout_s: float) -> dict | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for e in list(self.events):
                if e.get("t", 0.0) >= since and pred(e):
                    return e
            time.sleep(0.0005)
        return None

    def close(self) -> None:
        self.p.terminate()
        try:
            self.p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.p.kill()


def dds_part(sport, go2: DdsGo2Process, calls: int) -> dict:
    """Part 0: SportClient.Move(0, 0, 0) ``calls`` times; each one's arrival at the robot's handler."""
    sent = []
    t0 = time.monotonic()
    for _ in range(calls):
        sent.append(time.monotonic())
        sport.client.Move(0.0, 0.0, 0.0)
        time.sleep(0.01)
    time.sleep(0.5)
    got = [e["t"] for e in go2.events if e.get("api") == "Move" and e.get("t", 0) >= t0]
    lat = [(r - s) * 1e3 for s, r in zip(sent, got)] if len(got) == len(sent) else []
    if not lat:
        raise SystemExit(f"{len(got)} of {calls} Move calls reached the DDS-level Go2")
    return {"dds_move_ms_median": round(float(np.median(lat)), 3), "dds_move_ms_p95": round(float(np.percentile(lat, 95)), 3)}


def kill_part_at_robot(url: str, go2: DdsGo2Process, kills: int) -> dict:
    times = []
    for _ in range(kills):
        proc = _moving_driver(url)
        try:
            if go2.first(lambda e: e.get("api") == "Move" and e["x"] > 0, time.monotonic() - 1.0, 5.0) is None:
                raise SystemExit("no Move reached the DDS-level Go2")
            proc.send_signal(signal.SIGKILL)
            t = time.monotonic()
            stop = go2.first(lambda e: e.get("api") == "StopMove" or (e.get("api") == "Move" and e["x"] == e["z"] == 0.0),
                             t, 5.0)
            times.append((stop["t"] - t) * 1e3 if stop else 5000.0)
        finally:
            proc.kill()
            proc.wait()
        time.sleep(0.3)
    return {"stop_after_kill_ms": round(float(np.median(times)), 2), "stop_after_kill_ms_max": round(max(times), 2)}


def hardware_main(args) -> None:
    from aecnav_cli.commands.robot import _hardware

    domain = 1 + os.getpid() % 232
    go2 = DdsGo2Process(domain, args.state_hz, ["--time-scale", str(args.time_scale)])
    robot = None
    out = {"load_avg_1m": float(open("/proc/loadavg").read().split()[0]) if os.path.exists("/proc/loadavg") else None,
           "path": "hardware", "dds_domain": domain, "state_hz": args.state_hz, "camera_fps": args.camera_fps}
    try:
        robot = _hardware("lo", 0.4, 0.0, 0.0, domain, None, True, args.camera_fps)
        out.update(width=robot.camera.width, height=robot.camera.height)
        deadline = time.monotonic() + 10
        while robot.capture() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        dds = dds_part(robot.sport, go2, 200)
        print(f"dds: SportClient.Move to the robot's handler, median {dds['dds_move_ms_median']} ms "
              f"(p95 {dds['dds_move_ms_p95']})", flush=True)
        b = BridgeThread(robot, token=TOKEN, frame_hz=200.0).start()
        try:
            from aecnav_plugins.robots.go2.client import LinkClient

            client = LinkClient(b.url, TOKEN).start()
            try:
                client.wait_connected(20)
                time.sleep(0.5)
                n0, t0 = client.health.frames, time.monotonic()
                time.sleep(args.seconds)
                fps = (client.health.frames - n0) / (time.monotonic() - t0)
                rtts = list(client.health.rtts_ms)[-int(args.seconds * 10):]
            finally:
                client.close()
        finally:
            b.close()
        link = {"rtt_ms_median": round(float(np.median(rtts)), 3), "rtt_ms_p95": round(float(np.percentile(rtts, 95)), 3),
                "frames_per_s": round(fps, 2)}
        print(f"link: rtt median {link['rtt_ms_median']} ms (p95 {link['rtt_ms_p95']}), {link['frames_per_s']} frames/s "
              f"of {out['width']}x{out['height']} RGB-D through librealsense", flush=True)
        dec = decision_part(robot, args.decisions)
        print(f"loop: {dec['decision_hz']} decisions/s ({dec['decision_ms_median']} ms: compute {dec['compute_ms_median']}, "
              f"frame {dec['frame_wait_ms_median']}); motion {dec['motion_ms_median']} ms per action", flush=True)
        b = BridgeThread(robot, token=TOKEN).start()
        try:
            kill = kill_part_at_robot(b.url, go2, args.kills)
        finally:
            b.close()
        print(f"stop after SIGKILL, at the robot: median {kill['stop_after_kill_ms']} ms, max {kill['stop_after_kill_ms_max']} ms",
              flush=True)
    finally:
        if robot is not None:
            robot.close()
        go2.close()
    out.update(link, **dec, **kill, **dds)
    keys = ("rtt_ms_median", "frames_per_s", "decision_hz", "stop_after_kill_ms", "dds_move_ms_median")
    print(json.dumps({**{k: out[k] for k in keys}, **{k: v for k, v in out.items() if k not in keys}}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="how long part 1 streams frames")
    ap.add_argument("--decisions", type=int, default=60, help="steps of the AECNav loop in part 2")
    ap.add_argument("--kills", type=int, default=5, help="SIGKILLed clients in part 3")
    ap.add_argument("--time-scale", type=float, default=4.0, help="emulator motion speed-up in part 2 (motion is not a decision cost)")
    ap.add_argument("--hardware-path", action="store_true",
                    help="the hardware adapters (SportClient over CycloneDDS, librealsense) against the DDS-level Go2")
    ap.add_argument("--state-hz", type=float, default=500.0, help="--hardware-path: rt/sportmodestate rate of the DDS-level Go2")
    ap.add_argument("--camera-fps", type=float, default=15.0, help="--hardware-path: frames the software D455 is fed per second")
    args = ap.parse_args()
    if args.hardware_path:
        return hardware_main(args)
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
