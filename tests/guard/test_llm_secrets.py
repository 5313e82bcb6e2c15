"""The LLM key goes to the named origin only, never over plain http off loopback, never into a message."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from aecnav_cli.commands.confusers_llm import ConfuserLLMError, check_endpoint, generate_confusers, scrub

KEY = "sk-test-0123456789abcdef"
ANSWER = json.dumps({"chair": ["stool", "bench"]})


class Server:
    """A loopback HTTP server that answers every POST with ``respond(handler)``; records each request's headers."""

    def __init__(self, respond):
        self.seen: list[dict] = []
        owner = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):  # noqa: N802 (http.server's naming)
                self.rfile.read(int(self.headers.get("Content-Length", 0)))
                owner.seen.append(dict(self.headers))
                respond(self)

            do_GET = do_POST  # a redirect that turned the POST into a GET must be caught too

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def _reply(handler, status: int, body: bytes, headers: dict | None = None):
    handler.send_response(status)
    for k, v in (headers or {}).items():
        handler.send_header(k, v)
    handler.send_header("Content-Length", str(len(body)))
    handler.end_headers()
    handler.wfile.write(body)


def _completion(handler):
    _reply(handler, 200, json.dumps({"choices": [{"message": {"content": ANSWER}}]}).encode(),
           {"Content-Type": "application/json"})


@pytest.fixture
def servers():
    made: list[Server] = []
    yield lambda respond: made.append(Server(respond)) or made[-1]
    for s in made:
        s.close()


@pytest.mark.parametrize("code", [301, 302, 303, 307, 308])
@pytest.mark.parametrize("target_host", ["127.0.0.1", "localhost"])
def test_a_redirected_request_carries_no_credentials_elsewhere(servers, code, target_host):
    other = servers(_completion)  # another origin (another port), which would answer happily
    first = servers(lambda h: _reply(h, code, b"", {"Location": f"http://{target_host}:{other.port}/v1/chat/completions"}))
    with pytest.raises(ConfuserLLMError) as info:
        generate_confusers(["chair"], base_url=f"http://127.0.0.1:{first.port}/v1", model="m", api_key=KEY, timeout_s=5)
    assert first.seen and first.seen[0].get("Authorization") == f"Bearer {KEY}"
    assert not any("Authorization" in h for h in other.seen)  # the key never reached the other origin
    assert other.seen == []  # and neither did the request: its reply cannot be accepted
    msg = str(info.value)
    assert "redirected" in msg and KEY not in msg and "\n" not in msg


def test_the_key_is_scrubbed_from_an_error_body_that_echoes_it(servers):
    echo = servers(lambda h: _reply(h, 401, f"invalid key {KEY} for you; also {KEY[:-1]}!".encode()))
    with pytest.raises(ConfuserLLMError) as info:
        generate_confusers(["chair"], base_url=f"http://127.0.0.1:{echo.port}/v1", model="m", api_key=KEY, timeout_s=5)
    msg = str(info.value)
    assert "HTTP 401" in msg and KEY not in msg and "***" in msg


def test_the_key_is_scrubbed_from_an_answer_that_echoes_it(servers):
    def answer(h):
        _reply(h, 200, json.dumps({"choices": [{"message": {"content": f"your key is {KEY}"}}]}).encode())

    srv = servers(answer)
    with pytest.raises(ConfuserLLMError) as info:
        generate_confusers(["chair"], base_url=f"http://127.0.0.1:{srv.port}/v1", model="m", api_key=KEY, timeout_s=5)
    assert KEY not in str(info.value)


def test_plain_http_with_a_key_is_refused_off_loopback_before_any_connection():
    with pytest.raises(ConfuserLLMError, match="plain http"):
        generate_confusers(["chair"], base_url="http://api.example.invalid/v1", model="m", api_key=KEY, timeout_s=1)
    check_endpoint("https://api.example.invalid/v1", KEY)  # https: fine
    check_endpoint("http://[::1]:8000/v1", KEY)  # loopback: fine
    check_endpoint("http://localhost:11434/v1", KEY)
    check_endpoint("http://192.0.2.7:11434/v1", None)  # no key to leak: a LAN server without auth is allowed


def test_credentials_in_the_url_are_refused_and_masked():
    with pytest.raises(ConfuserLLMError) as info:
        generate_confusers(["chair"], base_url="https://alice:hunter22@api.example.invalid/v1", model="m", api_key=None)
    msg = str(info.value)
    assert "hunter22" not in msg and "credentials" in msg


def test_a_normal_loopback_exchange_still_works(servers):
    srv = servers(_completion)
    out = generate_confusers(["chair"], base_url=f"http://127.0.0.1:{srv.port}/v1", model="m", api_key=KEY, timeout_s=5)
    assert out == {"chair": ["stool", "bench"]}


def test_scrub_masks_encoded_forms_and_userinfo():
    text = f"https://u:p@h/x?key={KEY} and {KEY.replace('-', '%2D')}"
    out = scrub(text, [KEY, "sk-a/b+c"])
    assert KEY not in out and "u:p@" not in out
    assert scrub("token sk-a%2Fb%2Bc", ["sk-a/b+c"]) == "token ***"
