"""The summary of a run, computed from its EpisodeResults alone (so always recomputable from the jsonl)."""

from __future__ import annotations

import statistics
from collections import Counter
from pathlib import Path
from typing import Any

from aecnav_cli.episode.runner import STAGES
from aecnav_cli.bench.results import EPISODES_FILE, SUMMARY_FILE, atomic_write_text, read_episodes, to_json

# --------------------------------------------------------------------------------------------


def _mean(values: list[float]) -> float | None:
    values = [v for v in values if v is not None]
    return float(sum(values) / len(values)) if values else None


def _median(values: list[float]) -> float | None:
    values = [v for v in values if v is not None]
    return float(statistics.median(values)) if values else None


def _path_score(record: dict, key: str) -> float | None:
    """SPL or soft SPL of one episode: an error scores 0, a world that reports none (a real robot) is unknown."""
    if record.get("error"):
        return 0.0
    value = record.get(key)
    return None if value is None else float(value)


def first_sighting(records: list[dict]) -> dict[str, float | None]:
    """Steps to the first sighting of the goal (the world's ``first_sighting_step``) over finished episodes.

    ``first_sighting_median`` / ``first_sighting_mean``: over the episodes that sighted it;
    ``never_sighted``: the share of episodes whose world reported the metric and that never did.
    All None when no world reported it.
    """
    rep = [r for r in records if not r.get("error") and "first_sighting_step" in r]
    seen = [float(r["first_sighting_step"]) for r in rep if r["first_sighting_step"] is not None]
    return {
        "first_sighting_median": _median(seen),
        "first_sighting_mean": _mean(seen),
        "never_sighted": (len(rep) - len(seen)) / len(rep) if rep else None,
    }


def summarize_records(records: list[dict]) -> dict[str, Any]:
    """The summary of a list of EpisodeResults (order-independent).

    Success metrics (``sr``, ``spl``, ``soft_spl``) are over all episodes, an error counting as a
    failure (``spl`` and ``soft_spl`` skip the episodes whose world reports none, and are None when none does); ``dtg_m``, ``mean_steps``, ``mean_path_length_m``, ``s_per_episode`` over the episodes
    that finished. Per stage: ``median_ms`` and ``p95_ms`` are the medians over episodes of each
    episode's median and 95th percentile (the typical episode), ``mean_ms`` the exact mean per step.
    ``ms_per_step`` is the method's decision time per step (every stage but sensing), the paper's s/step.
    ``compile_s``: the seconds numba spent compiling kernels in these episodes (a first run on a
    machine, before the kernel cache exists); ``s_per_episode`` and ``ms_per_step`` leave it out, the
    per-stage figures do not (their medians hardly move: it falls in a few steps).
    ``first_sighting_*`` and ``never_sighted``: see :func:`first_sighting`. ``n_houses``: distinct scene ids
    (episodes of one house are not independent: the unit of the house-clustered intervals).
    """
    recs = sorted(records, key=lambda r: str(r["episode_id"]))
    ok = [r for r in recs if not r.get("error")]
    n = len(recs)
    order = {name: i for i, name in enumerate(STAGES)}
    stage_names = sorted({k for r in ok for k, v in (r.get("stage_ms") or {}).items() if isinstance(v, dict)},
                         key=lambda k: (order.get(k, len(order)), k))
    stages: dict[str, dict[str, float | None]] = {}
    total_steps = sum(int((r.get("stage_ms") or {}).get("steps", r.get("steps") or 0)) for r in ok)
    for name in stage_names:
        per = [r["stage_ms"][name] for r in ok if isinstance((r.get("stage_ms") or {}).get(name), dict)]
        total = sum(p.get("sum", 0.0) for p in per)
        calls = sum(p.get("n", 0) for p in per)
        stages[name] = {
            "median_ms": _median([p.get("median") for p in per if p.get("n", 1)]),
            "p95_ms": _median([p.get("p95") for p in per if p.get("n", 1)]),
            "mean_ms": total / calls if calls else None,
            "ms_per_step": total / total_steps if total_steps else None,
        }
    method_ms = [v["ms_per_step"] for k, v in stages.items() if k != "sensing" and v["ms_per_step"] is not None]
    compile_s = sum(float(r.get("compile_s") or 0.0) for r in ok)
    compile_method_ms = 1e3 * sum(float(r.get("compile_method_s") or 0.0) for r in ok)
    ms_per_step = sum(method_ms) if method_ms else None
    if ms_per_step is not None and total_steps:
        ms_per_step = max(0.0, ms_per_step - compile_method_ms / total_steps)
    calls = sum(int(r.get("gate_calls") or 0) for r in ok)
    skips = sum(int(r.get("gate_skips") or 0) for r in ok)
    causes = Counter(r.get("failure_cause") or "unknown" for r in recs if not r.get("success"))
    per_cat: dict[str, dict[str, Any]] = {}
    for cat in sorted({r["object_category"] for r in recs}):
        rc = [r for r in recs if r["object_category"] == cat]
        per_cat[cat] = {
            "n": len(rc),
            "sr": _mean([float(bool(r.get("success"))) for r in rc]),
            "spl": _mean([float(r.get("spl") or 0.0) for r in rc]),
        }
    return {
        "n_episodes": n,
        "n_errors": n - len(ok),
        "n_houses": len({str(r.get("scene_id")) for r in recs}),
        "sr": _mean([float(bool(r.get("success"))) for r in recs]),
        "spl": _mean([_path_score(r, "spl") for r in recs]),
        "soft_spl": _mean([_path_score(r, "soft_spl") for r in recs]),
        "dtg_m": _mean([r.get("distance_to_goal") for r in ok]),
        "mean_steps": _mean([r.get("steps") for r in ok]),
        "mean_path_length_m": _mean([r.get("path_length") for r in ok]),
        "s_per_episode": _mean([None if r.get("wall_s") is None else float(r["wall_s"]) - float(r.get("compile_s") or 0.0)
                                for r in ok]),
        "compile_s": compile_s,
        **first_sighting(recs),
        "ms_per_step": ms_per_step,
        "stages": stages,
        "gate_calls": calls,
        "gate_skips": skips,
        "gate_skip_rate": skips / calls if calls else None,
        "failure_causes": dict(sorted(causes.items())),
        "per_category": per_cat,
    }


def summarize(jsonl_path: Path) -> dict[str, Any]:
    """The summary of the episodes recorded in a jsonl file (see :func:`summarize_records`)."""
    return summarize_records(read_episodes(Path(jsonl_path)))


def write_summary(result_dir: Path) -> dict[str, Any]:
    """Recompute ``summary.json`` from ``episodes.jsonl`` and write it atomically."""
    summary = summarize(Path(result_dir) / EPISODES_FILE)
    atomic_write_text(Path(result_dir) / SUMMARY_FILE, to_json(summary, indent=2) + "\n")
    return summary
