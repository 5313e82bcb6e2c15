"""Benchmarks: runs of many episodes, metrics, executors, ablation grids and reports.

The public entry points (imported lazily, so ``import aecnav_cli.bench`` stays cheap):
``run_benchmark``, ``format_summary_table`` (benchmark), ``summarize`` (summary),
``run_ablation`` (ablate), ``write_report`` (report). One episode is the episode room's
(:mod:`aecnav_cli.episode.runner`).
"""

from __future__ import annotations

import importlib
from typing import Any

_PUBLIC = {
    "run_benchmark": "benchmark", "format_summary_table": "benchmark", "default_out_dir": "benchmark",
    "summarize": "summary", "write_summary": "summary",
    "run_ablation": "ablate", "load_grid": "ablate",
    "write_report": "report",
}
__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        return getattr(importlib.import_module(f"aecnav_cli.bench.{_PUBLIC[name]}"), name)
    raise AttributeError(f"module 'aecnav_cli.bench' has no attribute {name!r}")
