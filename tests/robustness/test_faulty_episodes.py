"""An exception, a hang, a segfault or NaN encoder output in one episode costs that episode only."""

from __future__ import annotations

import json

import pytest

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import errors_message, run_benchmark
from aecnav_cli.episode.runner import CLOCK_FIELDS, episode_seed

from . import faults

TIMING = (*CLOCK_FIELDS, "traceback")
FAULTY = "ep001"
HANG_TIMEOUT_S = 3.0  # fake episodes take milliseconds; generous against a loaded machine
# fault -> (the config's keyword arguments, failure_cause, what the error must say)
CASES = {
    "raise": ({"fault": "raise"}, "error", "injected fault in ep001"),
    "hang": ({"fault": "hang", "episode_timeout_s": HANG_TIMEOUT_S}, "timeout", "run.episode_timeout_s=3"),
    "segfault": ({"fault": "segfault"}, "crashed", "SIGSEGV"),
    "nan": ({"nan_seed": episode_seed(0, FAULTY)}, "error", "FaultyEncoder: scene_score=nan is not a finite number"),
}


def _run(cfg, out, **kw):
    return run_benchmark(cfg, out, resume=False, registry=faults.faulty_registry(), runner_factory=faults.make_runner, **kw)


def _records(out) -> dict[str, dict]:
    lines = (out / R.EPISODES_FILE).read_text().splitlines()
    return {r["episode_id"]: r for r in map(json.loads, lines)}


def _untimed(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if k not in TIMING}


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("undisturbed") / "run"
    summary = _run(faults.faulty_config(), out)
    assert summary["n_errors"] == 0
    return {k: _untimed(v) for k, v in _records(out).items()}


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("fault", sorted(CASES))
def test_a_faulty_episode_is_recorded_with_its_cause_and_every_other_episode_is_unchanged(
        tmp_path, undisturbed, fault, workers):
    kwargs, cause, says = CASES[fault]
    out = tmp_path / "run"
    summary = _run(faults.faulty_config(workers=workers, **kwargs), out)
    recs = _records(out)
    assert sorted(recs) == sorted(undisturbed) and len(recs) == 4  # the run finished: every episode once
    bad = recs.pop(FAULTY)
    assert bad["failure_cause"] == cause and says in bad["error"], bad["error"]
    assert {k: _untimed(v) for k, v in recs.items()} == {k: v for k, v in undisturbed.items() if k != FAULTY}
    assert summary["n_errors"] == 1 and summary["failure_causes"][cause] == 1
    assert json.loads((out / R.SUMMARY_FILE).read_text())["n_errors"] == 1
    message = errors_message(out, summary)
    assert "\n" not in message and FAULTY in message and "--retry-errors" in message
    if fault == "segfault":
        assert bad["signal"] == "SIGSEGV"


def test_retry_errors_reruns_only_the_failed_episode_and_its_new_line_wins(tmp_path, undisturbed):
    out = tmp_path / "run"
    _run(faults.faulty_config(fault="raise"), out)
    # the cause fixed: the folder's config is edited back to a healthy world
    stored = R.read_config_data(out)
    stored["sim"]["fault"] = "none"
    (out / R.CONFIG_FILE).write_text(json.dumps(stored))
    summary = run_benchmark(None, out, resume=True, retry_errors=True,
                            registry=faults.faulty_registry(), runner_factory=faults.make_runner)
    lines = [json.loads(x) for x in (out / R.EPISODES_FILE).read_text().splitlines()]
    assert [r["episode_id"] for r in lines].count(FAULTY) == 2 and len(lines) == 5  # appended, nothing rewritten
    assert summary["n_episodes"] == 4 and summary["n_errors"] == 0
    assert {k: _untimed(v) for k, v in _records(out).items()} == undisturbed
