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

from aecnav_cli.errors import AecnavError, ConfigError

robot_app = typer.Typer(help="A real Unitree Go2 over the aecnav-link WebSocket, and its bridge.", no_args_is_help=True)
console = Console()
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
        console.print(f"[red]error:[/red] {result['error']}", highlight=False)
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
) -> None:
    """Serve the robot (or the emulator) to one workstation over aecnav-link v1."""
    import asyncio
    import signal

    from aecnav_plugins.robots.go2 import protocol as P
    from aecnav_plugins.robots.go2.bridge import Bridge, BridgeOptions, server_ssl, token_from
    from aecnav_plugins.robots.go2.safety import SafetyConfig

    from aecnav_plugins.robots.go2.client import require_websockets

    require_websockets()
    secret = token_from(token)
    if secret is None and not no_token:
        raise AecnavError("the bridge needs a token: --token T or $AECNAV_ROBOT_TOKEN (or --no-token on loopback)")
    if no_token and host not in LOOPBACK:
        raise AecnavError(f"--no-token with --host {host}: a bridge off loopback must require a token")
    if bool(tls_cert) != bool(tls_key):
        raise AecnavError("give both --tls-cert and --tls-key for wss://")
    if not 1 <= ttl_ms <= P.MAX_TTL_MS:
        raise AecnavError(f"--ttl-ms {ttl_ms}: expected 1..{P.MAX_TTL_MS}")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    logging.getLogger("aecnav.robot.ws").setLevel(logging.WARNING)
    robot = _emulator(seed, time_scale, overrides or []) if emulate else _hardware(iface, camera_height, camera_forward, camera_pitch)
    options = BridgeOptions(token=None if no_token else secret, frame_hz=frame_hz,
                            max_message_bytes=int(max_message_mb * 1024 * 1024),
                            safety=SafetyConfig(ttl_s=ttl_ms / 1000.0), robot_name="go2")
    ssl = server_ssl(str(tls_cert) if tls_cert else None, str(tls_key) if tls_key else None)
    server = Bridge(robot, options)

    def ready(bound: int) -> None:
        scheme = "wss" if ssl else "ws"
        what = (f"emulated go2 (seed {seed}; the client's target chooses the episode, {robot.goal!r} until one asks)"
                if emulate else "go2")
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


def _hardware(iface: str | None, height: float, forward: float, pitch: float):
    from aecnav_plugins.robots.go2.emulator import base_from_camera
    from aecnav_plugins.robots.go2.hardware import HardwareRobot, RealSenseCamera, UnitreeSport

    sport = UnitreeSport(iface)
    camera = RealSenseCamera()
    return HardwareRobot(camera, sport, base_from_camera(height, forward, pitch))
