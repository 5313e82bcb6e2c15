"""Fake plugins built in memory (shared by the foundation tests), so the foundation tests do not depend on the built-in backends."""

from __future__ import annotations

import types

from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.hookspecs import hookimpl
from aecnav_cli.registry import Registry


class FakeSimSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    rooms: int = Field(4, description="number of rooms")
    seed: int = Field(0, description="house seed")


class FakeEncoderSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    noise: float = Field(0.1, description="score noise")


class OtherEncoderSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    device: str = Field("cpu", description="torch device")


def make_plugin(name: str, *registrations) -> types.ModuleType:
    """A plugin module whose hook makes the given register(...) calls."""
    module = types.ModuleType(name)

    @hookimpl
    def register_backends(register):
        for kind, backend, settings in registrations:
            register(kind, backend, settings=settings, factory=f"{name}:Factory", description=f"{backend} from {name}")

    module.register_backends = register_backends
    return module


def fake_registry() -> Registry:
    reg = Registry()
    reg.add_module(
        make_plugin(
            "fake_builtin",
            ("sim", "procedural", FakeSimSettings),
            ("encoder", "oracle", FakeEncoderSettings),
            ("encoder", "siglip2", OtherEncoderSettings),
            ("detector", "oracle", FakeEncoderSettings),
        ),
        name="fake-builtin",
        distribution="aecnav",
    )
    return reg
