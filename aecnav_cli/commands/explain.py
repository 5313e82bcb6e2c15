"""`aecnav config show --explain`: every field of a resolved config with its description, default
and allowed range, as YAML whose comments say what each value means.

The walk over the pydantic models (:func:`config_fields`) is shared with the tests that keep the
documentation honest (every field described, every ``nav.*`` field in docs/method.md). Imports
pydantic and pyyaml only.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Any, Iterator

import yaml
from pydantic import BaseModel
from pydantic.fields import FieldInfo

TYPE_DESCRIPTION = "the backend of this section (`aecnav plugins` lists them; `aecnav plugins --options` their settings)"
"""What a backend section's ``type:`` key means (it selects the settings model, so it is not a field of one)."""
_COMMENT_COLUMN = 44


@dataclass(frozen=True)
class FieldRow:
    """One field of a resolved config."""

    path: str
    """Dotted path, e.g. ``nav.gate.tau_gate``."""
    value: Any
    """The resolved value, as plain data (JSON-able)."""
    description: str
    default: Any = None
    """The model's default as plain data (None for ``type:`` rows)."""
    allowed: str = ""
    """The range or choices the model enforces, e.g. ``>= 1`` or ``one of: local, ray``."""
    section: bool = False
    """True for a nested section (its fields follow as rows of their own)."""


def _is_section(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _plain(value: Any) -> Any:
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def allowed_values(field: FieldInfo, name: str | None = None) -> str:
    """The bounds (``ge``, ``gt``, ``le``, ``lt``) and ``Literal`` choices a field enforces, in words;
    with the field's ``name``, also the sane range :mod:`aecnav_cli.config.bounds` adds where the model sets none."""
    parts = []
    for meta in field.metadata:
        for attr, sign in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
            bound = getattr(meta, attr, None)
            if bound is not None:
                parts.append(f"{sign} {bound}")
    if name is not None:
        from aecnav_cli.config.bounds import added_range

        added = added_range(name, field)
        if added:
            parts.append(added)
    choices = _literal_choices(field.annotation)
    if choices:
        parts.append("one of: " + ", ".join(str(c) for c in choices))
    return "; ".join(parts)


def _literal_choices(annotation: Any) -> list[Any]:
    if typing.get_origin(annotation) is typing.Literal:
        return list(typing.get_args(annotation))
    out: list[Any] = []
    for arg in typing.get_args(annotation):  # Optional[Literal[...]] and other unions
        if typing.get_origin(arg) is typing.Literal:
            out += list(typing.get_args(arg))
    return out


def model_fields(model: BaseModel, prefix: str) -> Iterator[FieldRow]:
    """Rows of a validated model's fields, depth first; nested models give a section row first."""
    for name, field in type(model).model_fields.items():
        path = f"{prefix}.{name}" if prefix else name
        value = getattr(model, name)
        description = (field.description or "").strip()
        if _is_section(field.annotation) and isinstance(value, BaseModel):
            yield FieldRow(path, None, description, section=True)
            yield from model_fields(value, path)
            continue
        default = _plain(field.get_default(call_default_factory=True))
        yield FieldRow(path, _plain(value), description, default, allowed_values(field, name))


def config_fields(cfg: Any) -> Iterator[FieldRow]:
    """Every field of a RunConfig, in the order of ``aecnav config show``."""
    for section in (cfg.world_kind, "encoder", "detector"):
        backend = getattr(cfg, section)
        yield FieldRow(section, None, f"the {section} backend and its settings", section=True)
        yield FieldRow(f"{section}.type", backend.type, TYPE_DESCRIPTION)
        yield from model_fields(backend.settings, section)
    for section in ("nav", "run"):
        model = getattr(cfg, section)
        yield FieldRow(section, None, (type(cfg).model_fields[section].description or type(model).__doc__ or "").strip()
                       .split("\n")[0], section=True)
        yield from model_fields(model, section)


def _flow(value: Any) -> str:
    """A value as one line of YAML flow style."""
    return yaml.safe_dump([value], default_flow_style=True, width=10**9).strip()[1:-1]


def explain_yaml(cfg: Any) -> str:
    """The resolved config as YAML, each value followed by ``# description (default ...; range)``."""
    lines = []
    for row in config_fields(cfg):
        depth = row.path.count(".")
        indent = "  " * depth
        key = row.path.rsplit(".", 1)[-1]
        if row.section:
            head = f"{indent}{key}:"
            lines.append(f"{head:<{_COMMENT_COLUMN}} # {row.description}" if row.description else head)
            continue
        notes = []
        if not row.path.endswith(".type") or depth != 1:
            shown = _flow(row.default)
            notes.append("the default" if row.value == row.default and len(shown) > 24 else f"default {shown}")
        if row.allowed:
            notes.append(row.allowed)
        tail = f" ({'; '.join(notes)})" if notes else ""
        head = f"{indent}{key}: {_flow(row.value)}"
        lines.append(f"{head:<{_COMMENT_COLUMN}} # {row.description}{tail}")
    return "\n".join(lines) + "\n"
