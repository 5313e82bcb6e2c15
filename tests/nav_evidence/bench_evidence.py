"""Benchmark: Evidence.update at 640x480 with 1-3 detections (not collected by pytest).

Run: /work/venv/bin/python -m tests.nav_evidence.bench_evidence
Prints the median ms per update for 0-3 detections and ends with one JSON line.
"""

from __future__ import annotations

import json
import time

import numpy as np

from aecnav_cli.nav.evidence import Evidence
from aecnav_cli.nav.params import EvidenceConfig

from .scene import det, frame, pose

BOXES = [
    ((2.8, -0.25, 0.0), (3.3, 0.25, 0.9)),  # chair-sized
    ((3.0, 0.8, 0.0), (4.0, 1.8, 0.8)),  # sofa-sized
    ((2.2, -1.6, 0.0), (3.0, -0.9, 0.75)),  # table-sized
]


def main(repeats: int = 200) -> dict:
    poses = [pose(0.05 * i, 0.02 * i, yaw_rad=0.02 * i) for i in range(8)]
    frames = [frame(BOXES, T) for T in poses]
    out = {}
    for n_det in range(4):
        ev = Evidence(EvidenceConfig())
        times = []
        for i in range(repeats):
            obs, ids = frames[i % len(frames)]
            dets = [det(ids, k + 1, 0.7 - 0.1 * k, 0.45) for k in range(n_det)]
            t0 = time.perf_counter()
            ev.update(dets, obs, True)
            times.append((time.perf_counter() - t0) * 1e3)
        med = float(np.median(times))
        out[f"update_ms_{n_det}det"] = round(med, 3)
        print(f"{n_det} detections: median {med:.3f} ms/update over {repeats} frames, {len(ev.clusters)} clusters")
    # frames without detections while three positive clusters are in view: the miss term's visibility test
    times = []
    for i in range(repeats):
        for c in ev.clusters:
            c.belief = 1.0  # keep them positive so each frame evaluates v_k
        obs, _ = frames[i % len(frames)]
        t0 = time.perf_counter()
        ev.update([], obs, True)
        times.append((time.perf_counter() - t0) * 1e3)
    out["update_ms_miss_3clusters"] = round(float(np.median(times)), 3)
    print(f"0 detections, 3 positive clusters in view: median {out['update_ms_miss_3clusters']:.3f} ms/update")
    # a close-up: one sofa-sized box 1.2 m away fills about half the image
    close = [frame([((1.2, -1.0, 0.0), (2.2, 1.0, 0.8))], pose(0.02 * i, 0.01 * i, 0.01 * i)) for i in range(6)]
    ev, times = Evidence(EvidenceConfig()), []
    for i in range(repeats):
        obs, ids = close[i % len(close)]
        d = det(ids, 1, 0.7, 0.45)
        t0 = time.perf_counter()
        ev.update([d], obs, True)
        times.append((time.perf_counter() - t0) * 1e3)
    out["update_ms_closeup_1det"] = round(float(np.median(times)), 3)
    print(f"1 close-up detection ({int(d.mask.sum())} px): median {out['update_ms_closeup_1det']:.3f} ms/update")
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
