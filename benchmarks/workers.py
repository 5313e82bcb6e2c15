"""Episodes per minute with 1 and N local worker processes on the default config.

    python benchmarks/workers.py [--config configs/default.yaml] [--episodes 8] [--workers 1,2] [--repeats 1]

Each run goes through ``run_benchmark`` exactly as ``aecnav run`` does (backend construction and
worker start-up included), into a temporary folder. Prints the median wall time per worker count,
the speed-up over the first count, whether the per-episode results agree across worker counts, and
ends with one JSON line. Other processes on the machine slow the parallel runs most: the table
shows how many cores each run actually kept busy (CPU seconds of this process and its workers per
wall second) and the JSON line the load average before and after. ``--repeats`` alternates the
worker counts, so a burst of other load hits both alike.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.config import load_config

TIMING = ("wall_s", "stage_ms", "traceback")


def _results(out: Path) -> dict:
    recs = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    return {r["episode_id"]: {k: v for k, v in r.items() if k not in TIMING} for r in recs}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/default.yaml")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    counts = [int(w) for w in args.workers.split(",")]
    load_before = os.getloadavg()
    walls: dict[int, list[float]] = {w: [] for w in counts}
    cores: dict[int, list[float]] = {w: [] for w in counts}  # CPU seconds / wall second this run obtained
    results: dict[int, dict] = {}
    with tempfile.TemporaryDirectory(prefix="aecnav-workers-") as tmp:
        for rep in range(args.repeats):
            for w in counts:
                cfg = load_config(args.config, [f"run.episodes={args.episodes}", f"run.workers={w}", "run.executor=local"])
                out = Path(tmp) / f"w{w}-r{rep}"
                t0, c0 = time.perf_counter(), os.times()
                summary = run_benchmark(cfg, out, resume=False)
                walls[w].append(time.perf_counter() - t0)
                c1 = os.times()
                cpu = (c1.user - c0.user) + (c1.system - c0.system) + (c1.children_user - c0.children_user) \
                    + (c1.children_system - c0.children_system)
                cores[w].append(cpu / walls[w][-1])
                results[w] = _results(out)
                print(f"workers={w} repeat={rep}: {walls[w][-1]:.1f} s for {summary['n_episodes']} episodes "
                      f"({summary['n_errors']} errors, SR {100 * (summary['sr'] or 0):.1f} %), "
                      f"{cores[w][-1]:.2f} cores busy, load {os.getloadavg()[0]:.1f}", flush=True)
    med = {w: statistics.median(v) for w, v in walls.items()}
    med_cores = {w: statistics.median(v) for w, v in cores.items()}
    epm = {w: 60.0 * args.episodes / med[w] for w in counts}
    base = counts[0]
    speedup = {w: epm[w] / epm[base] for w in counts}
    same = all(results[w] == results[base] for w in counts)
    print(f"\n{'workers':>8} {'median s':>9} {'episodes/min':>13} {'speed-up':>9} {'cores busy':>11}")
    for w in counts:
        print(f"{w:>8} {med[w]:>9.1f} {epm[w]:>13.2f} {speedup[w]:>8.2f}x {med_cores[w]:>11.2f}")
    print(f"per-episode results identical across worker counts: {same}")
    print(json.dumps({
        "benchmark": "workers", "config": args.config, "episodes": args.episodes, "repeats": args.repeats,
        "median_wall_s": med, "episodes_per_min": epm, "speedup": speedup, "cores_busy": med_cores, "same_results": same,
        "cpu_count": os.cpu_count(), "loadavg_before": load_before, "loadavg_after": os.getloadavg(),
    }))


if __name__ == "__main__":
    main()
