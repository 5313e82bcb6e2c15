"""The LLM confuser generator against a local OpenAI-compatible server (http.server in a thread)."""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from aecnav_cli.commands.confusers_llm import ConfuserLLMError, generate_confusers, merge_generated
from aecnav_cli.nav.confusers import load_confusers


class FakeLLM:
    """Serves /v1/chat/completions with a scripted reply; records the requests."""

    def __init__(self):
        self.reply: object = "{}"
        self.status = 200
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):  # noqa: N802 (http.server's naming)
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                fake.requests.append(body)
                fake.headers.append(dict(self.headers))
                if self.path != "/v1/chat/completions":
                    self.send_error(404)
                    return
                content = fake.reply(body) if callable(fake.reply) else fake.reply
                payload = json.dumps({"choices": [{"message": {"role": "assistant", "content": content}}]}).encode()
                self.send_response(fake.status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(payload)))
                self.end_headers()
                self.wfile.write(payload)

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture
def llm():
    server = FakeLLM()
    yield server
    server.close()


def ask(llm, targets, **kw):
    return generate_confusers(targets, base_url=llm.url, model="test-model", api_key=kw.pop("api_key", None), timeout_s=5, **kw)


def test_valid_answer_is_normalised_and_drops_the_target_itself(llm):
    llm.reply = '```json\n{"chair": ["Bench", "stool", "chairs"], "coffee machine": ["Microwave Oven", "kettle"]}\n```'
    out = ask(llm, ["chair", "coffee machine"], api_key="sk-test")
    assert out == {"chair": ["bench", "stool"], "coffee machine": ["microwave_oven", "kettle"]}
    req = llm.requests[0]
    assert req["model"] == "test-model" and req["messages"][0]["role"] == "system"
    assert "coffee machine" in req["messages"][1]["content"]
    assert llm.headers[0]["Authorization"] == "Bearer sk-test"


@pytest.mark.parametrize(
    "reply, match",
    [
        ("Sure! Chairs look like benches.", "not a JSON object"),
        ('{"sofa": ["bed"]}', "no entry for target 'chair'"),
        ('{"chair": "bench, stool"}', "not a list of names"),
        ('{"chair": ["bench", "stool", "sofa", "table"]}', "at most 3"),
        ('{"chair": ["bench", 3]}', "not a list of names"),
    ],
)
def test_invalid_answers_are_rejected_with_a_clear_message(llm, reply, match):
    llm.reply = reply
    with pytest.raises(ConfuserLLMError, match=match):
        ask(llm, ["chair"])


def test_http_errors_and_unreachable_servers_are_one_line_errors(llm):
    llm.status = 401
    with pytest.raises(ConfuserLLMError, match="HTTP 401"):
        ask(llm, ["chair"])
    with pytest.raises(ConfuserLLMError, match="cannot reach"):
        generate_confusers(["chair"], base_url="http://127.0.0.1:9/v1", model="m", api_key=None, timeout_s=2)


def test_many_targets_are_sent_in_batches(llm):
    targets = [f"thing {i}" for i in range(25)]
    llm.reply = lambda body: json.dumps({t: ["box"] for t in json.loads(body["messages"][1]["content"].split("\n")[0][9:])})
    out = ask(llm, targets)
    assert len(llm.requests) == 2 and set(out) == set(targets)


def test_merge_writes_llm_entries_into_the_cache_without_overwriting(tmp_path):
    path = tmp_path / "confusers.json"
    path.write_text(json.dumps({"format": 1, "targets": {"chair": {"confusers": ["bench"], "source": "hand"}}}))
    table, changed = merge_generated({"chair": ["sofa"], "coffee machine": ["kettle", "toaster"]}, model="deepseek-v4-flash", path=path)
    assert changed == ["coffee_machine"]
    again = load_confusers(path)
    assert again.lookup("Coffee Machines") == ["kettle", "toaster"]
    assert again.entry("coffee machine").source == "llm:deepseek-v4-flash"
    assert again.lookup("chair") == ["bench"]
    assert not list(tmp_path.glob(".*.tmp"))


def test_no_targets_is_a_value_error(llm):
    with pytest.raises(ValueError, match="no target names"):
        ask(llm, [" ", ""])
