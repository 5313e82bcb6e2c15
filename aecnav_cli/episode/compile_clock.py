"""How long numba spent compiling kernels in this process, so that results can report it apart.

The kernels of ``nav/`` (and of some backends) are compiled on their first call and cached on disk
(``cache=True``): the first run on a machine, or after an upgrade, spends seconds to minutes
compiling inside its first steps; later runs load the cache. Counting that in the per-step latency
made a first run report several times the real figure. :func:`compile_seconds` is a process-wide
clock of the time spent in numba's top-level compilations (a kernel compiled while compiling
another counts once), read by the episode runner before and after each phase of an episode.

Numba announces every compilation as a ``numba:compile`` event (a cache hit announces none), so
this clock costs nothing once the kernels are compiled.
"""

from __future__ import annotations

import time

_state = {"installed": False, "depth": 0, "t0": 0.0, "total_s": 0.0}


def _install() -> None:
    if _state["installed"]:
        return
    _state["installed"] = True
    try:
        from numba.core import event
    except ImportError:  # no numba: nothing compiles
        return

    class _Listener(event.Listener):
        def on_start(self, ev) -> None:
            if _state["depth"] == 0:
                _state["t0"] = time.perf_counter()
            _state["depth"] += 1

        def on_end(self, ev) -> None:
            _state["depth"] = max(0, _state["depth"] - 1)
            if _state["depth"] == 0:
                _state["total_s"] += time.perf_counter() - _state["t0"]

    event.register("numba:compile", _Listener())


def compile_seconds() -> float:
    """Seconds of numba compilation in this process since the clock was first read (0.0 before that)."""
    _install()
    return float(_state["total_s"])
