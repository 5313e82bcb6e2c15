"""Where the LLM request goes, and for how long: no proxy from the environment, none for plain http,
and a server that trickles its answer is given up on within the documented bound."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from aecnav_cli.commands.confusers_llm import ConfuserLLMError, check_proxy, generate_confusers

from .test_llm_secrets import KEY, Server, _completion, servers  # noqa: F401 -- servers is a fixture

ROOT = Path(__file__).resolve().parents[2]
PROXY_VARS = ("http_proxy", "HTTP_PROXY", "https_proxy", "HTTPS_PROXY", "all_proxy", "ALL_PROXY")


class Listener:
    """A loopback TCP listener that records every connection and the bytes it is sent (bounded)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.received: list[bytes] = []
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        deadline = time.monotonic() + 120  # bounded even if a test forgets to close it
        while not self._stop.is_set() and time.monotonic() < deadline:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            conn.settimeout(0.5)
            data = b""
            try:
                data = conn.recv(65536)
            except OSError:
                pass
            self.received.append(data)
            conn.close()

    def close(self) -> None:
        self._stop.set()
        self.thread.join(5)
        self.sock.close()


@pytest.fixture
def listener():
    lst = Listener()
    yield lst
    lst.close()


def test_the_listener_catches_what_a_proxy_honouring_client_sends(listener, monkeypatch):
    """The control: an ordinary urllib client with http_proxy set does send its request (and key) to it."""
    monkeypatch.setenv("http_proxy", f"http://127.0.0.1:{listener.port}")
    req = urllib.request.Request("http://127.0.0.1:9/v1/chat/completions", data=b"{}",
                                 headers={"Authorization": f"Bearer {KEY}"})
    with pytest.raises(Exception):
        urllib.request.urlopen(req, timeout=3)
    deadline = time.monotonic() + 5
    while not listener.received and time.monotonic() < deadline:
        time.sleep(0.02)
    assert listener.received and KEY.encode() in listener.received[0]


def test_confusers_generate_sends_nothing_to_an_http_proxy_from_the_environment(listener, servers, tmp_path):
    srv = servers(_completion)
    env = {**os.environ, "OPENAI_API_KEY": KEY, "PYTHONPATH": str(ROOT)}
    for var in PROXY_VARS:
        env[var] = f"http://127.0.0.1:{listener.port}"
    env.pop("no_proxy", None)
    env.pop("NO_PROXY", None)
    done = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "confusers", "generate", "--targets", "chair",
                           "--base-url", f"http://127.0.0.1:{srv.port}/v1", "--model", "m",
                           "--cache", str(tmp_path / "c.json")],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    time.sleep(0.3)
    assert listener.received == []  # not one connection reached the proxy
    assert srv.seen and srv.seen[0].get("Authorization") == f"Bearer {KEY}"  # the request went to --base-url itself
    assert "stool" in (tmp_path / "c.json").read_text()


def test_a_named_proxy_is_refused_for_plain_http_and_credentials(listener):
    with pytest.raises(ConfuserLLMError, match="plain http request, the API key included") as info:
        generate_confusers(["chair"], base_url="http://127.0.0.1:9/v1", model="m", api_key=KEY,
                           proxy=f"http://127.0.0.1:{listener.port}", timeout_s=5)
    assert "\n" not in str(info.value)
    with pytest.raises(ConfuserLLMError, match="credentials"):
        check_proxy("http://u:secret@127.0.0.1:3128", "https://api.example.invalid/v1")
    assert check_proxy(f"http://127.0.0.1:{listener.port}", "https://api.example.invalid/v1") == ("127.0.0.1", listener.port)
    assert check_proxy(None, "http://127.0.0.1:9/v1") is None
    time.sleep(0.2)
    assert listener.received == []


def test_a_named_proxy_for_https_gets_a_connect_tunnel_only(listener):
    """The key travels inside TLS through the tunnel: the proxy sees a CONNECT line and no Authorization."""
    with pytest.raises(ConfuserLLMError):
        generate_confusers(["chair"], base_url="https://api.example.invalid/v1", model="m", api_key=KEY,
                           proxy=f"http://127.0.0.1:{listener.port}", timeout_s=3)
    deadline = time.monotonic() + 5
    while not listener.received and time.monotonic() < deadline:
        time.sleep(0.02)
    assert listener.received and listener.received[0].startswith(b"CONNECT api.example.invalid:443")
    assert KEY.encode() not in b"".join(listener.received)


class Trickler:
    """A loopback server that answers a request one byte every ``every_s`` seconds, for at most ``for_s``."""

    def __init__(self, every_s: float, for_s: float) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.every_s, self.for_s = every_s, for_s
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        reply = b"HTTP/1.1 200 OK\r\nContent-Length: 100000\r\n\r\n" + b" " * 100000
        end = time.monotonic() + self.for_s
        while not self._stop.is_set() and time.monotonic() < end:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            conn.settimeout(1)
            try:
                conn.recv(65536)
                for b in reply:
                    if self._stop.is_set() or time.monotonic() > end:
                        break
                    conn.sendall(bytes([b]))
                    time.sleep(self.every_s)
            except OSError:
                pass
            finally:
                conn.close()

    def close(self) -> None:
        self._stop.set()
        self.thread.join(5)
        self.sock.close()


@pytest.mark.parametrize("every_s", [0.05, 0.5])  # the headers and the body trickle; each byte beats the read timeout
def test_a_trickling_server_is_given_up_on_within_the_total_bound(every_s):
    srv = Trickler(every_s, for_s=30)
    try:
        t0 = time.monotonic()
        with pytest.raises(ConfuserLLMError, match=r"within 2 s") as info:
            generate_confusers(["chair"], base_url=f"http://127.0.0.1:{srv.port}/v1", model="m", api_key=None, timeout_s=2)
        elapsed = time.monotonic() - t0
    finally:
        srv.close()
    assert elapsed < 2 + 1.5, f"held for {elapsed:.1f} s"
    assert "\n" not in str(info.value)


def test_the_timeout_itself_is_bounded():
    for bad in (0, -1, float("nan"), float("inf"), 1e308):
        with pytest.raises(ConfuserLLMError, match="--timeout"):
            generate_confusers(["chair"], base_url="http://127.0.0.1:9/v1", model="m", api_key=None, timeout_s=bad)
