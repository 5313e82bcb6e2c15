"""Compile time is reported apart: the first run's kernels do not inflate its per-step figures."""

from __future__ import annotations

import numpy as np

from aecnav_cli.episode.compile_clock import compile_seconds
from aecnav_cli.bench.summary import summarize_records

from . import bench_fakes as F


def _fresh_kernel():
    """A numba function compiled on its first call (no disk cache: a new one every time)."""
    import numba

    @numba.njit(cache=False)
    def kernel(a):
        s = 0.0
        for i in range(a.shape[0]):
            s += a[i] * a[i]
        return s

    return kernel


def test_compile_clock_counts_a_real_compilation_and_not_a_second_call():
    kernel = _fresh_kernel()
    t0 = compile_seconds()
    kernel(np.ones(4))
    t1 = compile_seconds()
    kernel(np.ones(4))
    assert t1 - t0 > 0.0
    assert compile_seconds() == t1


class _CompilingAgent(F.FakeAgent):
    """The fake agent, compiling a new kernel in its first step, as the method does on a first run."""

    def step(self, obs):
        if self.n == 0:
            _fresh_kernel()(np.ones(3))
        return super().step(obs)


def test_an_episode_that_compiles_reports_it_inside_its_wall_and_method_time():
    from aecnav_cli.episode.runner import EpisodeRunner

    cfg = F.fake_config()
    with EpisodeRunner(cfg, registry=F.fake_registry(), agent_factory=_CompilingAgent) as runner:
        r = runner.run(runner.episodes()[0])
    assert r["error"] is None
    assert 0.0 < r["compile_method_s"] <= r["compile_s"] <= r["wall_s"]
    assert r["stage_ms"]["perception"]["sum"] >= 0.0  # raw stage figures keep the compile; the summary takes it out


def _record(eid, wall_s, compile_s, planning_sum_ms, steps=10):
    stage = {"median": 1.0, "p95": 2.0, "sum": planning_sum_ms, "n": steps}
    return {"episode_id": eid, "scene_id": "h0", "object_category": "chair", "success": True, "spl": 1.0,
            "soft_spl": 1.0, "steps": steps, "wall_s": wall_s, "compile_s": compile_s, "compile_method_s": compile_s,
            "stage_ms": {"planning": stage, "steps": steps}, "error": None}


def test_summary_takes_compile_time_out_of_the_per_episode_and_per_step_figures():
    cold = _record("a", wall_s=30.0, compile_s=28.0, planning_sum_ms=28_000.0 + 20.0)
    warm = _record("b", wall_s=2.0, compile_s=0.0, planning_sum_ms=20.0)
    s = summarize_records([cold, warm])
    assert s["compile_s"] == 28.0
    assert abs(s["s_per_episode"] - 2.0) < 1e-9  # (30 - 28 + 2) / 2
    assert abs(s["ms_per_step"] - 2.0) < 1e-9  # 40 ms of planning over 20 steps, the 28 s of compiling left out
    old = summarize_records([{k: v for k, v in warm.items() if not k.startswith("compile")}])
    assert old["compile_s"] == 0.0 and abs(old["s_per_episode"] - 2.0) < 1e-9  # results written before the field


def test_summary_table_and_report_name_the_compile_time(tmp_path):
    from rich.console import Console

    from aecnav_cli.bench import results as R
    from aecnav_cli.bench.benchmark import format_summary_table
    from aecnav_cli.bench.report import write_report

    recs = [_record("a", 30.0, 28.0, 28_020.0), _record("b", 2.0, 0.0, 20.0)]
    console = Console(width=120, record=True)
    console.print(format_summary_table(summarize_records(recs)))
    assert "compiling kernels" in console.export_text()
    for rec in recs:
        R.append_jsonl(tmp_path / R.EPISODES_FILE, rec)
    html = write_report(tmp_path).read_text()
    assert "compiling kernels" in html and "28.0" in html
