"""The `aecnav` command. Thin: parse, load the config, call into the rest.

Nothing heavy is imported at module level: `aecnav --help` and `aecnav plugins` must not import
torch, open3d or cv2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from aecnav_cli import __version__
from aecnav_cli.errors import AecnavError

app = typer.Typer(
    name="aecnav",
    help="Zero-shot, open-vocabulary object-goal navigation (AECNav).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
config_app = typer.Typer(help="Show and validate run configs.", no_args_is_help=True)
app.add_typer(config_app, name="config")

console = Console()
err_console = Console(stderr=True)

SetOption = typer.Option(None, "--set", help="override a config field: dotted.path=value (YAML-typed); repeatable")


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"aecnav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True, help="print the version and exit"),
) -> None:
    """Zero-shot, open-vocabulary object-goal navigation (AECNav)."""


# --- plugins -----------------------------------------------------------------------------------


@app.command()
def plugins(
    as_json: bool = typer.Option(False, "--json", help="print plain data instead of a table"),
    options: bool = typer.Option(False, "--options", help="also list each backend's settings"),
) -> None:
    """List the installed plugins and the backends they register."""
    from aecnav_cli.plugins import get_registry

    registry = get_registry()
    rows = []
    for spec in registry.backends():
        row = {
            "kind": spec.kind,
            "name": spec.name,
            "plugin": spec.plugin,
            "distribution": spec.distribution,
            "version": spec.version,
            "status": "ok",
            "description": spec.description,
        }
        if options:
            row["options"] = {
                name: {
                    "type": _type_name(field.annotation),
                    "default": _plain(field.get_default(call_default_factory=True)),
                    "description": field.description,
                }
                for name, field in spec.settings.model_fields.items()
            }
        rows.append(row)
    for (kind, name), specs in registry.conflicts().items():
        owners = " and ".join(f"{s.distribution} ({s.plugin})" for s in specs)
        rows.append({"kind": kind, "name": name, "plugin": ", ".join(s.plugin for s in specs),
                     "distribution": ", ".join(s.distribution for s in specs), "version": "",
                     "status": "conflict", "description": f"registered by both {owners}"})
    for info in registry.plugins:
        if info.status != "ok":
            rows.append({"kind": "-", "name": info.name, "plugin": info.name, "distribution": info.distribution,
                         "version": info.version, "status": info.status, "description": info.error or ""})
    if as_json:
        sys.stdout.write(json.dumps(rows, indent=2) + "\n")
        return
    table = Table(title="AECNav backends")
    for col in ("kind", "name", "distribution", "version", "status", "description"):
        table.add_column(col, overflow="fold")
    for row in rows:
        style = {"ok": "", "not loaded": "dim"}.get(row["status"], "red")
        table.add_row(row["kind"], row["name"], row["distribution"], row["version"], row["status"], row["description"], style=style)
    console.print(table)
    if options:
        for row in rows:
            if "options" not in row:
                continue
            sub = Table(title=f"{row['kind']} {row['name']}: settings")
            for col in ("field", "type", "default", "description"):
                sub.add_column(col, overflow="fold")
            for name, opt in row["options"].items():
                sub.add_row(name, opt["type"], json.dumps(opt["default"]), opt["description"] or "")
            console.print(sub)


def _type_name(annotation) -> str:
    return getattr(annotation, "__name__", None) or str(annotation).replace("typing.", "")


def _plain(value):
    try:
        json.dumps(value)
        return value
    except TypeError:
        return repr(value)


# --- config ------------------------------------------------------------------------------------


@config_app.command("show")
def config_show(config: Path = typer.Argument(..., help="a run config YAML file"), overrides: Optional[List[str]] = SetOption) -> None:
    """Print the resolved config (defaults filled in, overrides applied) as YAML."""
    from aecnav_cli.config import load_config

    cfg = load_config(config, overrides or [])
    sys.stdout.write(cfg.to_yaml())


@config_app.command("validate")
def config_validate(config: Path = typer.Argument(..., help="a run config YAML file"), overrides: Optional[List[str]] = SetOption) -> None:
    """Check a config; exits non-zero with a one-line error if it is invalid."""
    from aecnav_cli.config import load_config

    cfg = load_config(config, overrides or [])
    console.print(f"{config}: valid ({cfg.world_kind} {cfg.world.type}, encoder {cfg.encoder.type}, detector {cfg.detector.type})")


# --- conformance -------------------------------------------------------------------------------


@app.command()
def check(
    kind: str = typer.Argument(..., help="encoder, detector, sim or robot"),
    name: str = typer.Argument(..., help="the backend's registered name"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="a settings field: field=value; repeatable"),
) -> None:
    """Run the conformance checks on a backend (for plugin authors)."""
    from aecnav_cli.checker import check_backend

    settings = {}
    for text in overrides or []:
        from aecnav_cli.config import parse_override

        path, value = parse_override(text)
        settings[".".join(path)] = value
    report = check_backend(kind, name, settings)
    for line in report.passed:
        console.print(f"[green]ok[/green]   {line}")
    for line in report.failed:
        console.print(f"[red]FAIL[/red] {line}")
    if report.failed:
        raise typer.Exit(1)


def main() -> None:
    """Console-script entry point: user errors print one line and exit 2, no traceback."""
    try:
        app()
    except AecnavError as exc:
        err_console.print(f"[red]error:[/red] {exc}", highlight=False, soft_wrap=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
