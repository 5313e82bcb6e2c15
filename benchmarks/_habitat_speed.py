"""``benchmarks/sim_speed.py --against habitat``: habitat-sim's step time on the same exported houses, same actions.

The houses of the sim_speed run are exported (``aecnav sim export --format habitat``), and the same
fixed action sequence runs through the ``habitat`` backend (RGB, depth and semantic sensors, as the
embedded world renders colour, depth and instances) on the real habitat-sim, rendering on this CPU
(``gpu_device_id: -1``, Mesa llvmpipe). Renderer start-up (shader compilation) is reported apart.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("HABITAT_SIM_LOG", "quiet")
os.environ.setdefault("MAGNUM_LOG", "quiet")


def habitat_speed(settings, pattern: list, steps: int) -> dict:
    """Time ``steps`` actions of ``pattern`` per episode of ``settings``' set in habitat-sim; wall and CPU ms medians."""
    try:
        import habitat_sim
    except ImportError:
        raise SystemExit("--against habitat needs habitat-sim (docs/benchmarks.md says how to install it)") from None
    from aecnav_plugins.sims.habitat import HabitatSettings
    from aecnav_plugins.sims.habitat.world import HabitatWorld
    from aecnav_plugins.sims.procedural.habitat_export import export_habitat

    out = Path(tempfile.mkdtemp(prefix="aecnav-sim-speed-habitat-")) / "export"
    export_habitat(settings, out, navmesh=True)
    hs = HabitatSettings(dataset="aecnav_procedural", data_root=str(out), width=settings.width, height=settings.height)
    world = HabitatWorld(hs)
    wall, cpu = [], []
    try:
        episodes = world.episodes()
        t = time.perf_counter()
        world.reset(episodes[0], 0)
        startup_s = time.perf_counter() - t
        for e in episodes:
            world.reset(e, 0)
            for k in range(steps):
                t, tc = time.perf_counter(), time.process_time()
                world.act(pattern[k % len(pattern)])
                wall.append((time.perf_counter() - t) * 1e3)
                cpu.append((time.process_time() - tc) * 1e3)
    finally:
        world.close()
    w, c = float(np.median(wall)), float(np.median(cpu))
    return {"against": "habitat", "habitat_sim": habitat_sim.__version__, "gpu_device_id": hs.resolved_gpu_device_id(),
            "sensors": "rgb+depth+semantic", "steps": len(wall), "step_ms_median": round(w, 2), "steps_per_s": round(1e3 / w, 1),
            "step_cpu_ms_median": round(c, 2), "steps_per_cpu_s": round(1e3 / c, 1), "startup_s": round(startup_s, 1)}
