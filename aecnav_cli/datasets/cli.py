"""``aecnav datasets``: look into ObjectNav episode datasets (added to the main app with one add_typer line).

Imports typer and rich only at module level; the reader is imported when a command runs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

datasets_app = typer.Typer(help="ObjectNav episode datasets (HM3D-v2, MP3D, HM3D-OVON, generated sets).", no_args_is_help=True)
_console = Console()
_SHOWN = 8  # categories / missing scenes listed per split before "... and N more"


@datasets_app.command("inspect")
def inspect(
    path: Path = typer.Argument(..., help="a split file ({split}.json.gz), a split folder, or a dataset folder of splits"),
    scenes_dir: Optional[Path] = typer.Option(None, "--scenes-dir", help="where scene files live (default: data/scene_datasets "
                                              "beside data/datasets when PATH is under it)"),
    split: Optional[List[str]] = typer.Option(None, "--split", help="only this split (repeatable); e.g. skip a large train split"),
    as_json: bool = typer.Option(False, "--json", help="print plain data instead of tables"),
) -> None:
    """Print splits, scenes, categories and episode counts; exit 1 if a scene file the episodes name is missing."""
    from aecnav_cli.datasets.report import inspect_dataset

    report = inspect_dataset(path, scenes_dir, split)
    if as_json:
        sys.stdout.write(json.dumps(report.to_data(), indent=2) + "\n")
    else:
        table = Table(title=f"{path}")
        for col in ("split", "episodes", "scenes", "categories", "shards", "missing scenes"):
            table.add_column(col, overflow="fold")
        for s in report.splits:
            cats = ", ".join(f"{c} {n}" for c, n in list(s.categories.items())[:_SHOWN])
            if len(s.categories) > _SHOWN:
                cats += f", ... ({len(s.categories)} in all)"
            table.add_row(s.split, str(s.episodes), str(len(s.scenes)), cats, str(s.shards),
                          "-" if report.scenes_dir is None else str(len(s.missing_scenes)))
        _console.print(table)
        if report.scenes_dir is None:
            _console.print("scene files: not checked (PATH is not under data/datasets/; pass --scenes-dir)", highlight=False)
        else:
            _console.print(f"scene files: looked for under {report.scenes_dir}", highlight=False)
        for s in report.splits:
            for sid, p in s.missing_scenes[:_SHOWN]:
                _console.print(f"[red]missing[/red] {escape(str(s.split))}: {escape(str(sid))} (no {escape(str(p))})",
                               highlight=False)  # ids and paths come from the file: text, not markup
            if len(s.missing_scenes) > _SHOWN:
                _console.print(f"[red]missing[/red] {s.split}: ... and {len(s.missing_scenes) - _SHOWN} more", highlight=False)
    if report.missing:
        raise typer.Exit(1)
