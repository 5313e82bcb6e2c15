"""What watches an episode: observers the loop calls after every agent step, and at the end.

An observer never drives the loop: it sees the step (the observation, the agent after its
decision, the action, the step's milliseconds per stage, the goal instances when the world tells
them) and returns nothing. Recordings (:class:`aecnav_cli.viz.recorder.EpisodeRecorder`), the
rerun view (:class:`aecnav_cli.viz.rerun_view.RerunSink`) and anything else that watches are
observers; a new one is a new class, not a new branch in the loop.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np


class StepObserver(Protocol):
    """The two calls the episode loop makes."""

    def add_step(self, step: int, obs: Any, agent: Any, action: Any, stage_ms: dict[str, float] | None,
                 goal_positions_xy: np.ndarray | None = None) -> None:
        """After the agent decided ``action`` on ``obs`` at ``step`` (0-based); ``stage_ms`` holds the step's
        milliseconds per stage, sensing included; ``goal_positions_xy``: (G, 2 or 3) world metres or None."""

    def close(self) -> Any:
        """The episode ended (or raised): finish and release; may return what it wrote."""


ObserverFactory = Callable[[Any, "StepObserver | None"], StepObserver]
"""``factory(spec, recorder_or_None) -> observer``: one more observer per episode, given the episode's
recorder (when it records) so it can build on the recorder's record instead of redoing it."""


def recorder(recording_dir: Path, episode_id: str) -> StepObserver:
    """The episode's recorder (step log and video under ``recording_dir``, docs/recordings.md)."""
    from aecnav_cli.viz.recorder import EpisodeRecorder  # cv2, imageio: only when recording

    return EpisodeRecorder(Path(recording_dir), episode_id)


def close_all(observers: list[StepObserver]) -> None:
    """Close every observer, even when one raises (the first error is raised after the others closed)."""
    first: BaseException | None = None
    for o in observers:
        try:
            o.close()
        except BaseException as exc:  # noqa: BLE001 - re-raised below
            first = first or exc
    if first is not None:
        raise first
