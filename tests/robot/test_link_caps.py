"""The link before login, and the bridge's options: what a stranger may make the bridge hold, the
handshake decisions (docs/robot-link.md), and one-line refusals of options that would start a
bridge serving nothing."""

from __future__ import annotations

import base64
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from aecnav_cli.errors import AecnavError
from aecnav_plugins.robots.go2 import bridge as B
from aecnav_plugins.robots.go2 import protocol as P

from .conftest import TOKEN
from .raw_link import RawSession

ROOT = Path(__file__).resolve().parents[2]
AECNAV = [sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()"]
MIB = 1024 * 1024
CLI_TOKEN = "caps-test-token"
"""The bridge command refuses tokens under 12 characters."""


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS")


def _close_code(s: socket.socket, data: bytes) -> int | None:
    """Read the server's frames (unmasked) until its close frame; its status code, or None."""
    def need(n: int) -> bool:
        nonlocal data
        while len(data) < n:
            chunk = s.recv(65536)
            if not chunk:
                return False
            data += chunk
        return True

    for _ in range(16):
        if not need(2):
            return None
        op, n = data[0] & 0x0F, data[1] & 0x7F
        hdr = 2 + (2 if n == 126 else 8 if n == 127 else 0)
        if not need(hdr):
            return None
        n = struct.unpack("!H", data[2:4])[0] if n == 126 else struct.unpack("!Q", data[2:10])[0] if n == 127 else n
        if not need(hdr + n):
            return None
        payload, data = data[hdr:hdr + n], data[hdr + n:]
        if op == 0x8:
            return struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else None
    return None


def _stranger(port: int, size: int, out: list, timeout_s: float = 20.0) -> None:
    """Open a WebSocket (by hand, so 60 of them cost this process nothing), then send one binary
    message of ``size`` bytes before any HELLO; records how far it got and the close code."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)
    try:
        key = base64.b64encode(os.urandom(16)).decode()
        s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                   f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {P.SUBPROTOCOL}\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = s.recv(4096)
            if not chunk:
                out.append(("no-upgrade", 0, None))
                return
            head += chunk
        # a masked binary frame with a zero mask key: the payload goes out unchanged
        s.sendall(struct.pack("!BBQ", 0x82, 0x80 | 127, size) + b"\0\0\0\0")
        sent, block = 0, b"\xab" * (256 * 1024)
        try:
            while sent < size:
                s.sendall(block[: min(len(block), size - sent)])
                sent += min(len(block), size - sent)
        except OSError:
            pass
        code = None
        try:
            s.settimeout(5.0)
            code = _close_code(s, head.split(b"\r\n\r\n", 1)[1])
        except OSError:
            pass
        out.append(("sent", sent, code))
    finally:
        s.close()


def test_sixty_unauthenticated_8_mib_senders_leave_the_bridge_memory_where_it_was():
    proc = subprocess.Popen(AECNAV + ["robot", "bridge", "--emulate", "--set", "num_scenes=1", "--set", "episodes_per_scene=2",
                                      "--set", "width=64", "--set", "height=48", "--port", "0", "--token", CLI_TOKEN],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        m = re.search(r"ws://127\.0\.0\.1:(\d+)", proc.stdout.readline())
        assert m, "bridge did not start"
        port = int(m.group(1))
        s = RawSession(f"ws://127.0.0.1:{port}", CLI_TOKEN)  # warm: one real session first, then measure
        assert s.alive()
        s.close()
        time.sleep(0.5)
        before = _rss_mb(proc.pid)
        out: list = []
        threads = [threading.Thread(target=_stranger, args=(port, 8 * MIB, out)) for _ in range(60)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=60)
        peak_after = _rss_mb(proc.pid)
        s = RawSession(f"ws://127.0.0.1:{port}", CLI_TOKEN)  # and it still serves
        assert s.alive()
        s.close()
    finally:
        proc.kill()
        proc.wait(timeout=10)
    print(f"bridge RSS {before:.1f} MB -> {peak_after:.1f} MB; close codes {sorted(str(c) for _, _, c in out)}")
    assert len(out) == 60
    assert {code for _, _, code in out} <= {1009, 1013, None}  # too big (HELLO cap) or too many pending
    assert peak_after - before < 100, f"RSS {before:.0f} MB -> {peak_after:.0f} MB"


@pytest.fixture
def small_bridge(emulated_robot):
    from .conftest import BridgeThread

    b = BridgeThread(emulated_robot).start()
    yield b
    b.close()


def test_a_hello_over_64_kib_is_closed_with_1009_and_pending_connections_are_capped(small_bridge):
    port = int(small_bridge.url.rsplit(":", 1)[1])
    out: list = []
    _stranger(port, 100 * 1024, out)
    assert out[0][2] == 1009 and small_bridge.bridge.session is None
    from websockets.sync.client import connect

    held = [connect(small_bridge.url, subprotocols=[P.SUBPROTOCOL], proxy=None, open_timeout=5).__enter__()
            for _ in range(B.MAX_PENDING)]  # each got its CHALLENGE and sits in the handshake
    try:
        extra = connect(small_bridge.url, subprotocols=[P.SUBPROTOCOL], proxy=None, open_timeout=5).__enter__()
        with pytest.raises(Exception):
            extra.recv(timeout=2)
        assert extra.close_code == B.TRY_AGAIN_LATER
    finally:
        for ws in held:
            ws.close()
    time.sleep(B.AUTH_TIMEOUT_S + 0.5)
    assert small_bridge.bridge.pending == 0  # released when they left
    s = RawSession(small_bridge.url, TOKEN)
    assert s.alive()
    s.close()


def test_version_1_dot_and_no_subprotocol_are_refused(small_bridge):
    from websockets.sync.client import connect

    from websockets.exceptions import ConnectionClosedError

    for version in ("1.", "1.x", "1", "2.0"):
        with pytest.raises(ConnectionClosedError, match="unsupported protocol"):
            RawSession(small_bridge.url, TOKEN, hello={"version": version})
    assert RawSession(small_bridge.url, TOKEN, hello={"version": "1.7"}).alive()  # a later minor is welcome
    ws = connect(small_bridge.url, proxy=None, open_timeout=5).__enter__()  # offers no subprotocol
    with pytest.raises(Exception):
        ws.recv(timeout=2)
    assert ws.close_code == B.POLICY_VIOLATION and "subprotocol" in (ws.close_reason or "")


@pytest.mark.parametrize("args,flag", [
    (["--frame-hz", "0"], "--frame-hz"), (["--frame-hz", "-1"], "--frame-hz"), (["--max-message-mb", "0"], "--max-message-mb"),
    (["--frame-hz", "nan"], "--frame-hz"), (["--max-message-mb", "inf"], "--max-message-mb"),
    (["--time-scale", "nan"], "--time-scale"), (["--camera-height", "inf"], "--camera-height"),
    (["--camera-pitch", "nan"], "--camera-pitch"), (["--camera-forward", "-inf"], "--camera-forward"),
    (["--port", "70000"], "--port"), (["--port", "-1"], "--port"), (["--dds-domain", "300"], "--dds-domain"),
    (["--token", "abc"], "12"), (["--camera-file", "nowhere.db3"], "--camera-file")])
def test_every_invalid_bridge_option_is_a_one_line_refusal(args, flag):
    from aecnav_cli.commands.cli import app

    env = {"AECNAV_ROBOT_TOKEN": "long-enough-token"}
    emulate = [] if "--camera-file" in args else ["--emulate"]
    result = CliRunner().invoke(app, ["robot", "bridge", *emulate, *args], env=env)
    assert isinstance(result.exception, AecnavError), result.output
    message = str(result.exception)
    assert "\n" not in message and flag in message


def test_a_refusal_prints_one_line_before_anything_starts():
    run = subprocess.run(AECNAV + ["robot", "bridge", "--emulate", "--frame-hz", "nan", "--token", CLI_TOKEN],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    lines = [l for l in run.stderr.splitlines() if l.strip()]
    assert run.returncode == 2 and len(lines) == 1 and "--frame-hz nan" in lines[0] and "ready" not in run.stdout
