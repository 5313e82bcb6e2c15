"""`aecnav plugins` stays readable in an 80-column terminal: no wrapped cells, no line past the width."""

from __future__ import annotations

import os
import subprocess
import sys

from aecnav_cli.commands.plugin_listing import option_lines, plugin_lines


def test_listing_keeps_every_line_within_the_width_and_every_name_whole():
    rows = [{"kind": "encoder", "name": "c-radio-v4", "distribution": "aecnav", "version": "0.1.0", "status": "ok",
             "ready": "missing timm, torchvision, einops: pip install 'aecnav[radio]'", "description": "word " * 40},
            {"kind": "sim", "name": "procedural", "distribution": "aecnav", "version": "0.1.0", "status": "ok",
             "ready": "yes", "description": "seeded houses"}]
    lines = plugin_lines(rows, 80)
    assert all(len(line) <= 80 for line in lines)
    assert any(line.startswith("encoder") and "c-radio-v4" in line and "not ready" in line for line in lines)
    assert any("pip install 'aecnav[radio]'" in line for line in lines)
    opts = option_lines({"kind": "sim", "name": "procedural", "options": {
        "width": {"type": "int", "default": 640, "description": "image width in pixels " * 8}}}, 80)
    assert all(len(line) <= 80 for line in opts) and "  width (int) = 640" in opts


def test_aecnav_plugins_in_80_columns_prints_a_listing_not_a_wrapped_table():
    env = {**os.environ, "COLUMNS": "80"}
    proc = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "plugins"], capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert all(len(line) <= 80 for line in lines), [line for line in lines if len(line) > 80]
    assert any(line.split()[:2] == ["sim", "procedural"] for line in lines if line.strip())
    assert "┃" not in proc.stdout  # not the table
