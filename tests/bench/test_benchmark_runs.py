"""run_benchmark with fake backends: resume, errors, summaries, determinism across worker counts."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.bench.summary import summarize
from aecnav_cli.episode.runner import CLOCK_FIELDS
from aecnav_cli.errors import AecnavError

from . import bench_fakes as F

TIMING = (*CLOCK_FIELDS, "traceback")


def _run(cfg, out, resume=False, **kw):
    return run_benchmark(cfg, out, resume=resume, registry=F.fake_registry(), runner_factory=F.make_runner, **kw)


def _lines(path):
    return [json.loads(x) for x in (path / R.EPISODES_FILE).read_text().splitlines()]


def _untimed(rec):
    return {k: v for k, v in rec.items() if k not in TIMING}


def test_resume_runs_only_the_missing_episodes(tmp_path):
    out = tmp_path / "run"
    _run(F.fake_config(episodes=3), out)
    assert [r["episode_id"] for r in _lines(out)] == ["ep000", "ep001", "ep002"]
    seen = []
    # fewer episodes than the folder's run is a different config: refuse ...
    with pytest.raises(AecnavError, match="run.episodes"):
        _run(F.fake_config(episodes=2), out, resume=True)
    # ... while the folder's own config resumes, and executor settings may change
    (out / R.EPISODES_FILE).write_text("\n".join(json.dumps(r) for r in _lines(out)[:1]) + "\n")
    _run(F.fake_config(episodes=3, workers=2), out, resume=True, progress=lambda d, t, r: seen.append((d, t, r and r["episode_id"])))
    ids = [r["episode_id"] for r in _lines(out)]
    assert ids[0] == "ep000" and sorted(ids) == ["ep000", "ep001", "ep002"]  # two workers: completion order
    assert seen[0] == (1, 3, None) and sorted(s[2] for s in seen[1:]) == ["ep001", "ep002"]


def test_resume_without_config_uses_the_folders_config(tmp_path):
    out = tmp_path / "run"
    _run(F.fake_config(episodes=4), out)
    lines = (out / R.EPISODES_FILE).read_text().splitlines()
    (out / R.EPISODES_FILE).write_text("\n".join(lines[:2]) + "\n")
    summary = _run(None, out, resume=True)
    assert summary["n_episodes"] == 4
    assert sorted(r["episode_id"] for r in _lines(out)) == ["ep000", "ep001", "ep002", "ep003"]


def test_a_finished_folder_is_not_overwritten_without_resume(tmp_path):
    out = tmp_path / "run"
    _run(F.fake_config(episodes=1), out)
    with pytest.raises(AecnavError, match="--resume"):
        _run(F.fake_config(episodes=1), out)


def test_resume_of_a_folder_without_a_run_fails_in_one_line(tmp_path):
    with pytest.raises(AecnavError, match="no config.yaml"):
        _run(F.fake_config(), tmp_path / "nothing", resume=True)


def test_written_summary_equals_the_one_recomputed_from_the_jsonl(tmp_path):
    out = tmp_path / "run"
    summary = _run(F.fake_config(), out)
    on_disk = json.loads((out / R.SUMMARY_FILE).read_text())
    assert on_disk == json.loads(R.to_json(summarize(out / R.EPISODES_FILE)))
    assert on_disk == json.loads(R.to_json(summary))
    recs = _lines(out)
    assert summary["n_episodes"] == len(recs) == 6
    assert summary["sr"] == pytest.approx(np.mean([r["success"] for r in recs]))
    assert summary["mean_steps"] == pytest.approx(np.mean([r["steps"] for r in recs]))
    assert sum(summary["failure_causes"].values()) == sum(not r["success"] for r in recs)
    assert set(summary["stages"]) == {"sensing", "perception", "evidence", "mapping", "planning", "scheduling"}


def test_an_episode_that_raises_is_recorded_and_the_run_goes_on(tmp_path):
    out = tmp_path / "run"
    summary = _run(F.fake_config(sim_fail_ids=["ep001"]), out)
    recs = {r["episode_id"]: r for r in _lines(out)}
    assert len(recs) == 6
    bad = recs["ep001"]
    assert bad["failure_cause"] == "error" and "boom in ep001" in bad["error"]
    assert "Traceback" in bad["traceback"] and "RuntimeError" in bad["traceback"]
    assert all(recs[k]["error"] is None for k in recs if k != "ep001")
    assert summary["n_errors"] == 1 and summary["failure_causes"]["error"] == 1


def test_results_are_the_same_for_one_and_two_workers(tmp_path):
    _run(F.fake_config(sim_n_episodes=8), tmp_path / "w1")
    _run(F.fake_config(sim_n_episodes=8, workers=2), tmp_path / "w2")
    one = {r["episode_id"]: _untimed(r) for r in _lines(tmp_path / "w1")}
    two = {r["episode_id"]: _untimed(r) for r in _lines(tmp_path / "w2")}
    assert one == two and len(one) == 8
    assert len({r["seed"] for r in one.values()}) == 8
    assert len({(r["steps"], r["distance_to_goal"]) for r in one.values()}) > 1  # the episodes do differ


def test_changing_the_run_seed_changes_the_episodes(tmp_path):
    _run(F.fake_config(seed=0), tmp_path / "s0")
    _run(F.fake_config(seed=1), tmp_path / "s1")
    a = [(r["seed"], r["steps"]) for r in _lines(tmp_path / "s0")]
    b = [(r["seed"], r["steps"]) for r in _lines(tmp_path / "s1")]
    assert a != b


def test_record_frames_writes_the_documented_npz(tmp_path):
    out = tmp_path / "run"
    _run(F.fake_config(episodes=1), out, record_frames=tmp_path / "frames.npz")
    rec = _lines(out)[0]
    with np.load(tmp_path / "frames.npz") as z:
        n = rec["steps"]
        assert z["depth"].shape == (n, F.H, F.W) and z["depth"].dtype == np.float32
        assert z["pose"].shape == (n, 4, 4) and z["rgb"].shape == (n, F.H, F.W, 3) and z["rgb"].dtype == np.uint8
        assert z["scene_score"].shape == (n,) and np.isfinite(z["scene_score"]).all()
        assert float(z["fx"]) > 0 and int(z["width"]) == F.W
        assert str(z["object_category"]) == rec["object_category"]


def test_record_frames_to_one_file_refuses_several_episodes(tmp_path):
    with pytest.raises(AecnavError, match="one episode"):
        _run(F.fake_config(episodes=3), tmp_path / "run", record_frames=tmp_path / "frames.npz")


def test_workers_that_cannot_build_their_backends_fail_the_run_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(F, "_LISTING_ONLY", True)  # the parent lists; the spawned workers fail to build
    with pytest.raises(AecnavError, match="weights missing") as info:
        _run(F.fake_config(sim_broken=True, workers=2), tmp_path / "run")
    assert "\n" not in str(info.value)
    assert not (tmp_path / "run" / R.EPISODES_FILE).exists()  # nothing recorded as a result


def test_record_frames_to_a_folder_writes_one_file_per_episode_from_worker_processes(tmp_path):
    _run(F.fake_config(episodes=3, workers=2), tmp_path / "run", record_frames=tmp_path / "frames")
    steps = {r["episode_id"]: r["steps"] for r in _lines(tmp_path / "run")}
    for eid, n in steps.items():
        with np.load(tmp_path / "frames" / f"{eid}.npz") as z:
            assert z["depth"].shape[0] == n and str(z["episode_id"]) == eid


def test_resume_with_more_episodes_extends_the_run_and_matches_a_fresh_long_run(tmp_path):
    _run(F.fake_config(episodes=2), tmp_path / "short")
    _run(F.fake_config(episodes=5), tmp_path / "short", resume=True)
    _run(F.fake_config(episodes=5), tmp_path / "long")
    short = {r["episode_id"]: _untimed(r) for r in _lines(tmp_path / "short")}
    assert short == {r["episode_id"]: _untimed(r) for r in _lines(tmp_path / "long")} and len(short) == 5
    assert R.read_config_data(tmp_path / "short")["run"]["episodes"] == 5
    with pytest.raises(AecnavError, match="nav.control.max_steps"):
        _run(F.fake_config(episodes=6, max_steps=7), tmp_path / "short", resume=True)
