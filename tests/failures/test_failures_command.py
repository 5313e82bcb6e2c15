"""``aecnav failures DIR`` and the report's failure section: output, exit codes, old folders, bad input."""

from __future__ import annotations

import json
import sys

import pytest

from aecnav_cli.bench import results as R
from aecnav_cli.bench.failures import analyse


def _cli(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    from aecnav_cli.commands.cli import main

    monkeypatch.setattr(sys, "argv", ["aecnav", *args])
    with pytest.raises(SystemExit) as exc:
        main()
    out = capsys.readouterr()
    return int(exc.value.code or 0), out.out, out.err


def test_failures_prints_a_verdict_per_failed_episode_grouped_by_cause(forced_results, monkeypatch, capsys):
    code, out, err = _cli(monkeypatch, capsys, "failures", str(forced_results["dir"]))
    assert code == 0, err
    stuck, distractor = forced_results["stuck"], forced_results["distractor"]
    assert "2 of 2 episodes failed" in out
    assert out.index("stopped_at_distractor (1)") < out.index("stuck (1)")  # the report's cause order
    stuck_line = next(x for x in out.splitlines() if x.strip().startswith(stuck["episode_id"] + " ["))
    assert "stuck at the goal:" in stuck_line and f"for {stuck['steps']} steps" in stuck_line
    assert stuck['object_category'] in stuck_line and ", the goal)" in stuck_line
    cat = distractor["diagnostics"]["committed"]["category"]
    dline = next(x for x in out.splitlines() if x.strip().startswith(distractor["episode_id"] + " ["))
    assert "stopped at a look-alike" in dline and cat in dline
    # the near-goal check lists the stuck episode (it ended on a view point) and says why failing it is right
    tail = out[out.index("failed within 0.25 m"):]
    assert "failed within 0.25 m of a goal view point: 1" in tail and stuck["episode_id"] in tail
    assert "never called STOP" in tail


def test_failures_json_is_plain_data_with_the_same_verdicts(forced_results, monkeypatch, capsys):
    code, out, _ = _cli(monkeypatch, capsys, "failures", str(forced_results["dir"]), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["n_failed"] == 2 and data["missing_diagnostics"] == 0
    kinds = {f["episode_id"]: f["kind"] for items in data["by_cause"].values() for f in items}
    assert kinds[forced_results["stuck"]["episode_id"]] == "stuck_at_goal"
    assert kinds[forced_results["distractor"]["episode_id"]] == "stop_at_lookalike"
    assert [n["episode_id"] for n in data["near_goal"]] == [forced_results["stuck"]["episode_id"]]
    assert data["near_goal"][0]["right"] is True and data["success_distance_m"] == pytest.approx(0.1)


def test_an_old_folder_without_diagnostics_still_reports_and_says_what_is_missing(forced_results, tmp_path, monkeypatch, capsys):
    old = tmp_path / "old"
    old.mkdir()
    for key in ("stuck", "distractor"):
        rec = {k: v for k, v in forced_results[key].items() if k != "diagnostics"}
        R.append_jsonl(old / R.EPISODES_FILE, rec)
    code, out, err = _cli(monkeypatch, capsys, "failures", str(old))
    assert code == 0, err
    assert "note: 2 failed episodes carry no diagnostics" in out
    assert out.count("[no diagnostics]") == 2
    assert "unexplained: the result has no diagnostics" in out  # the near-goal stuck episode cannot be explained
    report = analyse(old)
    assert report["near_goal"][0]["right"] is None


def test_a_missing_folder_and_a_folder_that_is_not_a_results_folder_are_one_line_errors(tmp_path, monkeypatch, capsys):
    code, out, err = _cli(monkeypatch, capsys, "failures", str(tmp_path / "nowhere"))
    assert code == 2 and out == ""
    assert err.strip().count("\n") == 0 and "no such results folder" in err
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "a.txt").write_text("hello")
    code, out, err = _cli(monkeypatch, capsys, "failures", str(tmp_path / "notes"))
    assert code == 2 and "not a results folder (no episodes.jsonl)" in err and err.strip().count("\n") == 0


def test_a_run_without_failures_says_so(forced_results, tmp_path, monkeypatch, capsys):
    ok = tmp_path / "ok"
    ok.mkdir()
    R.append_jsonl(ok / R.EPISODES_FILE, {**forced_results["stuck"], "success": True, "failure_cause": None})
    code, out, _ = _cli(monkeypatch, capsys, "failures", str(ok))
    assert code == 0 and "0 of 1 episodes failed" in out and "failed within 0.25 m of a goal view point: 0" in out


def test_report_html_has_the_failure_section_with_frames_of_the_recorded_episode(forced_results):
    from aecnav_cli.bench.report import write_report

    page = write_report(forced_results["dir"]).read_text()
    assert "Why each failure failed" in page and "Failed within 0.25 m of a goal view point: 1" in page
    sec = page[page.index("Why each failure failed"):]
    d_id = forced_results["distractor"]["episode_id"]
    assert "stopped at a look-alike" in sec
    after = sec[sec.index(d_id + "</strong>"):]
    last_step = forced_results["distractor"]["diagnostics"]["final"]["step"]
    assert f"last frame, step {last_step}" in after and "data:image/jpeg;base64," in after
    s_id = forced_results["stuck"]["episode_id"]  # not recorded: its verdict without frames
    stuck_part = sec[sec.index(s_id + "</strong>"):]
    assert "stuck at the goal" in stuck_part and "data:image/jpeg" not in stuck_part.split("<h3>")[0]
