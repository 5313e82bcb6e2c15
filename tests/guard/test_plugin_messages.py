"""Plugin messages that say what to do: shadowed built-in names, duplicates, typos, readiness, check."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path
from typing import Literal, Optional

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.checker import check_backend
from aecnav_cli.config import build_config
from aecnav_cli.errors import PluginError
from aecnav_cli.hookspecs import hookimpl
from aecnav_cli.kinds import Encoder, Features
from aecnav_cli.registry.types import type_name
from aecnav_cli.registry import Registry

from tests.foundation.foundation_fakes import FakeEncoderSettings, fake_registry, make_plugin
from tests.foundation.test_cli import fake_distribution

REPO = Path(__file__).resolve().parents[2]


class S(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    level: float = Field(0.5, description="a level")


def _plugin(name: str, calls) -> types.ModuleType:
    """A plugin whose hook makes ``calls``: a list of register(...) keyword dicts."""
    module = types.ModuleType(name)

    @hookimpl
    def register_backends(register):
        for kw in calls:
            register(**{"settings": S, "description": "d", **kw})

    module.register_backends = register_backends
    return module


def test_a_shadowing_plugin_leaves_the_built_in_selected_and_itself_selectable():
    reg = fake_registry()
    reg.add_module(make_plugin("tp_mod", ("encoder", "oracle", S)), name="tp", distribution="aecnav-tp")
    base = {"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}}
    cfg = build_config(base, reg)
    assert type(cfg.encoder.settings) is FakeEncoderSettings  # the default config still means the built-in
    cfg = build_config({**base, "encoder": {"type": "tp:oracle", "level": 0.2}}, reg)
    assert cfg.encoder.settings.level == 0.2 and cfg.encoder.type == "tp:oracle"
    assert build_config(cfg.to_data(), reg).encoder.type == "tp:oracle"  # saved and resumed as chosen
    with pytest.raises(PluginError, match="no plugin 'nope' registers encoder 'oracle'; choose one of: .*tp:oracle"):
        reg.get("encoder", "nope:oracle")


def test_one_package_with_two_entry_points_is_not_told_to_uninstall_itself():
    reg = Registry()
    for ep in ("first", "second"):
        reg.add_module(_plugin(f"m_{ep}", [{"kind": "encoder", "name": "twin", "factory": "m:F"}]), name=ep, distribution="pkg")
    with pytest.raises(PluginError) as info:
        reg.get("encoder", "twin", where="encoder.type")
    msg = str(info.value)
    assert "uninstall" not in msg and "registered twice by pkg" in msg and "first:twin" in msg and "second:twin" in msg


def test_one_hook_registering_a_name_twice_fails_that_plugin_with_a_clear_reason():
    reg = Registry()
    calls = [{"kind": "encoder", "name": "dup", "factory": "m:F"}] * 2
    info = reg.add_module(_plugin("m_dup", calls), name="dup", distribution="pkg")
    assert info.status == "failed" and "registered twice by this plugin's own hook" in info.error
    assert "uninstall" not in info.error


def test_a_typo_in_the_factory_path_is_not_reported_as_a_missing_extra(tmp_path, monkeypatch):
    (tmp_path / "goodpkg_x").mkdir()
    (tmp_path / "goodpkg_x" / "__init__.py").write_text("")
    (tmp_path / "goodpkg_x" / "needs.py").write_text("import not_installed_pkg_xyz\nclass F: pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    reg.add_module(_plugin("m_t", [
        {"kind": "encoder", "name": "typo", "factory": "goodpkg_x.encodr:F"},
        {"kind": "encoder", "name": "dep", "factory": "goodpkg_x.needs:F", "extra": "fast", "requires": ("not_installed_pkg_xyz",)},
    ]), name="t", distribution="goodpkg")
    with pytest.raises(PluginError) as info:
        reg.get("encoder", "typo").resolve()
    assert "does not exist" in str(info.value) and "missing" not in str(info.value)
    assert "report it" in str(info.value)
    with pytest.raises(PluginError, match=r"needs the package 'not_installed_pkg_xyz', which is missing: pip install 'goodpkg\[fast\]'"):
        reg.get("encoder", "dep").resolve()


def test_ready_is_checked_without_importing(tmp_path, monkeypatch):
    marker = tmp_path / "imported"
    (tmp_path / "sideeffect_mod_xyz.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry()
    reg.add_module(_plugin("m_r", [
        {"kind": "encoder", "name": "ok", "factory": "json:loads", "requires": ("sideeffect_mod_xyz",)},
        {"kind": "encoder", "name": "absent", "factory": "json:loads", "requires": ("numpy", "absent_mod_xyz"), "extra": "gpu"},
        {"kind": "encoder", "name": "typo", "factory": "jsonn.decoder:x"},
    ]), name="r", distribution="rdist")
    assert reg.get("encoder", "ok").missing() == "" and not marker.exists()
    assert reg.get("encoder", "absent").missing() == "missing absent_mod_xyz: pip install 'rdist[gpu]'"
    assert "factory module 'jsonn.decoder' not found" in reg.get("encoder", "typo").missing()


def test_check_shows_why_a_plugin_failed():
    reg = fake_registry()
    broken = types.ModuleType("broken_mod")

    @hookimpl
    def register_backends(register):
        raise RuntimeError("weights table is corrupt")

    broken.register_backends = register_backends
    reg.add_module(broken, name="broken", distribution="aecnav-broken")
    report = check_backend("encoder", "brokenenc", registry=reg)
    assert any("plugin 'broken' (aecnav-broken) failed to load: RuntimeError: weights table is corrupt" in f
               for f in report.failed), report.failed


class _FailsLater(Encoder):
    """A stand-in encoder that returns NaN scores from its third frame on."""

    def __init__(self, settings):
        self.calls = 0

    def reset(self, goal, confusers, seed):
        pass

    def encode(self, obs):
        self.calls += 1
        return Features(scene_score=float("nan") if self.calls >= 3 else 0.1, patch_scores=np.zeros((4, 4), np.float32))

    def close(self):
        pass


def test_check_runs_several_frames_and_catches_a_later_failure():
    module = sys.modules[__name__]
    reg = Registry()
    reg.add_module(_plugin("m_l", [{"kind": "encoder", "name": "later", "factory": f"{module.__name__}:_FailsLater"}]),
                   name="l", distribution="ldist")
    report = check_backend("encoder", "later", registry=reg)
    assert any("frame 3 of" in f and "scene_score must be a finite float" in f for f in report.failed), report.failed


def test_options_show_literal_optional_and_bounds():
    class T(BaseModel):
        mode: Literal["a", "b"] = Field("a", description="m")
        path: Optional[str] = Field(None, description="p")
        names: tuple[str, ...] = Field((), description="n")
        p: float = Field(0.5, ge=0.0, le=1.0, description="p")

    fields = T.model_fields
    assert type_name(fields["mode"].annotation, fields["mode"].metadata) == "'a' | 'b'"
    assert type_name(fields["path"].annotation, fields["path"].metadata) == "str | null"
    assert type_name(fields["names"].annotation, fields["names"].metadata) == "list of str"
    assert type_name(fields["p"].annotation, fields["p"].metadata) == "float, >= 0, <= 1"


def test_the_default_config_survives_a_third_party_oracle_and_plugins_says_how_to_choose(tmp_path):
    plugin = """
        from pydantic import BaseModel, ConfigDict
        from aecnav_cli.hookspecs import hookimpl
        class S(BaseModel):
            model_config = ConfigDict(extra="forbid")
        @hookimpl
        def register_backends(register):
            register("encoder", "oracle", settings=S, factory="x:Y", description="mine")
        """
    root = fake_distribution(tmp_path, "aecnav-mine", {"mine": "plug_mine"}, {"plug_mine": plugin})
    env = {**os.environ, "PYTHONPATH": str(root)}
    run = lambda *a: subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", *a], capture_output=True, text=True,
                                    env=env, cwd=REPO, timeout=120)
    assert run("config", "validate", "configs/default.yaml").returncode == 0
    rows = json.loads(run("plugins", "--json").stdout)
    mine = [r for r in rows if r["distribution"] == "aecnav-mine"]
    assert mine and mine[0]["status"] == "shadowed" and "type: mine:oracle" in mine[0]["description"]
    builtin = [r for r in rows if r["name"] == "oracle" and r["kind"] == "encoder"]
    assert builtin[0]["distribution"] == "aecnav" and builtin[0]["ready"] == "yes"


def test_plugins_lists_one_packages_duplicate_as_its_own_bug(monkeypatch):
    from typer.testing import CliRunner

    import aecnav_cli.registry as plugins_mod
    from aecnav_cli.commands.cli import app

    reg = Registry()
    for ep in ("first", "second"):
        reg.add_module(_plugin(f"m2_{ep}", [{"kind": "encoder", "name": "twin", "factory": "json:loads"}]), name=ep, distribution="pkg")
    monkeypatch.setattr(plugins_mod, "_REGISTRY", reg)
    rows = json.loads(CliRunner().invoke(app, ["plugins", "--json"]).stdout)
    (twin,) = [r for r in rows if r["name"] == "twin"]
    assert twin["status"] == "conflict" and "pkg twice" in twin["description"] and "both" not in twin["description"]
    assert "first:twin" in twin["description"]
