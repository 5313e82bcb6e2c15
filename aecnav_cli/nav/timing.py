"""A small per-stage wall-clock timer for the agent step (the paper's Table VII breakdown)."""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Iterable, Iterator


class StageTimer:
    """Per-step milliseconds per stage: ``with timer.stage("perception"): ...``.

    A stage entered several times in one step is summed; ``end_step()`` appends one number per stage
    seen in this step to ``ms[stage]``. ``ms`` is one dict for the timer's lifetime (``reset`` empties
    its lists in place), so a caller may hold on to it across episodes.
    """

    def __init__(self, stages: Iterable[str] = ()) -> None:
        self.ms: dict[str, list[float]] = {name: [] for name in stages}
        """Stage -> one entry (ms) per step in which the stage ran; the declared stages always present."""
        self._current: dict[str, float] = {}
        self.last: dict[str, float] = {}
        """The stage totals of the last finished step: only the stages that ran in it."""

    def reset(self) -> None:
        """Forget every timing (a new episode)."""
        for values in self.ms.values():
            values.clear()
        self._current, self.last = {}, {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the body and add it to this step's total for ``name``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self._current[name] = self._current.get(name, 0.0) + (time.perf_counter() - t0) * 1e3

    def end_step(self) -> dict[str, float]:
        """Close the step: record its stage totals and return them."""
        step, self._current = self._current, {}
        self.last = step
        for name, ms in step.items():
            self.ms.setdefault(name, []).append(ms)
        return step
