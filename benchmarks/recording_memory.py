"""Peak resident memory of recording a long episode: the recorder streams, so memory stays flat.

    python benchmarks/recording_memory.py [--steps 500 --width 640 --height 480 --no-video --rrd FILE --frames]

Builds the default config's world and agent exactly as a run does, then records ``--steps`` steps
of episode 0 with the episode recorder (step log + MP4, what ``aecnav run --record`` writes; with
``--rrd`` also the rerun recording, with ``--frames`` also the ``--record-frames`` file). The episode is held open for the whole length: a STOP is
replaced by a turn, since what is measured is the recorder, not the agent. Prints the resident set
size (RSS) before the first step and after steps 50, 100, 250 and 500 (when reached), the peak RSS
of the process (``getrusage``; it includes the world, the agent and the imports), and one JSON line.
The issue's target: a 500-step 640x480 episode peaks under 600 MB.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path


def rss_mb() -> float:
    """The current resident set size, MB (from /proc/self/statm; 0 where it does not exist)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, ValueError, IndexError):
        return 0.0
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_mb() -> float:
    """The process's peak resident set size so far, MB (ru_maxrss is KB on Linux, bytes on macOS)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--no-video", action="store_true", help="the step log only")
    ap.add_argument("--rrd", type=Path, default=None, help="also stream the episode to this .rrd (rerun)")
    ap.add_argument("--frames", action="store_true", help="also write the --record-frames .npz (RGB + depth of every frame)")
    ap.add_argument("--out", type=Path, default=None, help="where to record (default: a temp folder, removed)")
    args = ap.parse_args(argv)

    import numpy as np

    from aecnav_cli.episode.runner import EpisodeRunner, episode_seed
    from aecnav_cli.config import load_config
    from aecnav_cli.kinds import Action
    from aecnav_cli.viz.recorder import EpisodeRecorder

    config = Path(__file__).resolve().parents[1] / "configs" / "default.yaml"
    cfg = load_config(config, [f"sim.width={args.width}", f"sim.height={args.height}", "run.episodes=1"])
    tmp = tempfile.TemporaryDirectory(prefix="aecnav-recmem-") if args.out is None else None
    out = Path(tmp.name) if tmp is not None else args.out
    samples: dict[str, float] = {}
    with EpisodeRunner(cfg) as runner:
        spec = runner.episodes()[0]
        world, agent = runner.world, runner.agent
        seed = episode_seed(cfg.run.seed, spec.episode_id)
        obs = world.reset(spec, seed)
        agent.reset(spec.object_category, seed)
        goals = world.goal_positions() if hasattr(world, "goal_positions") else None
        rec: object = EpisodeRecorder(out, spec.episode_id, video=not args.no_video)
        if args.rrd is not None:
            from aecnav_cli.viz.rerun_view import RerunSink, RerunTarget

            rec = RerunSink(RerunTarget(rrd=args.rrd), spec.episode_id, rec)
        frames = None
        if args.frames:
            from aecnav_cli.episode.framefile import FrameFileWriter

            frames = FrameFileWriter(out / "frames.npz")
        samples["before"] = rss_mb()
        t0 = time.perf_counter()
        stops = 0
        try:
            for step in range(args.steps):
                action = agent.step(obs)
                rec.add_step(step, obs, agent, action, None, goals)
                if frames is not None:
                    frames.add(obs, float("nan"))
                if action == Action.STOP:  # keep the episode going: the recorder is what is measured
                    stops += 1
                    action = Action.TURN_LEFT
                obs = world.act(action)
                if step + 1 in (50, 100, 250, 500, args.steps):
                    samples[f"step_{step + 1}"] = rss_mb()
                    print(f"step {step + 1:4d}: RSS {samples[f'step_{step + 1}']:.0f} MB", flush=True)
        finally:
            paths = rec.close()
            if frames is not None:
                frames.save(None, spec)
        wall = time.perf_counter() - t0
    size = sum(f.stat().st_size for f in Path(paths["log"]).rglob("*") if f.is_file()) if "log" in paths else 0
    result = {
        "benchmark": "recording_memory", "steps": args.steps, "width": args.width, "height": args.height,
        "video": not args.no_video, "rrd": str(args.rrd) if args.rrd else None, "frames": bool(args.frames),
        "rss_mb": {k: round(v, 1) for k, v in samples.items()}, "peak_rss_mb": round(peak_mb(), 1),
        "growth_mb_per_100_steps": round(100 * (samples[f"step_{args.steps}"] - samples.get("step_50", samples["before"]))
                                         / max(args.steps - 50, 1), 2) if args.steps > 50 else None,
        "step_log_mb": round(size / 2**20, 2), "wall_s": round(wall, 1), "stops_replaced": stops,
        "target_peak_mb": 600, "loadavg": open("/proc/loadavg").read().split()[:3] if Path("/proc/loadavg").exists() else None,
    }
    print(f"peak RSS {result['peak_rss_mb']:.0f} MB (target < 600); step log {result['step_log_mb']} MB; {wall:.0f} s")
    print(json.dumps(result))
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
