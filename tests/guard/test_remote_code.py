"""Code that a config names runs only behind --trust-remote-code; hub revisions pin and are saved."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from aecnav_cli.config import build_config
from aecnav_cli.trust import FIELD, TRUST_ENV, RemoteCodeRefused, grant, require_trust

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _no_trust(monkeypatch):
    monkeypatch.delenv(TRUST_ENV, raising=False)  # grant() sets it; never leak it into other tests


def test_require_trust_refuses_in_one_line_naming_the_flag(monkeypatch):
    class S:
        trust_remote_code = False

    with pytest.raises(RemoteCodeRefused) as info:
        require_trust(S(), "encoder x", "torch.hub runs hubconf.py of a/b")
    msg = str(info.value)
    assert "--trust-remote-code" in msg and "a/b" in msg and "\n" not in msg
    S.trust_remote_code = True
    require_trust(S(), "encoder x", "anything")
    S.trust_remote_code = False
    monkeypatch.setenv(TRUST_ENV, "1")
    require_trust(S(), "encoder x", "anything")


def _radio(monkeypatch, **kw):
    torch = pytest.importorskip("torch")
    from aecnav_plugins.encoders.radio import RadioSettings
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    from tests.perception.radio_standin import RadioStandIn

    calls = []
    monkeypatch.setattr(torch.hub, "load", lambda *a, **k: calls.append((a, k)) or RadioStandIn())
    monkeypatch.delenv("HF_HUB_OFFLINE", raising=False)
    return calls, lambda: RadioEncoder(RadioSettings(device="cpu", resolution=64, **kw))


def test_radio_torch_hub_is_refused_without_trust_and_nothing_is_loaded(monkeypatch, tmp_path):
    calls, make = _radio(monkeypatch)
    with pytest.raises(RemoteCodeRefused, match="NVlabs/RADIO.*unpinned.*--trust-remote-code"):
        make()
    assert calls == []
    calls, make = _radio(monkeypatch, hub_repo=str(tmp_path))  # a local clone's hubconf is code too
    with pytest.raises(RemoteCodeRefused):
        make()
    assert calls == []


def test_radio_huggingface_remote_code_is_refused_without_trust(monkeypatch):
    calls, make = _radio(monkeypatch, source="huggingface")
    with pytest.raises(RemoteCodeRefused, match="trust_remote_code"):
        make()


def test_radio_with_trust_loads_the_pinned_revision(monkeypatch):
    calls, make = _radio(monkeypatch, revision="0123abcd", trust_remote_code=True)
    make()
    assert calls[0][0][0] == "NVlabs/RADIO:0123abcd"
    monkeypatch.setenv(TRUST_ENV, "1")  # the flag, in a worker process
    calls, make = _radio(monkeypatch)
    make()
    assert calls[0][0][0] == "NVlabs/RADIO"


def test_yolov7_checkout_is_refused_without_trust(monkeypatch, tmp_path):
    pytest.importorskip("torch")
    from aecnav_plugins.detectors.yolo_mobilesam import YoloMobileSamSettings
    from aecnav_plugins.detectors.yolo_mobilesam.detector import YoloMobileSamDetector

    before = list(sys.path)
    with pytest.raises(RemoteCodeRefused, match="sys.path"):
        YoloMobileSamDetector(YoloMobileSamSettings(yolov7_dir=str(tmp_path), device="cpu"))
    assert sys.path == before


def test_load_pretrained_passes_a_pinned_revision_only_when_set():
    from aecnav_plugins._perception_common import load_pretrained

    seen = []
    load_pretrained(lambda repo, **kw: seen.append(kw), "a/b", backend="x", weights="w", how="h", revision="v1.2")
    load_pretrained(lambda repo, **kw: seen.append(kw), "a/b", backend="x", weights="w", how="h")
    assert seen[0].get("revision") == "v1.2" and "revision" not in seen[1]


def test_grant_records_the_choice_and_revisions_are_saved_with_the_config():
    data = {"sim": {"type": "procedural"}, "encoder": {"type": "c-radio-v4", "revision": "0123abcd"},
            "detector": {"type": "yolo-mobilesam"}}
    cfg = build_config(data)
    assert cfg.to_data()["encoder"][FIELD] is False and cfg.to_data()["encoder"]["revision"] == "0123abcd"
    trusted = grant(cfg)
    saved = trusted.to_data()  # what config.yaml holds
    assert saved["encoder"][FIELD] is True and saved["detector"][FIELD] is True
    assert saved["encoder"]["revision"] == "0123abcd"
    oracle = build_config({"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}})
    assert grant(oracle).to_data() == oracle.to_data()  # sections without the field are unchanged


@pytest.mark.parametrize("command", ["run", "ablate", "check"])
def test_the_flag_exists_on_run_ablate_and_check(command):
    proc = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", command, "--help"], capture_output=True, text=True,
                          cwd=REPO, timeout=60, env={**__import__("os").environ, "COLUMNS": "200"})
    assert "--trust-remote-code" in proc.stdout


@pytest.mark.slow  # imports torch in a subprocess (~10 s on a loaded machine); the unit tests above cover the refusal
def test_check_without_the_flag_shows_the_refusal(tmp_path):
    pytest.importorskip("torch")
    env = {k: v for k, v in __import__("os").environ.items() if k not in (TRUST_ENV, "HF_HUB_OFFLINE")}
    proc = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "check", "encoder", "c-radio-v4"], capture_output=True,
                          text=True, cwd=REPO, timeout=120, env={**env, "COLUMNS": "400", "TORCH_HOME": str(tmp_path)})
    assert proc.returncode == 1
    assert "RemoteCodeRefused" in proc.stdout and "--trust-remote-code" in proc.stdout


def test_config_validate_points_out_a_config_that_trusts_itself(tmp_path):
    from typer.testing import CliRunner

    from aecnav_cli.commands.cli import app

    path = tmp_path / "c.yaml"
    path.write_text("sim: {type: procedural}\nencoder: {type: c-radio-v4, trust_remote_code: true}\ndetector: {type: oracle}\n")
    out = CliRunner().invoke(app, ["config", "validate", str(path)]).stdout
    assert "valid" in out and "encoder.trust_remote_code is true" in out
    path.write_text("sim: {type: procedural}\nencoder: {type: c-radio-v4}\ndetector: {type: oracle}\n")
    assert "trust_remote_code" not in CliRunner().invoke(app, ["config", "validate", str(path)]).stdout


def test_preflight_refuses_exactly_the_sections_that_would_run_code(monkeypatch):
    from aecnav_cli.trust import preflight, remote_code

    radio = build_config({"sim": {"type": "procedural"}, "encoder": {"type": "c-radio-v4"}, "detector": {"type": "oracle"}})
    assert "NVlabs/RADIO" in remote_code(radio.encoder.settings)
    with pytest.raises(RemoteCodeRefused, match="encoder c-radio-v4: torch.hub runs hubconf.py"):
        preflight(radio)
    preflight(grant(radio))  # the flag
    monkeypatch.delenv(TRUST_ENV)  # grant() set it for this process
    yolo = build_config({"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "yolo-mobilesam"}})
    preflight(yolo)  # no yolov7_dir: GroundingDINO and MobileSAM only, nothing to trust
    with pytest.raises(RemoteCodeRefused, match="detector yolo-mobilesam: yolov7_dir puts /x/yolov7 on sys.path"):
        preflight(build_config({"sim": {"type": "procedural"}, "encoder": {"type": "oracle"},
                                "detector": {"type": "yolo-mobilesam", "yolov7_dir": "/x/yolov7"}}))
    preflight(build_config({"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}}))
