"""What the source says in a command's help is what the terminal shows (rich markup eats "[viz]")."""

from __future__ import annotations

import re

import click
import typer
from typer.testing import CliRunner

from aecnav_cli.commands.cli import app


def _commands(group: click.Command, path: tuple[str, ...] = ()):
    yield path, group
    for name, sub in getattr(group, "commands", {}).items():
        yield from _commands(sub, path + (name,))


def test_bracketed_words_of_every_option_help_survive_rendering():
    root = typer.main.get_command(app)
    checked = 0
    for path, cmd in _commands(root):
        wanted = [m.replace("\\", "") for p in cmd.params for m in re.findall(r"\w+\\?\[\w+\]", p.help or "")]
        if not wanted:
            continue
        out = CliRunner().invoke(app, [*path, "--help"], terminal_width=400, env={"COLUMNS": "400"}).output
        for text in wanted:
            assert text in out, f"`aecnav {' '.join(path)} --help` lost {text!r}"
            checked += 1
    assert checked >= 1  # `run --view` names the viz extra
