"""Reading YAML that a stranger may have written: bounded in size, nesting and alias expansion.

``yaml.safe_load`` executes no code, but a small file can still hang or crash the program: a
470-byte "billion laughs" alias bomb expands to millions of nodes as soon as anything walks the
result (validation, ``repr``, a deep copy); 5,000 nested brackets overflow the composer's recursion;
a 10 MB scalar becomes a 10 MB error message. :func:`load_yaml_text` checks the event stream first,
without building anything, and refuses such input in one line (:class:`~aecnav_cli.errors.ConfigError`).

:func:`short_repr` bounds every value shown in a message.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from aecnav_cli.errors import ConfigError

MAX_BYTES = 1 << 20
"""Largest config or grid file read, bytes (1 MiB; the shipped ones are under 4 KiB)."""
MAX_DEPTH = 32
"""Deepest nesting of mappings and sequences (the config schema needs 4)."""
MAX_NODES = 100_000
"""Most nodes after expanding every alias: anchors stay usable, alias bombs do not."""
MAX_REPR = 80
"""Longest rendering of a value inside a message, characters."""
MAX_MESSAGE = 400
"""Longest message built from a file's content, characters."""

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when present: same results, faster


def short_repr(value: Any, limit: int = MAX_REPR, _depth: int = 0) -> str:
    """``repr(value)`` cut to ``limit`` characters, without rendering a huge value whole.

    Containers are shown by their first items and levels only, so a shared (alias-bomb) or very
    deep structure costs nothing to show.
    """
    if isinstance(value, (list, tuple, dict)) and _depth >= 8:
        text = "..."
    elif isinstance(value, (list, tuple)):
        inner = ", ".join(short_repr(v, limit, _depth + 1) for v in value[:4]) + (", ..." if len(value) > 4 else "")
        text = f"[{inner}]" if isinstance(value, list) else f"({inner})"
    elif isinstance(value, dict):
        items = list(value.items())[:4]
        inner = ", ".join(f"{short_repr(k, limit, _depth + 1)}: {short_repr(v, limit, _depth + 1)}" for k, v in items)
        text = "{" + inner + (", ..." if len(value) > 4 else "") + "}"
    elif isinstance(value, str):
        text = repr(value[: limit + 1])
    else:
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def one_line(text: str, limit: int = MAX_MESSAGE) -> str:
    """Whitespace collapsed and cut to ``limit`` characters: what a message may carry."""
    flat = " ".join(str(text)[: limit * 4].split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def _check_events(text: str, where: str) -> None:
    """Refuse deep nesting, recursive aliases and alias expansion beyond MAX_NODES; builds nothing."""
    sizes: dict[str, int] = {}  # anchor -> expanded node count of the node it names
    stack: list[list[Any]] = []  # open collections: [anchor, expanded size so far]
    total = aliases = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            stack.append([event.anchor, 1])
            if len(stack) > MAX_DEPTH:
                line = event.start_mark.line + 1 if event.start_mark else "?"
                raise ConfigError(f"{where}: nested deeper than {MAX_DEPTH} levels (line {line}); a config needs at most 4")
            continue
        if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            anchor, size = stack.pop()
        elif isinstance(event, yaml.ScalarEvent):
            anchor, size = event.anchor, 1
        elif isinstance(event, yaml.AliasEvent):
            if event.anchor not in sizes:
                raise ConfigError(f"{where}: alias *{short_repr(event.anchor, 40)} refers to a node that contains it "
                                  "(a recursive structure); write the value out instead")
            anchor, size = None, sizes[event.anchor]
            aliases += 1
        else:
            continue
        if anchor is not None:
            sizes[anchor] = size
        if stack:
            stack[-1][1] += size
        else:
            total += size
        if total + sum(s for _, s in stack) > MAX_NODES:
            if aliases:
                raise ConfigError(f"{where}: expands to more than {MAX_NODES:,} values through its aliases (&anchor / *alias); "
                                  "write the values out or use fewer aliases")
            raise ConfigError(f"{where}: holds more than {MAX_NODES:,} values; a config has a few dozen, is this the right file?")


def load_yaml_text(text: str, where: str) -> Any:
    """Parse YAML text within the limits above; ``where`` names the source in messages.

    Raises:
        ConfigError: too large, too deep, too many expanded nodes, or not YAML; one line each.
    """
    if len(text) > MAX_BYTES:
        raise ConfigError(f"{where}: larger than {MAX_BYTES // 1024} KiB; a config is a few KiB, is this the right file?")
    try:
        _check_events(text, where)
        return yaml.load(text, Loader=_Loader)  # noqa: S506 -- a safe loader (CSafeLoader or SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        if "nesting depth" in str(problem):  # libyaml's own limit (PyYAML >= 6.0.4) can fire before the event check
            raise ConfigError(f"{where}: nested deeper than {MAX_DEPTH} levels ({line.strip() or 'line ?'}); a config needs at most 4") from None
        raise ConfigError(one_line(f"{where}:{line} is not valid YAML ({problem})")) from None
    except RecursionError:  # the depth check should make this impossible; never a traceback
        raise ConfigError(f"{where}: nested too deeply") from None


def read_yaml_file(path: Path, what: str = "config file", *, nofollow: bool = False) -> Any:
    """Read and parse a YAML file within the limits; the messages name ``path`` and say what to do.

    nofollow: refuse a symbolic link at ``path`` (a results folder's config.yaml) instead of reading through it.
    """
    path = Path(path)
    if nofollow:
        from aecnav_cli.files.userfiles import check_not_link

        check_not_link(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such {what}" + (" (it is a folder)" if path.is_dir() else ""))
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ConfigError(f"{path}: {size:,} bytes, larger than the {MAX_BYTES // 1024} KiB a {what} may have; is this the right file?")
        if nofollow:
            from aecnav_cli.files.userfiles import read_bytes_nofollow

            raw = read_bytes_nofollow(path, MAX_BYTES + 1)
        else:
            with open(path, "rb") as f:
                raw = f.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {what} ({exc.strerror or type(exc).__name__})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start}); a {what} is a YAML text file") from None
    return load_yaml_text(text, str(path))
