"""Rich progress bars for ``run_benchmark`` and ``run_ablation`` callbacks (for the CLI)."""

from __future__ import annotations

import contextlib
from typing import Any, Iterator


def _columns() -> tuple:
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("SR {task.fields[sr]}"), TimeElapsedColumn(), TimeRemainingColumn())


class _Tally:
    """Running success count of the episodes finished in this process."""

    def __init__(self) -> None:
        self.n = self.ok = 0

    def add(self, result: dict | None) -> str:
        if result is not None:
            self.n += 1
            self.ok += bool(result.get("success"))
        return f"{100.0 * self.ok / self.n:.1f}%" if self.n else "-"


@contextlib.contextmanager
def benchmark_progress(console: Any = None, label: str = "episodes") -> Iterator[Any]:
    """``with benchmark_progress() as cb: run_benchmark(..., progress=cb)``.

    The bar is drawn from the first call on (when the episodes start), so an error found while the
    run starts up is printed alone, not under an empty "0/?" bar.
    """
    from rich.progress import Progress

    tally = _Tally()
    bar = Progress(*_columns(), console=console, transient=False)
    task = None

    def callback(done: int, total: int, result: dict | None) -> None:
        nonlocal task
        if task is None:
            bar.start()
            task = bar.add_task(label, total=total, sr="-")
        bar.update(task, completed=done, total=total, sr=tally.add(result))

    try:
        yield callback
    finally:
        if task is not None:
            bar.stop()


@contextlib.contextmanager
def ablation_progress(console: Any = None) -> Iterator[Any]:
    """``with ablation_progress() as cb: run_ablation(..., progress=cb)``: one bar per variant."""
    from rich.progress import Progress

    tasks: dict[str, Any] = {}
    tallies: dict[str, _Tally] = {}
    with Progress(*_columns(), console=console, transient=False) as bar:

        def callback(name: str, done: int, total: int, result: dict | None) -> None:
            if name not in tasks:
                tallies[name] = _Tally()
                from rich.markup import escape

                tasks[name] = bar.add_task(escape(name), total=total, sr="-")  # a variant name is text, not markup
            bar.update(tasks[name], completed=done, total=total, sr=tallies[name].add(result))

        yield callback
