"""The five real perception backends register lightly and fail in one line without weights."""

from __future__ import annotations

import subprocess
import sys

import pytest

from aecnav_cli.errors import BackendUnavailable
from aecnav_cli.registry import get_registry

BACKENDS = [
    ("encoder", "c-radio-v4", "aecnav_plugins.encoders.radio"),
    ("encoder", "siglip2", "aecnav_plugins.encoders.siglip2"),
    ("encoder", "blip2", "aecnav_plugins.encoders.blip2"),
    ("detector", "sam3", "aecnav_plugins.detectors.sam3"),
    ("detector", "yolo-mobilesam", "aecnav_plugins.detectors.yolo_mobilesam"),
]


@pytest.mark.parametrize("kind, name, module", BACKENDS)
def test_backend_is_registered_with_a_strict_frozen_settings_model(kind, name, module):
    spec = get_registry().get(kind, name)
    assert spec.factory.startswith(module + ".")
    cfg = spec.settings.model_config
    assert cfg["extra"] == "forbid" and cfg["frozen"] is True
    assert all(f.description for f in spec.settings.model_fields.values())


def test_plugin_modules_import_no_heavy_library():
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for _, _, m in BACKENDS)
        + "import aecnav_plugins._perception_common\n"
        + "heavy = [m for m in ('torch', 'transformers', 'cv2', 'open3d', 'numba') if m in sys.modules]\n"
        + "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_selecting_c_radio_v4_without_weights_fails_in_one_line(monkeypatch, tmp_path):
    torch = pytest.importorskip("torch")
    from aecnav_cli.config import build_config

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path))
    cfg = build_config({"sim": {"type": "procedural"}, "encoder": {"type": "c-radio-v4"}, "detector": {"type": "sam3"}})
    with pytest.raises(BackendUnavailable) as err:
        get_registry().create("encoder", cfg.encoder)
    msg = str(err.value)
    assert "\n" not in msg and "C-RADIOv4" in msg and "c-radio_v4-so400m_half.pth.tar" in msg and "github.com/NVlabs/RADIO" in msg
