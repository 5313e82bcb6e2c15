"""RunConfig: one YAML file, validated into a frozen, typed config.

The backend sections (``sim`` or ``robot``, ``encoder``, ``detector``) name a backend with ``type:``;
the rest of the section is validated by that backend's registered settings model. ``nav`` holds the
method's parameters under the paper's names, ``run`` how episodes are run. Every error is one line
that names the dotted path and, for a misspelling, the closest valid name.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterable, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from aecnav_cli.config.bounds import NAMED, out_of_range
from aecnav_cli.errors import ConfigError
from aecnav_cli.nav.params import NavConfig
from aecnav_cli.registry import Registry, get_registry, suggest
from aecnav_cli.files.safeyaml import load_yaml_text, one_line, read_yaml_file, short_repr

BACKEND_SECTIONS = {"sim": "sim", "robot": "robot", "encoder": "encoder", "detector": "detector"}
SECTIONS = ("sim", "robot", "encoder", "detector", "nav", "run")


class RunSection(BaseModel):
    """How the episodes are run and where results go."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    episodes: int | None = Field(None, ge=1, description="run the first N episodes of the world's set; null = all")
    spread_houses: bool = Field(False, description="take the episodes round-robin over the houses (scene ids), in the "
                                "set's order, so a small run covers as many houses as it has episodes; false = the "
                                "set's order (its first episodes may all be in one house)")
    workers: int = Field(default_factory=lambda: min(os.cpu_count() or 1, int(NAMED["workers"][0])), ge=1,
                         description="parallel worker processes (default: the number of cores)")
    executor: Literal["local", "ray"] = Field("local", description="local worker processes, or a Ray cluster")
    ray_address: str | None = Field(None, description="Ray cluster address for executor=ray (null = start a local Ray)")
    seed: int = Field(0, description="seed of every per-episode random stream (mixed with the episode id)")
    out: str | None = Field(None, description="results folder; null = a new timestamped folder under results/")
    record: bool = Field(False, description="write one video and step log per episode")
    episode_timeout_s: float | None = Field(
        3600.0, gt=0, le=7 * 86400, allow_inf_nan=False,
        description="seconds one episode may run before its worker is stopped and the episode recorded as "
                    "failure_cause=timeout (null = no limit); start-up is not counted",
    )
    startup_timeout_s: float | None = Field(
        1800.0, gt=0, le=7 * 86400, allow_inf_nan=False,
        description="seconds the worker processes may take to build their backends (loading weights included) before "
                    "the run stops with an error (null = no limit)",
    )


class BackendConfig(BaseModel):
    """A backend section: the backend's name and its validated settings."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    type: str
    settings: BaseModel

    def to_data(self) -> dict[str, Any]:
        return {"type": self.type, **self.settings.model_dump(mode="json")}


class RunConfig(BaseModel):
    """The whole resolved configuration of a run; saved beside its results."""

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True)

    sim: BackendConfig | None = None
    robot: BackendConfig | None = None
    encoder: BackendConfig
    detector: BackendConfig
    nav: NavConfig = Field(default_factory=NavConfig)
    run: RunSection = Field(default_factory=RunSection)

    @property
    def world_kind(self) -> str:
        """'sim' or 'robot': which of the two sections this config has."""
        return "sim" if self.sim is not None else "robot"

    @property
    def world(self) -> BackendConfig:
        return self.sim if self.sim is not None else self.robot  # type: ignore[return-value]

    def to_data(self) -> dict[str, Any]:
        """Plain data (YAML/JSON-able) that ``from_data`` turns back into an equal config."""
        data: dict[str, Any] = {self.world_kind: self.world.to_data()}
        data["encoder"] = self.encoder.to_data()
        data["detector"] = self.detector.to_data()
        data["nav"] = self.nav.model_dump(mode="json")
        data["run"] = self.run.model_dump(mode="json")
        return data

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_data(), sort_keys=False)

    @classmethod
    def from_data(cls, data: dict[str, Any], registry: Registry | None = None) -> "RunConfig":
        return build_config(data, registry)


# ---------------------------------------------------------------------------------------------


def _format_error(prefix: str, model: type[BaseModel], err: dict[str, Any]) -> str:
    loc = [short_repr(p, 40) if not isinstance(p, str) else one_line(p, 40) for p in err["loc"]]
    path = ".".join([prefix, *loc]) if prefix else ".".join(loc)
    if err["type"] == "extra_forbidden":
        parent = model
        for part in loc[:-1]:
            field = parent.model_fields.get(part)
            annotation = getattr(field, "annotation", None)
            if not (isinstance(annotation, type) and issubclass(annotation, BaseModel)):
                parent = None
                break
            parent = annotation
        hint = suggest(loc[-1], list(parent.model_fields)) if parent else None
        tail = f"; did you mean '{hint}'?" if hint else ""
        return f"{path}: unknown field{tail}"
    value = err.get("input")
    shown = f" (got {short_repr(value)})" if value is not None and not isinstance(value, dict) else ""
    msg = err["msg"].removeprefix("Value error, ")  # a cross-field check's own sentence reads better bare
    return one_line(f"{path}: {msg}{shown}")


def _validate(model: type[BaseModel], data: Any, prefix: str) -> BaseModel:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{prefix}: expected a mapping, got {type(data).__name__}")
    try:
        validated = model.model_validate(data)
    except RecursionError:  # only reachable with data that did not come through safeyaml
        raise ConfigError(f"{prefix}: nested too deeply") from None
    except ValidationError as exc:
        errors = exc.errors()
        msg = _format_error(prefix, model, errors[0])
        if len(errors) > 1:
            msg += f" (and {len(errors) - 1} more)"
        raise ConfigError(msg) from None
    problem = out_of_range(validated, prefix)  # the sane range of every number, also where the model sets none
    if problem:
        raise ConfigError(one_line(problem))
    return validated


def build_config(data: dict[str, Any], registry: Registry | None = None) -> RunConfig:
    """Validate plain data (a parsed YAML file) into a RunConfig."""
    registry = registry or get_registry()
    if not isinstance(data, dict):
        raise ConfigError("config: expected a mapping of sections (sim/robot, encoder, detector, nav, run)")
    for key in data:
        if key not in SECTIONS:
            hint = suggest(str(key)[:100], list(SECTIONS))
            raise ConfigError(f"{short_repr(key, 60) if not isinstance(key, str) else one_line(key, 60)}: unknown section" + (f"; did you mean '{hint}'?" if hint else f" (sections: {', '.join(SECTIONS)})"))
    worlds = [k for k in ("sim", "robot") if data.get(k) is not None]
    if len(worlds) != 1:
        raise ConfigError("config: give exactly one of the sections 'sim' or 'robot'" + (f" (found both)" if worlds else ""))
    for section in ("encoder", "detector"):
        if data.get(section) is None:
            raise ConfigError(f"{section}: missing section; add e.g. '{section}: {{type: oracle}}'")
    built: dict[str, Any] = {}
    for section, kind in BACKEND_SECTIONS.items():
        raw = data.get(section)
        if raw is None:
            continue
        if not isinstance(raw, dict) or "type" not in raw:
            raise ConfigError(f"{section}.type: missing; name the backend, e.g. '{section}: {{type: ...}}' (see `aecnav plugins`)")
        raw = dict(raw)
        name = raw.pop("type")
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"{section}.type: expected a backend name, got {short_repr(name)} (see `aecnav plugins`)")
        spec = registry.get(kind, name, where=f"{section}.type")
        settings = _validate(spec.settings, raw, section)
        built[section] = BackendConfig(type=name, settings=settings)
    built["nav"] = _validate(NavConfig, data.get("nav"), "nav")
    built["run"] = _validate(RunSection, data.get("run"), "run")
    return RunConfig(**built)


def parse_override(text: str) -> tuple[list[str], Any]:
    """'a.b.c=value' -> (['a', 'b', 'c'], YAML-typed value)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {short_repr(text)}: expected dotted.path=value, e.g. --set nav.gate.tau_gate=0.1")
    try:
        value = load_yaml_text(raw, f"--set {one_line(key, 60)}") if raw.strip() else None
    except ConfigError as exc:
        if "not valid YAML" not in str(exc):
            raise  # too large, too deep or an alias bomb: refused like a file
        value = raw
    return key.strip().split("."), value


def apply_overrides_to_data(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Set each ``dotted.path=value`` in a copy of ``data``.

    Setting ``<section>.type`` to another backend drops the section's other fields from the file:
    they belonged to the old backend (later overrides of that section still apply).
    """
    import copy

    data = copy.deepcopy(data) if data else {}
    for text in overrides:
        path, value = parse_override(text)
        if path[0] in ("sim", "robot"):
            other = "robot" if path[0] == "sim" else "sim"
            if other in data and path[0] not in data:
                data.pop(other)  # --set robot.type=go2 on a sim config switches the world
        node = data
        for i, part in enumerate(path[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif not isinstance(child, dict):
                raise ConfigError(f"--set {short_repr(text)}: {one_line('.'.join(path[: i + 1]), 80)} is a value, not a section")
            node = child
        if path[-1] == "type" and len(path) == 2 and path[0] in BACKEND_SECTIONS and node.get("type") != value:
            node.clear()
        node[path[-1]] = value
    return data


def read_yaml(path: Path) -> dict[str, Any]:
    """A config file's top-level mapping, read within :mod:`aecnav_cli.files.safeyaml`'s size and alias limits."""
    path = Path(path)
    data = read_yaml_file(path, "config file") or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections at the top level")
    return data


def load_config(path: str | Path, overrides: Iterable[str] = (), registry: Registry | None = None) -> RunConfig:
    """Read a YAML config, apply ``--set`` overrides, validate."""
    data = apply_overrides_to_data(read_yaml(Path(path)), overrides)
    return build_config(data, registry)


def apply_overrides(cfg: RunConfig, overrides: Iterable[str], registry: Registry | None = None) -> RunConfig:
    """A new config with ``dotted.path=value`` overrides applied to ``cfg``."""
    return build_config(apply_overrides_to_data(cfg.to_data(), overrides), registry)
