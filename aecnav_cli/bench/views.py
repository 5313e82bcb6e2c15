"""Runs whose episodes stream to rerun (``aecnav run --view rerun`` / ``--rrd``): the wiring of the
episode runner (:mod:`aecnav_cli.episode`) and the rerun view (:mod:`aecnav_cli.viz.rerun_view`),
kept here so that neither imports the other's room."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aecnav_cli.viz.rerun_view import RerunSinkFactory, RerunTarget, make_target


@dataclass(frozen=True)
class RerunRunnerFactory:
    """A picklable ``factory(cfg) -> EpisodeRunner`` whose runner streams every episode to ``target``."""

    target: RerunTarget

    def __call__(self, cfg: Any) -> Any:
        from aecnav_cli.episode.runner import EpisodeRunner

        runner = EpisodeRunner(cfg)
        runner.step_sink = RerunSinkFactory(self.target)
        return runner


def rerun_runner_factory(view: str | None, rrd: Path | None, cfg: Any) -> RerunRunnerFactory | None:
    """The runner factory ``aecnav run`` uses for ``--view``/``--rrd`` (None when neither is given)."""
    if view is None and rrd is None:
        return None
    n = getattr(getattr(cfg, "run", None), "episodes", None)
    target = make_target(view, Path(rrd) if rrd is not None else None, n_episodes=n)
    return RerunRunnerFactory(target) if target is not None else None
