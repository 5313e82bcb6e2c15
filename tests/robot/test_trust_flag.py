"""Done-when: `aecnav robot go2 --trust-remote-code --target chair` against the emulator gets past the
trust check; without the flag it refuses before it connects (configs/robots/go2.yaml uses C-RADIOv4,
whose code comes from torch.hub).

With the flag the run connects and then stops at the first thing this machine lacks, the RADIO code
and weights (HF_HUB_OFFLINE and an empty torch.hub cache make that quick and offline).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from .conftest import TOKEN

ROOT = Path(__file__).resolve().parents[2]
AECNAV = [sys.executable, "-c", "from aecnav_cli.commands.cli import main; main()"]


def _go2(url: str, out: Path, torch_home: Path, *extra: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "AECNAV_TRUST_REMOTE_CODE"}
    env.update(COLUMNS="200", HF_HUB_OFFLINE="1", TORCH_HOME=str(torch_home))
    return subprocess.run(AECNAV + ["robot", "go2", "--config", "configs/robots/go2.yaml", "--target", "chair", "--url", url,
                                    "--token", TOKEN, "--no-panel", "--out", str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True, env=env, timeout=240)


def test_go2_refuses_before_it_connects_and_the_flag_gets_past_the_trust_check(bridge, tmp_path):
    before = bridge.bridge.sessions
    refused = _go2(bridge.url, tmp_path / "refused", tmp_path / "hub")
    lines = [line for line in refused.stderr.splitlines() if line.strip()]
    assert refused.returncode == 2 and len(lines) == 1, refused.stdout + refused.stderr
    assert "encoder c-radio-v4" in lines[0] and "--trust-remote-code" in lines[0]
    assert "connected" not in refused.stdout and bridge.bridge.sessions == before  # no link was opened
    assert not (tmp_path / "refused").exists()

    trusted = _go2(bridge.url, tmp_path / "trusted", tmp_path / "hub", "--trust-remote-code")
    text = trusted.stdout + trusted.stderr
    assert "RemoteCodeRefused" not in text and "--trust-remote-code" not in text, text
    assert "connected to emulated go2" in trusted.stdout and bridge.bridge.sessions > before, text
    assert "c-radio_v4-so400m" in text  # stopped at the missing RADIO code and weights, past the check
    assert "trust_remote_code: true" in (tmp_path / "trusted" / "config.yaml").read_text()  # the choice is recorded
