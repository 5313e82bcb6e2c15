"""The robot-side bridge: serves ``aecnav-link`` v1 over one WebSocket (``aecnav robot bridge``).

One controlling session at a time. A connection gets a CHALLENGE and must answer with a HELLO whose
``auth`` is HMAC-SHA256(token, nonce) within ``AUTH_TIMEOUT_S``; anything else is logged and closed
with 1008 (policy violation). A newer authenticated session replaces an older one, and every new
session finds the robot stopped and DISARMED. Malformed, replayed (seq not increasing) and
out-of-order messages are rejected with a reason (logged, counted, answered by a STATUS with reason
REJECTED) and the session goes on; a message over ``max_message_bytes`` closes the connection (1009).

Tasks: the control loop (``safety.MotionAuthority.tick`` at ``control_hz``), the camera loop (a
frame every 1/frame_hz, sent only when the previous send has finished: the newest frame, never a
queue of old ones), STATUS at ``status_hz`` and on every change, and the receive loop.
"""

from __future__ import annotations

import asyncio
import logging
import os
import re
import secrets
import time
import uuid
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aecnav_plugins.robots.go2 import protocol as P
from aecnav_plugins.robots.go2.images import encode_color, encode_depth
from aecnav_plugins.robots.go2.safety import MOVING, MotionAuthority, SafetyConfig

log = logging.getLogger("aecnav.robot.bridge")
AUTH_TIMEOUT_S = 2.0
POLICY_VIOLATION = 1008
TRY_AGAIN_LATER = 1013
MAX_PENDING = 8
"""Connections not yet authenticated at once; more are closed at once with 1013 (try again later)."""
MAX_HELLO_BYTES = P.MAX_JSON_BYTES + P.HEADER.size
"""What an unauthenticated connection may send in one message (the HELLO); more closes it with 1009
before the rest is read, so strangers cannot make the bridge buffer 8 MiB each."""
_VERSION = re.compile(r"^%d\.(0|[1-9][0-9]{0,3})$" % P.VERSION)


@dataclass
class BridgeOptions:
    token: str | None
    """None only with an explicit ``--no-token`` (loopback experiments)."""
    frame_hz: float = 10.0
    status_hz: float = 10.0
    state_hz: float = 20.0
    max_message_bytes: int = P.MAX_MESSAGE_BYTES
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    robot_name: str = "go2"


class _Session:
    def __init__(self, ws: Any, hello: dict[str, Any]):
        self.ws = ws
        self.id = str(uuid.uuid4())
        self.hello = hello
        self.seq = 0
        self.guard = P.SeqGuard(int(hello.pop("_seq", -1)))
        self.sending_frame = False
        self.last_frame_no = -1
        self.rejected = 0
        self.color_enc = P.ColorEnc.RAW_RGB8 if hello.get("color") == "raw" else P.ColorEnc.JPEG
        self.depth_enc = P.DepthEnc.RAW_U16 if hello.get("depth") == "raw" else P.DepthEnc.PNG16
        self.want_truth = bool(hello.get("truth", False))

    def next_seq(self) -> int:
        self.seq += 1
        return self.seq


class Bridge:
    """Serves one robot (``HardwareRobot`` or ``emulator.EmulatedRobot``) to one workstation at a time."""

    def __init__(self, robot: Any, options: BridgeOptions):
        self.robot = robot
        self.opt = options
        self.authority = MotionAuthority(robot, options.safety)
        self.session: _Session | None = None
        self.refused = 0
        self.rejected = 0
        self.last_reject = ""
        self.sessions = 0
        self.pending = 0
        """Connections in the handshake now (not yet authenticated)."""
        self._frame_now: asyncio.Event | None = None

    # -- public ---------------------------------------------------------------------------

    async def serve(self, host: str = "127.0.0.1", port: int = 8765, ssl: Any = None,
                    stop: asyncio.Event | None = None, ready: Any = None) -> None:
        """Serve until ``stop`` is set; ``ready(port)`` is called once listening (port 0 picks one)."""
        from websockets.asyncio.server import serve

        stop = stop or asyncio.Event()
        self._frame_now = asyncio.Event()
        loops = [asyncio.create_task(self._control_loop(stop)), asyncio.create_task(self._camera_loop(stop)),
                 asyncio.create_task(self._status_loop(stop))]
        try:
            async with serve(self._handle, host, port, ssl=ssl, max_size=MAX_HELLO_BYTES, compression=None, max_queue=4,
                             subprotocols=[P.SUBPROTOCOL], ping_interval=1.0, ping_timeout=2.0,
                             open_timeout=AUTH_TIMEOUT_S, close_timeout=1.0, logger=logging.getLogger("aecnav.robot.ws"),
                             select_subprotocol=lambda conn, offered: P.SUBPROTOCOL if P.SUBPROTOCOL in offered else None,
                             ) as server:
                bound = server.sockets[0].getsockname()[1]
                log.info("bridge listening on %s://%s:%d (%s)", "wss" if ssl else "ws", host, bound,
                         "emulated" if getattr(self.robot, "emulated", False) else "hardware")
                if ready is not None:
                    ready(bound)
                await stop.wait()
        finally:
            for t in loops:
                t.cancel()
            self.authority.link_lost()

    # -- connections ----------------------------------------------------------------------

    async def _refuse(self, ws: Any, why: str) -> None:
        self.refused += 1
        peer = getattr(ws, "remote_address", None)
        log.warning("refused client %s: %s", peer, why)
        try:
            await ws.close(POLICY_VIOLATION, why[:120])
        except Exception:
            pass

    async def _handshake(self, ws: Any) -> dict[str, Any] | None:
        if ws.subprotocol != P.SUBPROTOCOL:
            await self._refuse(ws, f"no {P.SUBPROTOCOL} subprotocol offered")
            return None
        nonce = secrets.token_bytes(P.NONCE_BYTES)
        await ws.send(P.encode(P.Challenge(nonce), 1, time.time_ns()))
        try:
            raw = await asyncio.wait_for(ws.recv(), AUTH_TIMEOUT_S)
            header, body = P.decode(raw, MAX_HELLO_BYTES)
        except asyncio.TimeoutError:
            await self._refuse(ws, "no HELLO within the authentication timeout")
            return None
        except P.LinkError as exc:
            await self._refuse(ws, f"bad first message: {exc}")
            return None
        if not isinstance(body, P.Hello):
            await self._refuse(ws, f"expected HELLO, got {header.msg_type.name}")
            return None
        hello = body.data
        if hello.get("protocol") != "aecnav-link" or not _VERSION.match(str(hello.get("version", ""))):
            await self._refuse(ws, f"unsupported protocol {hello.get('protocol')!r} {hello.get('version')!r}")
            return None
        if self.opt.token is not None and not P.check_auth(self.opt.token, nonce, hello.get("auth")):
            await self._refuse(ws, "wrong token")
            return None
        hello["_seq"] = header.seq  # the session's first seq: anything later must exceed it
        ws.protocol.max_message_size = self.opt.max_message_bytes  # authenticated: the session's own cap
        return hello

    async def _handle(self, ws: Any) -> None:
        if self.pending >= MAX_PENDING:
            self.refused += 1
            log.warning("refused client %s: %d connections already authenticating",
                        getattr(ws, "remote_address", None), self.pending)
            try:
                await ws.close(TRY_AGAIN_LATER, "too many unauthenticated connections")
            except Exception:
                pass
            return
        self.pending += 1
        try:
            hello = await self._handshake(ws)
        except Exception as exc:  # the peer vanished mid-handshake, or sent more than a HELLO
            log.info("handshake ended: %s", exc)
            return
        finally:
            self.pending -= 1
        if hello is None:
            return
        old = self.session
        session = _Session(ws, hello)
        self.session = session
        self.sessions += 1
        self.authority.session_started()
        if old is not None:
            log.info("session %s replaced by a new one", old.id)
            asyncio.ensure_future(old.ws.close(1000, "replaced by a newer session"))
        goal = hello.get("goal")
        if getattr(self.robot, "emulated", False) and isinstance(goal, str) and goal != self.robot.goal:
            if not hasattr(self.robot, "set_goal"):
                log.warning("the DDS-level Go2 was started for %r; the client asked for %r", self.robot.goal, goal)
            elif not await asyncio.to_thread(self.robot.set_goal, goal):
                log.warning("emulator: no episode asks for %r; keeping %r", goal, self.robot.goal)
        log.info("session %s from %s", session.id, getattr(ws, "remote_address", None))
        try:
            await ws.send(P.encode(P.Hello(self._hello(session)), session.next_seq(), time.time_ns()))
            await self._receive(session)
        except Exception as exc:
            log.info("session %s ended: %s", session.id, type(exc).__name__)
        finally:
            if self.session is session:
                self.session = None
                self.authority.link_lost()
                log.info("session %s closed: robot stopped and disarmed", session.id)

    def _hello(self, session: _Session) -> dict[str, Any]:
        cam = self.robot.camera
        s, lim = self.opt.safety, self.opt.safety.limits
        data: dict[str, Any] = {
            "protocol": "aecnav-link", "version": f"{P.VERSION}.{P.MINOR}", "session_id": session.id,
            "robot": self.opt.robot_name, "emulated": bool(getattr(self.robot, "emulated", False)),
            "camera": {"width": cam.width, "height": cam.height, "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
                       "depth_min_m": cam.depth_min_m, "depth_max_m": cam.depth_max_m, "aligned_to": "color"},
            "T_base_camera": np.asarray(self.robot.base_from_camera(), float).round(6).tolist(), "calib_id": 1,
            "limits": {"vx": lim.vx, "vy": lim.vy, "wz": lim.wz, "ax": lim.ax, "awz": lim.awz},
            "ttl_ms": int(s.ttl_s * 1000), "max_ttl_ms": int(s.max_ttl_s * 1000),
            "pose_max_age_ms": int(s.pose_max_age_s * 1000), "frame_max_age_ms": int(s.frame_max_age_s * 1000),
            "control_hz": s.control_hz, "frame_hz": self.opt.frame_hz,
            "encodings": {"color": ["jpeg", "raw"], "depth": ["png16", "raw"]},
        }
        if data["emulated"]:
            data["categories"] = self.robot.categories()
            data["goal"] = self.robot.goal
        return data

    async def _receive(self, session: _Session) -> None:
        async for raw in session.ws:
            now = time.monotonic()
            if self.session is not session:
                return
            try:
                header, body = P.decode(raw, self.opt.max_message_bytes)
                if header.msg_type not in P.CLIENT_TYPES:
                    raise P.LinkError(f"{header.msg_type.name} is not a workstation message")
                if not session.guard.accept(header.seq):
                    raise P.LinkError(f"seq {header.seq} not above {session.guard.last} (replayed or out of order)")
            except P.LinkError as exc:
                self._reject(session, str(exc))
                continue
            if isinstance(body, P.Ping):
                t2 = time.time_ns()
                self.authority.heartbeat(now)
                await session.ws.send(P.encode(P.Pong(body.t1_ns, t2, time.time_ns()), session.next_seq(), time.time_ns()))
            elif isinstance(body, P.Hello):
                self._reject(session, "HELLO after the handshake")
            elif isinstance(body, P.Pong):
                self.authority.heartbeat(now)
            else:
                self.authority.command(header.seq, body, now)
                self._tick(now)  # act on a command at once, not at the next control period
                await self._send_status(session)

    def _reject(self, session: _Session, why: str) -> None:
        session.rejected += 1
        self.rejected += 1
        self.last_reject = why
        if session.rejected <= 10 or session.rejected % 1000 == 0:
            log.warning("rejected message #%d from session %s: %s", session.rejected, session.id, why)
        self.authority.rejected()

    # -- loops ----------------------------------------------------------------------------

    async def _control_loop(self, stop: asyncio.Event) -> None:
        period = 1.0 / self.opt.safety.control_hz
        faults = getattr(self.robot, "faults", None)
        while not stop.is_set():
            sample = self.robot.pose()
            if sample is not None:
                self.authority.set_pose(*sample)
            for fault in (faults() if faults is not None else ()):
                self.authority.robot_fault(fault)  # what the robot said reaches the client as a STATUS reason
            self._tick(time.monotonic())
            await asyncio.sleep(period)

    def _tick(self, now: float) -> None:
        """One control tick; when a motion just ended, capture a frame at once (the workstation waits for it)."""
        moving = self.authority.state in MOVING
        self.authority.tick(now)
        if moving and self.authority.state not in MOVING and self._frame_now is not None:
            self._frame_now.set()

    async def _status_loop(self, stop: asyncio.Event) -> None:
        last = last_state = 0.0
        while not stop.is_set():
            session = self.session
            now = time.monotonic()
            if session is not None and (self.authority.changed or now - last >= 1.0 / self.opt.status_hz):
                last = now
                await self._send_status(session)
            sample = self.robot.pose()
            if session is not None and sample is not None and now - last_state >= 1.0 / self.opt.state_hz:
                last_state = now
                t_pose = time.time_ns() - int((now - sample[1]) * 1e9)
                state = P.State(t_pose, sample[0], int(getattr(self.robot, "fsm", 0) or 0),
                                float(getattr(self.robot, "body_height", 0.0) or 0.0), 255, self.authority.state)
                try:
                    await session.ws.send(P.encode(state, session.next_seq(), time.time_ns()))
                except Exception:
                    pass
            await asyncio.sleep(0.01)

    async def _send_status(self, session: _Session) -> None:
        self.authority.changed = False
        sample = self.robot.pose()
        t_pose = 0 if sample is None else time.time_ns() - int((time.monotonic() - sample[1]) * 1e9)
        msg = self.authority.status(time.monotonic(), t_pose, int(getattr(self.robot, "fsm", 0) or 0))
        try:
            await session.ws.send(P.encode(msg, session.next_seq(), time.time_ns()))
        except Exception:
            pass

    async def _camera_loop(self, stop: asyncio.Event) -> None:
        period = 1.0 / self.opt.frame_hz
        while not stop.is_set():
            t0 = time.monotonic()
            session = self.session
            if session is not None and not session.sending_frame:
                session.sending_frame = True
                try:
                    await self._send_frame(session)
                except Exception as exc:
                    log.info("frame not sent: %s", exc)
                finally:
                    session.sending_frame = False
            try:  # the next period, or at once when a motion ends
                await asyncio.wait_for(self._frame_now.wait(), max(0.0, period - (time.monotonic() - t0)))
            except asyncio.TimeoutError:
                pass
            self._frame_now.clear()

    async def _send_frame(self, session: _Session) -> None:
        shot = await asyncio.to_thread(self.robot.capture)
        if shot is None or shot.frame_no == session.last_frame_no:
            return  # a camera that keeps its newest frame: never send one twice
        session.last_frame_no = shot.frame_no
        pose, t_pose_ns = shot.pose, shot.t_pose_ns
        if pose is None:
            sample = self.robot.pose()
            if sample is None:
                return
            pose, t_pose_ns = sample[0], time.time_ns() - int((time.monotonic() - sample[1]) * 1e9)
        cam = shot.camera
        color, depth = await asyncio.to_thread(
            lambda: (encode_color(shot.rgb, session.color_enc), encode_depth(shot.depth_units, session.depth_enc)))
        self.authority.note_frame(shot.frame_no, shot.t_capture_mono)
        frame = P.Frame(shot.frame_no, shot.t_capture_ns, t_pose_ns, pose, cam.width, cam.height, cam.fx, cam.fy, cam.cx,
                        cam.cy, shot.depth_scale, cam.depth_max_m, session.color_enc, session.depth_enc, 1, color, depth)
        await session.ws.send(P.encode(frame, session.next_seq(), time.time_ns()))
        if session.want_truth and shot.truth is not None:
            t = shot.truth
            h, w = t["instance_ids"].shape
            truth = P.Truth(shot.frame_no, w, h, P.pack_array(t["instance_ids"].astype("<i4").tobytes()),
                            P.pack_array(t["room_ids"].astype("<i2").tobytes()), t["info"])
            await session.ws.send(P.encode(truth, session.next_seq(), time.time_ns()))


def server_ssl(cert: str | None, key: str | None) -> Any:
    """An SSL context for wss:// from a PEM certificate and key, or None for plain ws://."""
    if not cert:
        return None
    import ssl

    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.load_cert_chain(cert, key)
    return ctx


def token_from(value: str | None) -> str | None:
    """The token from an option, else ``AECNAV_ROBOT_TOKEN``."""
    return value or os.environ.get("AECNAV_ROBOT_TOKEN") or None


class BridgeThread:
    """A :class:`Bridge` on 127.0.0.1 (a free port) in a background event loop: tests, benchmarks, notebooks."""

    def __init__(self, robot: Any, token: str | None, ssl: Any = None, **options: Any):
        import threading

        self.robot, self.ssl = robot, ssl
        self.bridge = Bridge(robot, BridgeOptions(token=token, **options))
        self._port: list[int] = []
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._main, name="aecnav-bridge", daemon=True)

    def _main(self) -> None:
        async def run() -> None:
            self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
            await self.bridge.serve("127.0.0.1", 0, ssl=self.ssl, stop=self._stop, ready=self._port.append)

        asyncio.run(run())

    def start(self, timeout_s: float = 10.0) -> "BridgeThread":
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._port and time.monotonic() < deadline:
            time.sleep(0.01)
        if not self._port:
            raise RuntimeError("the bridge did not start")
        return self

    @property
    def url(self) -> str:
        return f"{'wss' if self.ssl else 'ws'}://127.0.0.1:{self._port[0]}"

    def close(self) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout=5)

