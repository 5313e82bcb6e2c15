"""Record one episode of a config, outside a benchmark run: the step log, the video, a chosen frame.

    python -m aecnav_cli.episode.record configs/default.yaml --episode 0 --steps 120 \\
        --out /tmp/rec --frame 60 --png docs/img/frame.png [--rrd ep.rrd] [--set nav.gate.tau_gate=0.1 ...]

The episode runs in the episode runner's loop (:class:`aecnav_cli.episode.runner.EpisodeRunner`)
with an :class:`~aecnav_cli.viz.recorder.EpisodeRecorder` as its observer. Goal instances come from the world's
``goal_positions()`` when it has one (the procedural world does).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from aecnav_cli.errors import AecnavError


def record_one(cfg: Any, out_dir: Path, *, episode: int | str = 0, max_steps: int | None = None,
               video: bool = True, fps: int = 4, registry: Any = None, rrd: Path | None = None) -> dict[str, Any]:
    """Run and record one episode of ``cfg``; returns ``{"log", "video", "steps", "metrics", "record_ms_median"}``
    (and ``"rrd"`` with ``rrd``).

    episode: index into the config's episode set, or an episode id. max_steps: cut the episode
    short (default: the config's step budget). rrd: also save the episode as a rerun recording there.
    The episode runs in the runner's loop, seed included, exactly as a benchmark runs it; the
    recorder is its observer.
    """
    from aecnav_cli.episode.runner import EpisodeRunner
    from aecnav_cli.viz.recorder import EpisodeRecorder

    with EpisodeRunner(cfg, registry=registry) as runner:
        specs = runner.episodes()
        if isinstance(episode, int) or str(episode).isdigit():
            i = int(episode)
            if not 0 <= i < len(specs):
                raise AecnavError(f"episode index {i} is out of range: the config has {len(specs)} episodes")
            spec = specs[i]
        else:
            matches = [s for s in specs if s.episode_id == episode]
            if not matches:
                raise AecnavError(f"no episode with id {episode!r} in the config's episode set")
            spec = matches[0]
        rec: Any = EpisodeRecorder(Path(out_dir), spec.episode_id, video=video, fps=fps)
        if rrd is not None:
            from aecnav_cli.viz.rerun_view import RerunSink, make_target

            rec = RerunSink(make_target(None, Path(rrd), n_episodes=1), spec.episode_id, rec)
        timed = _Timed(rec)
        result = runner.run(spec, observers=[timed], max_steps=max_steps)
        if result.get("error"):
            raise AecnavError(f"episode {spec.episode_id}: {result['error']}")
        return {**timed.paths, "steps": result["steps"], "metrics": dict(runner.world.metrics()),
                "record_ms_median": statistics.median(timed.ms) if timed.ms else None}


class _Timed:
    """An observer that times another's ``add_step`` and keeps what its ``close`` returned."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.ms, self.paths = inner, [], {}

    def add_step(self, *args: Any) -> None:
        t = time.perf_counter()
        self.inner.add_step(*args)
        self.ms.append((time.perf_counter() - t) * 1e3)

    def close(self) -> Any:
        self.paths = dict(self.inner.close() or {})
        return self.paths


def main(argv: list[str] | None = None) -> int:
    """Command-line entry (see the module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m aecnav_cli.episode.record", description=__doc__.splitlines()[0])
    ap.add_argument("config", type=Path)
    ap.add_argument("--episode", default="0", help="index into the episode set, or an episode id")
    ap.add_argument("--steps", type=int, default=None, help="stop after this many steps")
    ap.add_argument("--out", type=Path, required=True, help="folder for the step log and the video")
    ap.add_argument("--no-video", action="store_true")
    ap.add_argument("--frame", type=int, default=None, help="also render this step as PNG (default: the last)")
    ap.add_argument("--png", type=Path, default=None, help="where to write that frame")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="dotted.path=value override")
    ap.add_argument("--rrd", type=Path, default=None, help="also save the episode as a rerun recording (FILE.rrd)")
    args = ap.parse_args(argv)
    try:
        from aecnav_cli.config import load_config
        from aecnav_cli.viz import steplog
        from aecnav_cli.viz.replay import replay

        cfg = load_config(args.config, args.overrides)
        out = record_one(cfg, args.out, episode=args.episode, max_steps=args.steps, video=not args.no_video, rrd=args.rrd)
        print(f"steps {out['steps']}  log {out['log']}  video {out.get('video')}  "
              f"recording ms/step (median) {out['record_ms_median'] or 0:.1f}  metrics {out['metrics']}")
        if args.png is not None or args.frame is not None:
            last = steplog.read_lines(out["log"])[-1]["step"]
            frame = args.frame if args.frame is not None else last
            print("frame", replay(out["log"], out=args.png, frame=frame))
    except AecnavError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
