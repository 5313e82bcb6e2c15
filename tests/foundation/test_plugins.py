"""The registry: lazy factories, isolation of broken plugins, duplicates, settings rules."""

from __future__ import annotations

import types

import pytest
from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.errors import PluginError
from aecnav_cli.hookspecs import hookimpl
from aecnav_cli.registry import Registry

from .foundation_fakes import FakeEncoderSettings, make_plugin


def test_duplicate_backend_names_both_distributions(registry):
    # A third party taking a built-in's name does not break the default config: the built-in keeps it.
    registry.add_module(make_plugin("third_party", ("encoder", "oracle", FakeEncoderSettings)), name="tp", distribution="aecnav-tp")
    assert ("encoder", "oracle") not in registry.conflicts()
    assert registry.get("encoder", "oracle").distribution == "aecnav"
    assert registry.get("encoder", "tp:oracle").distribution == "aecnav-tp"
    assert [s.qualified for s in registry.shadowed()] == ["tp:oracle"]
    # Two third parties with one name: ambiguous, and the message says how to choose.
    for plugin, dist in (("one", "aecnav-one"), ("two", "aecnav-two")):
        registry.add_module(make_plugin(plugin, ("encoder", "twin", FakeEncoderSettings)), name=plugin, distribution=dist)
    with pytest.raises(PluginError) as exc:
        registry.get("encoder", "twin")
    assert "'aecnav-one' (plugin one)" in str(exc.value) and "'aecnav-two' (plugin two)" in str(exc.value)
    assert "one:twin" in str(exc.value) and "two:twin" in str(exc.value)
    assert "twin" not in registry.names("encoder")


def test_plugin_whose_hook_raises_is_failed_and_others_work(registry):
    module = types.ModuleType("bad")

    @hookimpl
    def register_backends(register):
        raise RuntimeError("boom")

    module.register_backends = register_backends
    info = registry.add_module(module, name="bad")
    assert info.status == "failed" and "boom" in info.error
    assert registry.get("sim", "procedural").name == "procedural"


def test_settings_without_descriptions_or_extra_forbid_are_refused():
    class Loose(BaseModel):
        x: int = 1

    class Undocumented(BaseModel):
        model_config = ConfigDict(extra="forbid")
        x: int = 1
        y: int = Field(2, description="documented")

    reg = Registry()
    info = reg.add_module(make_plugin("loose", ("encoder", "loose", Loose)), name="loose")
    assert info.status == "failed" and "extra='forbid'" in info.error
    info = reg.add_module(make_plugin("undoc", ("encoder", "undoc", Undocumented)), name="undoc")
    assert info.status == "failed" and "without a description: x" in info.error


def test_unknown_kind_is_refused():
    reg = Registry()
    info = reg.add_module(make_plugin("k", ("planner", "x", FakeEncoderSettings)), name="k")
    assert info.status == "failed" and "unknown backend kind 'planner'" in info.error


def test_factory_is_resolved_only_on_use():
    reg = Registry()
    reg.add_module(make_plugin("lazy_mod", ("encoder", "lazy", FakeEncoderSettings)), name="lazy")
    spec = reg.get("encoder", "lazy")
    assert spec.factory == "lazy_mod:Factory"
    with pytest.raises(PluginError, match="names module 'lazy_mod', which does not exist"):
        spec.resolve()  # the module does not exist: only now is that noticed (a typo, not a missing extra)


def test_unknown_name_lists_known_when_nothing_is_close(registry):
    with pytest.raises(PluginError, match=r"unknown detector type 'zzz' \(known: oracle\)"):
        registry.get("detector", "zzz")
