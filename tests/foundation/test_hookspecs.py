"""Meta-tests that keep the extension surface honest (after datasette's test_docs)."""

from __future__ import annotations

import inspect
from pathlib import Path

from aecnav_cli import hookspecs

DOCS = Path(__file__).resolve().parents[2] / "docs" / "plugins.md"


def hooks():
    return [(name, fn) for name, fn in vars(hookspecs).items()
            if callable(fn) and hasattr(fn, "aecnav_spec")]


def test_there_is_at_least_one_hook():
    assert [name for name, _ in hooks()] == ["register_backends"]


def test_every_hook_has_a_docstring_naming_its_arguments():
    for name, fn in hooks():
        doc = inspect.getdoc(fn) or ""
        assert len(doc) > 80, f"{name} has no real docstring"
        for arg in inspect.signature(fn).parameters:
            assert arg in doc, f"{name}'s docstring does not describe '{arg}'"


def test_every_hook_is_documented_in_docs_with_its_signature():
    text = DOCS.read_text()
    for name, fn in hooks():
        assert f"{name}{inspect.signature(fn)}" in text, f"docs/plugins.md lacks '{name}{inspect.signature(fn)}'"
