"""What the per-episode diagnostics (``aecnav_cli.episode.diagnostics``) cost per step.

    python benchmarks/diagnostics_cost.py [--config configs/default.yaml] [--episodes 10] [--size 640x480]

Runs the first ``--episodes`` of the config's episode set in this process and times, on the process's
CPU clock, every call of the diagnostics' step observer (``add_step``, ``close``, ``result``) against the
whole episode. Reports the median and 95th percentile of ``add_step`` per step, and the diagnostics'
share of the episodes' CPU time. Run it with nothing else on the machine; ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/default.yaml")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--size", default="640x480", help="WIDTHxHEIGHT of the camera")
    args = ap.parse_args()
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise SystemExit(f"error: --size {args.size!r} is not WIDTHxHEIGHT (e.g. 640x480)") from None

    from aecnav_cli.config import load_config
    from aecnav_cli.episode import diagnostics
    from aecnav_cli.episode.runner import EpisodeRunner

    step_s: list[float] = []  # CPU seconds of each add_step
    other_s: list[float] = []  # CPU seconds of each close and result
    cls = diagnostics.EpisodeDiagnostics
    originals = {name: getattr(cls, name) for name in ("add_step", "close", "result")}

    def timed(name):
        inner, into = originals[name], step_s if name == "add_step" else other_s

        def wrapper(self, *a, **k):
            t = time.process_time()
            try:
                return inner(self, *a, **k)
            finally:
                into.append(time.process_time() - t)
        return wrapper

    for name in originals:
        setattr(cls, name, timed(name))
    cfg = load_config(args.config, [f"run.episodes={args.episodes}", f"sim.width={w}", f"sim.height={h}"])
    episode_s = 0.0
    with EpisodeRunner(cfg) as runner:
        for spec in runner.episodes():
            t = time.process_time()
            result = runner.run(spec)
            episode_s += time.process_time() - t
            if result.get("error"):
                raise SystemExit(f"episode {spec.episode_id} failed: {result['error']}")
    ms = np.array(step_s) * 1e3
    share = (ms.sum() / 1e3 + sum(other_s)) / max(episode_s, 1e-9)
    print(f"{args.episodes} episodes at {w}x{h}, {len(ms)} steps: diagnostics add_step {np.median(ms):.3f} ms median, "
          f"{np.percentile(ms, 95):.3f} ms p95 a step; close + result {1e3 * sum(other_s) / args.episodes:.2f} ms an episode; "
          f"{100 * share:.2f} % of the episodes' CPU time")
    print(json.dumps({"episodes": args.episodes, "steps": int(len(ms)), "add_step_ms_median": round(float(np.median(ms)), 4),
                      "add_step_ms_p95": round(float(np.percentile(ms, 95)), 4),
                      "close_result_ms_per_episode": round(1e3 * sum(other_s) / args.episodes, 3),
                      "share_of_episode_cpu": round(float(share), 5), "episode_cpu_s": round(episode_s, 3)}))


if __name__ == "__main__":
    main()
