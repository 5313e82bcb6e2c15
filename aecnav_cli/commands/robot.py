"""``aecnav robot``: drive a real Go2 (``go2``) and serve one (``bridge``, real or ``--emulate``).

``go2`` runs the one shared episode runner and AECNav agent against the ``go2`` robot backend; the
run folder looks like a simulated run's (``config.yaml``, ``episodes.jsonl``, ``recordings/``), so
``aecnav replay`` renders it. Exit status: 0 only when the robot stopped at the target, 1 when it
did not, 130 after Ctrl-C (the robot is stopped first), 2 for a user error (one line).
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.text import Text

from aecnav_cli.errors import AecnavError, ConfigError

robot_app = typer.Typer(help="A real Unitree Go2 over the aecnav-link WebSocket, and its bridge.", no_args_is_help=True)
console = Console(markup=False)  # targets, labels and the bridge's reasons are text, never rich markup
DEFAULT_CONFIG = Path("configs/robots/go2.yaml")
BUILTIN_CONFIG = {"robot": {"type": "go2"}, "encoder": {"type": "c-radio-v4"}, "detector": {"type": "sam3"}, "nav": {},
                  "run": {"seed": 0}}
"""What configs/robots/go2.yaml holds, for when the command runs outside a checkout."""
LOOPBACK = ("127.0.0.1", "::1", "localhost")


def _load(config: Optional[Path], overrides: list[str]):
    from aecnav_cli.config import apply_overrides_to_data, build_config, read_yaml

    if config is not None:
        data = read_yaml(config)
    elif DEFAULT_CONFIG.is_file():
        data = read_yaml(DEFAULT_CONFIG)
    else:
        data = dict(BUILTIN_CONFIG)
    cfg = build_config(apply_overrides_to_data(data, overrides))
    if cfg.world_kind != "robot":
        raise ConfigError("this config drives a simulator; `aecnav robot go2` needs a 'robot:' section (configs/robots/go2.yaml)")
    return cfg


def resolve_robot_target(name: str, oracle: bool) -> str:
    """The goal category for ``--target``: strict against the emulator's categories with the oracle
    perception (it only knows those), open-vocabulary otherwise (known names are normalised)."""
    from aecnav_cli.config.targets import normalize_target, resolve_target
    from aecnav_plugins.sims.procedural.objects import CATEGORIES

    if oracle:
        return resolve_target(name, CATEGORIES)
    from aecnav_cli.nav.confusers import load_confusers

    known = list(CATEGORIES) + list(load_confusers().targets())
    try:
        return resolve_target(name, known)
    except ConfigError:
        key = normalize_target(name)
        if not key:
            raise
        return key  # an open-vocabulary goal with no cached confusers: goal evidence only


@robot_app.command("go2")
def go2(
    target: Optional[str] = typer.Option(None, "--target", "-t", help="what to find, e.g. 'coffee machine' (required unless --clear-estop)"),
    config: Optional[Path] = typer.Option(None, "--config", "-c", help="run config (default: configs/robots/go2.yaml)"),
    url: Optional[str] = typer.Option(None, "--url", help="the bridge, ws://HOST:PORT or wss://HOST:PORT (= --set robot.url=...)"),
    token: Optional[str] = typer.Option(None, "--token", help="the bridge's token (default: $AECNAV_ROBOT_TOKEN)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="run folder (default: results/robot-<timestamp>)"),
    record: bool = typer.Option(False, "--record", help="write the step log and video (aecnav replay renders them)"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="override a config field: dotted.path=value; repeatable"),
    panel: bool = typer.Option(True, "--panel/--no-panel", help="the live panel (off: one line per decision)"),
    clear_estop: bool = typer.Option(False, "--clear-estop", help="clear a latched e-stop on the bridge, then exit"),
    trust_remote_code: bool = typer.Option(False, "--trust-remote-code", help="allow backends to run code the config names "
                                           "(C-RADIOv4's torch.hub code, Hugging Face remote code, ...); see docs/security.md"),
) -> None:
    """Find TARGET with the robot in real time; exit 0 only when it stopped at the target."""
    from aecnav_cli.bench.benchmark import default_out_dir
    from aecnav_cli.files.userfiles import atomic_write_text

    if target is None and not clear_estop:
        raise AecnavError("give --target, e.g. --target 'coffee machine'")
    extra = list(overrides or [])
    if url:
        extra.append(f"robot.url={url}")
    if record:
        extra.append("run.record=true")
    cfg = _load(config, extra)
    oracle = cfg.encoder.type == "oracle" or cfg.detector.type == "oracle"
    goal = resolve_robot_target(target, oracle) if target is not None else "unknown"
    cfg = _load(config, extra + [f"robot.target={goal}"])
    from aecnav_cli.trust import grant, preflight

    if trust_remote_code:
        cfg = grant(cfg)  # recorded in the run's config.yaml, as `aecnav run` does
    if not clear_estop:
        preflight(cfg)  # refused here, before the link opens: not after the robot is up
    settings = cfg.robot.settings
    if token:  # the backend reads it from there; it is never written to config.yaml
        os.environ[getattr(settings, "token_env", "AECNAV_ROBOT_TOKEN")] = token
    from aecnav_cli.registry import get_registry

    probe = get_registry().create("robot", cfg.robot)  # fail fast (wrong token, no bridge) before the models load
    try:
        hello = probe.connect()
        if clear_estop:
            from aecnav_plugins.robots.go2 import protocol as P

            probe.client.send(P.CmdMode(P.Mode.CLEAR_ESTOP))
            console.print("e-stop cleared; the robot stays disarmed until a run arms it")
            return
    finally:
        client = getattr(probe, "client", None)
        if client is not None:  # leave the robot as it was: no stop, no arm (the real run arms it)
            client.close()
            probe.client = None
    kind = f"emulated {hello.get('robot', 'robot')}" if hello.get("emulated") else hello.get("robot", "robot")
    console.print(f"connected to {kind} at {getattr(settings, 'url', '?')} (session {hello.get('session_id', '?')[:8]}); target {goal!r}")
    stamp = default_out_dir()
    out_dir = Path(out) if out else stamp.with_name("robot-" + stamp.name)
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "config.yaml", cfg.to_yaml())
    code = _drive(cfg, out_dir, goal, panel)
    sys.exit(code)


def _drive(cfg, out_dir: Path, goal: str, panel: bool) -> int:
    from rich.live import Live

    from aecnav_cli.bench.results import append_jsonl
    from aecnav_cli.episode.runner import EpisodeRunner, _default_agent_factory
    from aecnav_cli.commands.robot_panel import PanelAgent, link_line

    holder: dict = {}
    live = Live(console=console, refresh_per_second=8, transient=False) if panel else None

    def factory(nav, encoder, detector):
        agent = PanelAgent(_default_agent_factory(nav, encoder, detector), live, None, goal,
                           None if panel else (lambda line: console.print(line, highlight=False, soft_wrap=True)))
        holder["agent"] = agent
        return agent

    runner = EpisodeRunner(cfg, agent_factory=factory)
    world = runner.world
    object.__setattr__(holder["agent"], "_world", world)
    recordings = out_dir / "recordings" if cfg.run.record else None
    spec = runner.episodes()[0]
    result: dict
    try:
        world.connect()
        object.__setattr__(holder["agent"], "_link", world.client)
        if live is not None:
            live.start()
        try:
            result = runner.run(spec, recording_dir=recordings)
        finally:
            if live is not None:
                stop_live(live)
    except KeyboardInterrupt:
        stopped = _stop(world)
        console.print(f"interrupted: robot {'stopped' if stopped else 'stop sent (no confirmation: the bridge stops on the link drop)'}")
        append_jsonl(out_dir / "episodes.jsonl", {"episode_id": spec.episode_id, "object_category": goal, "success": False,
                                                  "failure_cause": "interrupted", "stopped_at_target": False})
        runner.close()
        return 130
    _stop(world)
    link = link_line(world.client)
    runner.close()
    reached = bool(result.get("stopped")) and str(result.get("last_reason") or "").startswith("target reached")
    truth = result.get("distance_to_goal") is not None
    at_target = reached and (bool(result.get("success")) if truth else True)
    result["stopped_at_target"] = at_target
    result["success_source"] = "emulator_truth" if truth else "agent"
    if not truth:
        result["success"] = at_target  # a real robot has no ground truth: the agent's own verdict
    decisions = getattr(holder.get("agent"), "decision_ms", [])
    if decisions:
        import numpy as np

        totals = [sum(d.values()) for d in decisions[1:]] or [sum(decisions[0].values())]
        result["decision_ms_median"] = round(float(np.median(totals)), 2)
    append_jsonl(out_dir / "episodes.jsonl", result)
    if result.get("error"):
        console.print(Text.assemble(("error:", "red"), " ", str(result["error"])), highlight=False)
    dist = result.get("distance_to_goal")
    console.print(f"{'stopped at the target' if at_target else 'did not stop at the target'}: {result.get('steps')} steps, "
                  f"{result.get('path_length') or 0:.1f} m, last reason {result.get('last_reason')!r}"
                  + (f", {dist:.2f} m from the goal (emulator truth)" if dist is not None else ""), highlight=False)
    console.print(link, highlight=False)
    console.print(f"run: {out_dir}/episodes.jsonl" + (f", replay: aecnav replay {recordings}/{spec.episode_id}" if recordings else ""))
    return 0 if at_target else 1


def stop_live(live) -> None:
    """Stop the live panel and end its last line: rich ends it only on a terminal, so piped output
    would glue the next line to the panel's last ("bridge IDLE/WP_REACHEDstopped at the target")."""
    live.stop()
    if not live.console.is_terminal:
        live.console.line()


def _stop(world) -> bool:
    try:
        return bool(world.stop_robot(timeout_s=1.0))
    except Exception:
        return False


@robot_app.command("bridge")
def bridge(
    emulate: bool = typer.Option(False, "--emulate", help="serve the emulator (a procedural house) instead of the hardware"),
    seed: int = typer.Option(0, "--seed", help="--emulate: the house set seed"),
    host: str = typer.Option("127.0.0.1", "--host", help="interface to listen on (loopback unless you name one, e.g. 0.0.0.0)"),
    port: int = typer.Option(8765, "--port", help="TCP port (0 picks a free one and prints it)"),
    token: Optional[str] = typer.Option(None, "--token", help="the token clients must prove (default: $AECNAV_ROBOT_TOKEN)"),
    no_token: bool = typer.Option(False, "--no-token", help="accept clients without a token (loopback only)"),
    tls_cert: Optional[Path] = typer.Option(None, "--tls-cert", help="PEM certificate: serve wss://"),
    tls_key: Optional[Path] = typer.Option(None, "--tls-key", help="PEM private key of --tls-cert"),
    max_message_mb: float = typer.Option(8.0, "--max-message-mb", help="largest message accepted, MiB (bigger ones close the link)"),
    frame_hz: float = typer.Option(10.0, "--frame-hz", help="frames per second sent to the workstation"),
    ttl_ms: int = typer.Option(300, "--ttl-ms", help="stop when no valid command or heartbeat arrived within this, ms"),
    time_scale: float = typer.Option(1.0, "--time-scale", help="--emulate: simulated seconds per wall second (CI runs faster)"),
    iface: Optional[str] = typer.Option(None, "--iface", help="hardware: the network interface to the robot (e.g. eth0)"),
    camera_height: float = typer.Option(0.40, "--camera-height", help="hardware: D455 optical centre over the floor, m"),
    camera_forward: float = typer.Option(0.28, "--camera-forward", help="hardware: D455 ahead of the body centre, m"),
    camera_pitch: float = typer.Option(0.0, "--camera-pitch", help="hardware: D455 tilt, degrees (up > 0)"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="--emulate: a procedural-sim setting, field=value; repeatable"),
    camera_file: Optional[Path] = typer.Option(None, "--camera-file", help="hardware: play a recorded D455 session (.db3 or .bag) instead of the camera"),
    camera_emulator: bool = typer.Option(False, "--camera-emulator", help="hardware, EMULATOR ONLY: a software D455 rendering the house of `aecnav robot dds-go2 --publish-truth`"),
    dds_domain: int = typer.Option(0, "--dds-domain", help="hardware: the DDS domain id of the robot (a Go2 uses 0)"),
) -> None:
    """Serve the robot (or the emulator) to one workstation over aecnav-link v1."""
    import asyncio
    import signal

    from aecnav_plugins.robots.go2 import protocol as P
    from aecnav_plugins.robots.go2.bridge import Bridge, BridgeOptions, server_ssl, token_from
    from aecnav_plugins.robots.go2.safety import SafetyConfig

    from aecnav_plugins.robots.go2.client import require_websockets

    require_websockets()
    check_bridge_options(port=port, max_message_mb=max_message_mb, frame_hz=frame_hz, time_scale=time_scale,
                         camera_height=camera_height, camera_forward=camera_forward, camera_pitch=camera_pitch,
                         dds_domain=dds_domain)
    if camera_file is not None and camera_emulator:
        raise AecnavError("give --camera-file or --camera-emulator, not both")
    if emulate and (camera_file is not None or camera_emulator):
        raise AecnavError("--camera-file and --camera-emulator are for the hardware bridge; drop --emulate")
    if camera_file is not None and not camera_file.is_file():
        raise AecnavError(f"--camera-file {camera_file}: no such file")
    secret = token_from(token)
    if secret is None and not no_token:
        raise AecnavError("the bridge needs a token: --token T or $AECNAV_ROBOT_TOKEN (or --no-token on loopback)")
    if secret is not None and not no_token and len(secret) < MIN_TOKEN_CHARS:
        raise AecnavError(f"the token has {len(secret)} characters; use at least {MIN_TOKEN_CHARS} "
                          "(python -c \"import secrets; print(secrets.token_urlsafe(24))\")")
    if no_token and host not in LOOPBACK:
        raise AecnavError(f"--no-token with --host {host}: a bridge off loopback must require a token")
    if bool(tls_cert) != bool(tls_key):
        raise AecnavError("give both --tls-cert and --tls-key for wss://")
    if not 1 <= ttl_ms <= P.MAX_TTL_MS:
        raise AecnavError(f"--ttl-ms {ttl_ms}: expected 1..{P.MAX_TTL_MS}")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    logging.getLogger("aecnav.robot.ws").setLevel(logging.WARNING)
    if emulate:
        robot = _emulator(seed, time_scale, overrides or [])
    else:
        robot = _hardware(iface, camera_height, camera_forward, camera_pitch, dds_domain,
                          str(camera_file) if camera_file else None, camera_emulator, frame_hz)
    options = BridgeOptions(token=None if no_token else secret, frame_hz=frame_hz,
                            max_message_bytes=int(max_message_mb * 1024 * 1024),
                            safety=SafetyConfig(ttl_s=ttl_ms / 1000.0), robot_name="go2")
    ssl = server_ssl(str(tls_cert) if tls_cert else None, str(tls_key) if tls_key else None)
    server = Bridge(robot, options)

    def ready(bound: int) -> None:
        scheme = "wss" if ssl else "ws"
        what = (f"emulated go2 (seed {seed}; the client's target chooses the episode, {robot.goal!r} until one asks)"
                if emulate else
                f"the DDS-level go2 (goal {robot.goal}) through the hardware adapters" if camera_emulator else "go2")
        print(f"bridge ready: {scheme}://{host}:{bound} serving {what}", flush=True)

    async def main() -> None:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        await server.serve(host, port, ssl=ssl, stop=stop, ready=ready)

    try:
        asyncio.run(main())
    except OSError as exc:
        raise AecnavError(f"cannot listen on {host}:{port} ({exc.strerror or exc})") from None
    finally:
        robot.stop()
        robot.close()
    print(f"bridge stopped: robot stopped; {server.sessions} session(s), {server.refused} refused, "
          f"{server.rejected} messages rejected", flush=True)


def _emulator(seed: int, time_scale: float, overrides: list[str]):
    from aecnav_cli.config import _validate, parse_override
    from aecnav_plugins.robots.go2.emulator import EmulatedRobot
    from aecnav_plugins.sims.procedural.settings import ProceduralSettings

    fields = {"seed": seed, "num_scenes": 4, "episodes_per_scene": 4}
    for text in overrides:
        path, value = parse_override(text)
        fields[".".join(path)] = value
    settings = _validate(ProceduralSettings, fields, "emulator")
    if not time_scale > 0:
        raise AecnavError(f"--time-scale {time_scale}: must be > 0")
    try:
        return EmulatedRobot(settings, time_scale=time_scale).start()
    except ValueError as exc:
        raise AecnavError(f"emulator: {exc}") from None


MIN_TOKEN_CHARS = 12
"""A shorter token is refused: HMAC over a challenge hides it on the wire, not from a guesser."""


def check_bridge_options(**values: float) -> None:
    """One-line refusal of a bridge option that would start a bridge serving nothing, or crash it."""
    import math

    bounds = {"port": (0, 65535, True), "max_message_mb": (0.0625, 256.0, True), "frame_hz": (0.0, 120.0, False),
              "time_scale": (0.0, 100.0, False), "camera_height": (0.0, 3.0, False), "camera_forward": (-2.0, 2.0, True),
              "camera_pitch": (-90.0, 90.0, True), "dds_domain": (0, 232, True)}
    for name, value in values.items():
        lo, hi, closed = bounds[name]
        flag = "--" + name.replace("_", "-")
        if not math.isfinite(value):
            raise AecnavError(f"{flag} {value}: must be a finite number")
        if not (lo <= value <= hi if closed else lo < value <= hi):
            span = f"{lo:g} .. {hi:g}" if closed else f"more than {lo:g}, at most {hi:g}"
            raise AecnavError(f"{flag} {value}: expected {span}")


def _hardware(iface: str | None, height: float, forward: float, pitch: float, domain: int = 0,
              camera_file: str | None = None, camera_emulator: bool = False, frame_hz: float = 10.0):
    """The real adapters: SportClient over CycloneDDS and a D455 (device, file, or the emulator's software one)."""
    import time

    from aecnav_plugins.robots.go2.emulator import base_from_camera
    from aecnav_plugins.robots.go2.hardware import HardwareRobot, UnitreeSport
    from aecnav_plugins.robots.go2.realsense import EmulatorFeed, RealSenseCamera

    sport = UnitreeSport(iface, domain=domain)
    if not camera_emulator:
        camera = RealSenseCamera(file=camera_file)
        return HardwareRobot(camera, sport, base_from_camera(height, forward, pitch))
    from aecnav_plugins.robots.go2.dds_go2 import TRUTH_TOPIC, truth_reader

    std = __import__("unitree_sdk2py.idl.std_msgs.msg.dds_", fromlist=["String_"])
    sub, box = truth_reader(sport.channel, std)
    deadline = time.monotonic() + 15.0
    while box["latest"] is None and time.monotonic() < deadline:
        time.sleep(0.05)
    if box["latest"] is None:
        sport.close()
        raise AecnavError(f"--camera-emulator: nothing on {TRUTH_TOPIC} within 15 s; start "
                          f"`aecnav robot dds-go2 --publish-truth --domain {domain}` first (emulator only)")
    feed = EmulatorFeed(box["latest"], sport.pose, fps=frame_hz, latest=lambda: box["latest"])
    feed.truth_subscriber = sub  # held: a released subscriber stops receiving
    camera = RealSenseCamera(software=feed.device, sidecar=feed.sidecar)
    return HardwareRobot(camera, sport, base_from_camera(feed.camera_height), feed=feed)


@robot_app.command("dds-go2")
def dds_go2(
    seed: int = typer.Option(0, "--seed", help="the house set seed"),
    goal: Optional[str] = typer.Option(None, "--goal", help="start at the first episode asking for this category"),
    domain: int = typer.Option(0, "--domain", help="DDS domain id (pick one per test session to keep runs apart)"),
    iface: str = typer.Option("lo", "--iface", help="network interface for CycloneDDS (loopback unless you name one)"),
    state_hz: float = typer.Option(500.0, "--state-hz", help="rt/sportmodestate rate, Hz (the Go2 publishes ~500)"),
    time_scale: float = typer.Option(1.0, "--time-scale", help="simulated seconds per wall second"),
    publish_truth: bool = typer.Option(False, "--publish-truth", help="EMULATOR ONLY: publish the house for `robot bridge --camera-emulator`"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="a procedural-sim setting, field=value; repeatable"),
) -> None:
    """A Go2 at the DDS level: the emulator's body served by unitree_sdk2py's RPC Server over CycloneDDS.

    Control lines on stdin make it misbehave (docs/robot.md); each call received is a JSON line on stdout."""
    import math

    from aecnav_plugins.robots.go2.dds_go2 import serve

    for flag, value, lo, hi in (("--domain", domain, 0, 232), ("--state-hz", state_hz, 1.0, 2000.0)):
        if not (math.isfinite(value) and lo <= value <= hi):
            raise AecnavError(f"{flag} {value}: expected {lo:g} .. {hi:g}")
    robot = _emulator(seed, time_scale, overrides or [])
    if goal is not None:
        from aecnav_cli.config.targets import normalize_target

        if not robot.set_goal(normalize_target(goal)):
            robot.close()
            raise AecnavError(f"--goal {goal!r}: no episode of this house set asks for it; try one of {robot.categories()}")
    serve(robot, domain, iface, state_hz, publish_truth)


