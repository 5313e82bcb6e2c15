"""The preview files, the plugin registrations, and the settings' error messages."""

import subprocess
import sys

import cv2
import pytest
from pydantic import ValidationError

from aecnav_plugins.sims.procedural import ProceduralSettings
from aecnav_plugins.sims.procedural.preview import write_preview


def test_preview_writes_four_images_and_a_description(tmp_path):
    out = write_preview(ProceduralSettings(width=160, height=120), 3, tmp_path / "prev")
    for key in ("rgb", "depth", "instances", "plan"):
        img = cv2.imread(str(out[key]))
        assert img is not None and img.size > 0, key
    assert cv2.imread(str(out["rgb"])).shape[:2] == (120, 160)
    assert "episode" in out["description"] and "find '" in out["description"]
    assert sorted(p.name for p in (tmp_path / "prev").iterdir()) == ["depth.png", "instances.png", "plan.png", "rgb.png"]


def test_plugins_register_their_backends_without_heavy_imports():
    code = (
        "import sys\n"
        "import aecnav_plugins.sims.procedural as s, aecnav_plugins.encoders.oracle as e, aecnav_plugins.detectors.oracle as d\n"
        "seen = []\n"
        "for m in (s, e, d):\n"
        "    m.register_backends(lambda kind, name, **kw: seen.append((kind, name, kw['factory'])))\n"
        "print(sorted(seen))\n"
        "print([m for m in ('open3d', 'cv2', 'numba', 'torch', 'scipy') if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert "('sim', 'procedural'" in out[0] and "('encoder', 'oracle'" in out[0] and "('detector', 'oracle'" in out[0]
    assert out[1] == "[]"


def test_settings_reject_unknown_fields_and_inconsistent_values():
    with pytest.raises(ValidationError):
        ProceduralSettings(widht=3)
    with pytest.raises(ValidationError, match="min_rooms"):
        ProceduralSettings(min_rooms=8, max_rooms=4)
    with pytest.raises(ValidationError, match="not categories of the procedural world"):
        ProceduralSettings(goal_categories=("chair", "guitar"))
    s = ProceduralSettings()
    assert (s.width, s.height, s.hfov_deg, s.camera_height, s.agent_radius) == (640, 480, 79.0, 0.88, 0.18)
    for name, field in ProceduralSettings.model_fields.items():
        assert field.description, name
