"""The rerun view: .rrd recordings written by `aecnav run --rrd` / `replay --rrd`, read back with rerun's own reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.signals import as_foreground
from tests.viz.viz_fakes import GOAL_CELL, REJECTED_CELL, cell_centre_xy, record_episode

rr = pytest.importorskip("rerun", reason="rerun-sdk is not installed (pip install 'aecnav[viz]')")
from rerun.chunk import RrdReader  # noqa: E402

from aecnav_cli.viz import palette as P  # noqa: E402
from aecnav_cli.viz.rerun_view import RerunSink, RerunTarget, make_target, replay_to_rerun  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "default.yaml"
BASE = {"/camera/view", "/camera/depth", "/world/camera", "/world/camera/image", "/world/points", "/world/trajectory",
        "/map/occupancy", "/value_map/value", "/map/agent", "/map/trajectory", "/gate/tau_gate", "/events",
        "/timings/sensing", "/timings/perception"}
PLANNING = {"/world/frontiers", "/map/frontiers", "/world/plan", "/map/plan", "/world/frontier_path",
            "/frontier/utility", "/frontier/semantic", "/frontier/info_gain", "/frontier/cost_m",
            "/world/clusters", "/map/clusters", "/belief/cluster_0", "/belief/cluster_1", "/world/goals"}


def chunks(path: Path) -> list:
    """The chunks of the .rrd's first recording (streamed: the files have no footer to index them)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer/manifest": expected, see rerun_view.RerunTarget.open
        return RrdReader(path).stream().to_chunks()


def rows(path: Path, entity: str) -> list[dict]:
    """Every logged row of ``entity`` in the .rrd's first recording: {column: value} with the step."""
    out = []
    for chunk in chunks(path):
        if chunk.entity_path != entity:
            continue
        rb = chunk.to_record_batch()
        cols = {name: rb.column(name).to_pylist() for name in rb.schema.names if name not in ("log_time", "rerun.controls.RowId")}
        out += [{k: v[i] for k, v in cols.items()} for i in range(chunk.num_rows)]
    return sorted(out, key=lambda r: -1 if r.get("step") is None else r["step"])  # static rows first


def entities(path: Path) -> set[str]:
    return {c.entity_path for c in chunks(path)}


def fake_rrd(tmp_path: Path, n_steps: int = 3, record_dir: Path | None = None) -> Path:
    target = RerunTarget(rrd=tmp_path / "ep.rrd")
    inner = None
    if record_dir is not None:
        from aecnav_cli.viz.recorder import EpisodeRecorder

        inner = EpisodeRecorder(record_dir, "ep", video=False)
    sink = RerunSink(target, "ep", inner)
    record_episode(sink, n_steps)
    paths = sink.close()
    assert paths["rrd"] == tmp_path / "ep.rrd"
    return paths["rrd"]


def test_rrd_holds_every_documented_entity_of_a_step(tmp_path):
    path = fake_rrd(tmp_path)
    missing = (BASE | PLANNING) - entities(path)
    assert not missing, f"not in the recording: {sorted(missing)}"
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        recs = RrdReader(path).recordings()
    assert len(recs) == 1 and recs[0].application_id == "aecnav"
    assert [r["step"] for r in rows(path, "/events")] == [0, 1, 2]


def test_cluster_boxes_carry_belief_colour_and_log_odds(tmp_path):
    path = fake_rrd(tmp_path)
    last = rows(path, "/world/clusters")[-1]
    labels = last["Boxes3D:labels"]
    assert labels[0].startswith("#0 L=+2.00") and labels[1].startswith("#1 L=-2.00")
    goal, rejected = (np.array(P.STATUS[s]) for s in ("goal", "rejected"))
    colours = [np.array([(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255]) for c in last["Boxes3D:colors"]]
    assert (colours[0] == goal).all() and (colours[1] == rejected).all()
    # Each box is centred on its cluster's points, over the cluster's map cell.
    centres = np.array(last["Boxes3D:centers"])
    assert np.allclose(centres[0, :2], cell_centre_xy(GOAL_CELL), atol=1e-3)
    assert np.allclose(centres[1, :2], cell_centre_xy(REJECTED_CELL), atol=1e-3)
    assert np.allclose(centres[:, 2], 0.5, atol=0.02)
    belief = [r["Scalars:scalars"][0] for r in rows(path, "/belief/cluster_1")]
    assert belief == [-2.0, -2.0, -2.0]


def test_frontier_labels_name_the_utility_terms(tmp_path):
    path = fake_rrd(tmp_path)
    labels = rows(path, "/world/frontiers")[-1]["Points3D:labels"]
    assert labels == ["U=0.70 S=0.30 G=120 d=1.8m (chosen)"]
    assert [r["Scalars:scalars"][0] for r in rows(path, "/frontier/info_gain")] == [120.0] * 3


def test_stage_timings_are_scalar_series_on_the_step_timeline(tmp_path):
    path = fake_rrd(tmp_path)
    perception = rows(path, "/timings/perception")
    assert [r["step"] for r in perception] == [0, 1, 2]
    assert [r["Scalars:scalars"][0] for r in perception] == pytest.approx([12.5, 13.5, 14.5])


def test_point_cloud_is_the_depth_back_projected_into_the_world(tmp_path):
    path = fake_rrd(tmp_path, n_steps=1)
    pts = np.asarray(rows(path, "/world/points")[0]["Points3D:positions"], np.float64)
    # The fake camera stands at (0, 0, 0.88) looking along +x with every depth 2 m.
    assert len(pts) > 100
    assert np.allclose(pts[:, 0], 2.0, atol=1e-4)
    assert abs(np.median(pts[:, 1])) < 0.1 and abs(np.median(pts[:, 2]) - 0.88) < 0.1


def test_replay_of_a_step_log_writes_the_same_entities(tmp_path):
    from aecnav_cli.viz.recorder import EpisodeRecorder

    rec = EpisodeRecorder(tmp_path / "rec", "ep", video=False)
    record_episode(rec, 3)
    log = rec.close()["log"]
    out = replay_to_rerun(log, RerunTarget(rrd=tmp_path / "replay.rrd"))
    assert out == tmp_path / "replay.rrd"
    missing = (BASE | PLANNING) - entities(out)
    assert not missing, sorted(missing)
    assert [r["step"] for r in rows(out, "/events")] == [0, 1, 2]


def test_sink_with_the_runs_recorder_also_writes_the_step_log(tmp_path):
    from aecnav_cli.viz import steplog as S

    fake_rrd(tmp_path, 2, record_dir=tmp_path / "rec")
    assert [ln["step"] for ln in S.read_lines(tmp_path / "rec" / "ep")] == [0, 1]


def test_an_older_log_without_depth_or_pose_still_replays(tmp_path):
    import json

    from aecnav_cli.viz.recorder import EpisodeRecorder

    rec = EpisodeRecorder(tmp_path / "rec", "ep", video=False)
    record_episode(rec, 2)
    log = rec.close()["log"]
    lines = [json.loads(x) for x in (log / "steps.jsonl").read_text().splitlines()]
    for ln in lines:  # strip what version-1 logs before the 3-D view did not have
        ln["pose"].pop("T")
        for c in ln["clusters"]:
            c.pop("bbox")
    (log / "steps.jsonl").write_text("".join(json.dumps(ln) + "\n" for ln in lines))
    for npz in (log / "arrays").glob("*.npz"):
        with np.load(npz) as z:
            kept = {k: z[k] for k in z.files if k != "depth_mm"}
        np.savez_compressed(npz, **kept)
    out = replay_to_rerun(log, RerunTarget(rrd=tmp_path / "old.rrd"))
    got = entities(out)
    assert {"/world/clusters", "/map/occupancy", "/camera/view"} <= got
    assert "/camera/depth" not in got and "/world/camera" not in got


def test_bad_rrd_paths_and_viewers_are_one_line_errors(tmp_path):
    from aecnav_cli.errors import AecnavError

    with pytest.raises(AecnavError, match="holds one episode, this run has 3"):
        make_target(None, tmp_path / "x.rrd", n_episodes=3)
    (tmp_path / "file").write_text("x")
    with pytest.raises(AecnavError, match="not a folder"):
        make_target(None, tmp_path / "file", n_episodes=3)
    with pytest.raises(AecnavError, match="--view rerun"):
        make_target("open3d", None)


def test_missing_rerun_is_a_one_line_error_with_the_install_command(monkeypatch):
    import builtins

    from aecnav_cli.errors import AecnavError
    from aecnav_cli.viz import rerun_view

    real = builtins.__import__

    def no_rerun(name, *a, **k):
        if name == "rerun" or name.startswith("rerun."):
            raise ImportError("No module named 'rerun'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_rerun)
    with pytest.raises(AecnavError, match=r"pip install 'aecnav\[viz\]'"):
        rerun_view.make_target(None, Path("x.rrd"), n_episodes=1)


def test_aecnav_run_rrd_writes_a_recording_of_the_episode(tmp_path):
    """The real loop (procedural world, oracle perception, the agent) through the CLI, tiny and short."""
    from typer.testing import CliRunner

    from aecnav_cli.commands.cli import app

    rrd = tmp_path / "ep.rrd"
    res = CliRunner().invoke(app, ["run", "-c", str(CONFIG), "-n", "1", "--out", str(tmp_path / "run"), "--rrd", str(rrd),
                                   "--set", "sim.width=64", "--set", "sim.height=48", "--set", "nav.control.max_steps=6"])
    assert res.exit_code == 0, res.output
    assert "recordings:" in res.output and str(rrd) in res.output.replace("\n", "")
    missing = BASE - entities(rrd)
    assert not missing, sorted(missing)
    steps = [r["step"] for r in rows(rrd, "/events")]
    assert steps == list(range(len(steps))) and 1 <= len(steps) <= 6
    assert not list(tmp_path.glob(".*.tmp")), "the temp file was left behind"


def _rerun_executable() -> str | None:
    import importlib.util
    import shutil

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        exe = Path(spec.origin).parent / "rerun"
        if exe.is_file():
            return str(exe)
    return shutil.which("rerun")


@pytest.mark.slow
def test_view_rerun_streams_to_a_viewer_on_loopback(tmp_path, monkeypatch):
    """A real rerun process stands in for the viewer window: ``rerun --save`` listens on 127.0.0.1 and
    writes what it receives, which is read back here (no display needed).

    Slow job: it depends on a second process's timing, and once in a loaded full run the viewer saved
    almost nothing of the stream; the default suite keeps the ``--rrd`` file test of the same entities."""
    import signal
    import socket
    import subprocess
    import time

    from aecnav_cli.viz import rerun_view as RV
    from aecnav_cli.viz.recorder import EpisodeRecorder

    exe = _rerun_executable()
    if exe is None:
        pytest.skip("the rerun executable (rerun-sdk's viewer) is not installed")
    rec = EpisodeRecorder(tmp_path / "rec", "ep", video=False)
    record_episode(rec, 3)
    log = rec.close()["log"]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    saved = tmp_path / "received.rrd"
    proc = subprocess.Popen([exe, "--port", str(port), "--bind", "127.0.0.1", "--save", str(saved)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=as_foreground)
    try:
        deadline = time.monotonic() + 30
        while not RV._listening(port):
            assert proc.poll() is None and time.monotonic() < deadline, "rerun --save did not start listening"
            time.sleep(0.1)
        monkeypatch.setenv("AECNAV_RERUN_PORT", str(port))
        monkeypatch.setattr(rr, "spawn", lambda *a, **k: pytest.fail("a listening viewer must be reused, not spawned"))
        target = RV.make_target("rerun", None)
        assert target.url == f"rerun+http://127.0.0.1:{port}/proxy"
        assert RV.replay_to_rerun(log, target) is None  # nothing written here: it went to the viewer
        # close() waited until the stream was sent; the viewer writes its file as it stops
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    got = entities(saved)
    assert (BASE | PLANNING) - got == set(), sorted((BASE | PLANNING) - got)


def test_view_rerun_without_a_display_or_viewer_is_a_one_line_error(monkeypatch):
    import socket
    import sys

    from aecnav_cli.errors import AecnavError

    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is for Linux")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free, so nothing listens there
    monkeypatch.setenv("AECNAV_RERUN_PORT", str(port))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(AecnavError, match="no display") as exc:
        make_target("rerun", None)
    assert "\n" not in str(exc.value) and "--rrd" in str(exc.value)
    monkeypatch.setenv("AECNAV_RERUN_PORT", "http")
    with pytest.raises(AecnavError, match="not a port"):
        make_target("rerun", None)


def test_results_line_names_the_recordings_that_exist(tmp_path):
    from aecnav_cli.viz.rerun_view import recordings_note

    assert recordings_note(tmp_path, None) == ""
    assert recordings_note(tmp_path, tmp_path / "none.rrd") == ""
    (tmp_path / "recordings" / "ep").mkdir(parents=True)
    (tmp_path / "rrds").mkdir()
    (tmp_path / "rrds" / "ep.rrd").write_bytes(b"x")
    note = recordings_note(tmp_path, tmp_path / "rrds")
    assert note.startswith(", recordings: ") and f"aecnav replay {tmp_path}/recordings/<episode>" in note
    assert f"{tmp_path}/rrds/<episode>.rrd" in note


def test_occupancy_map_is_a_labelled_segmentation_north_up(tmp_path):
    path = fake_rrd(tmp_path)
    last = rows(path, "/map/occupancy")[-1]
    fmt = last["SegmentationImage:format"][0]
    img = np.asarray(last["SegmentationImage:buffer"][0], np.uint8).reshape(fmt["height"], fmt["width"])
    # The crop is cells 20..79 both ways (explored 30..69 plus the 10-cell margin); the wall is row 40,
    # cols 45..54, so north up it is image row 79 - 40 = 39, image cols 25..34.
    assert img.shape == (60, 60)
    assert sorted(zip(*np.nonzero(img == 2))) == [(39, c) for c in range(25, 35)]
    assert (img == 1).sum() == 40 * 40 - 10 and (img == 0).sum() == 60 * 60 - 40 * 40
    context = [r["AnnotationContext:context"][0] for r in rows(path, "/map/occupancy") if "AnnotationContext:context" in r]
    labels = [c["class_description"]["info"]["label"] for c in context[0]]
    assert labels == ["unknown", "explored", "obstacle"]


def test_saved_rrd_passes_reruns_verify_and_its_indexed_reader(tmp_path):
    """The footer the episode's end adds is what `rerun rrd verify` and RrdReader(...).store() need."""
    import subprocess

    from aecnav_cli.viz.rerun_view import rerun_cli

    path = fake_rrd(tmp_path)
    cmd = rerun_cli()
    assert cmd is not None, "rerun-sdk ships its command-line tool"
    done = subprocess.run([*cmd, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    RrdReader(path).store()  # raised "Missing RRD footer" on the streamed file


def test_rrd_without_reruns_cli_stays_as_streamed_and_says_so(tmp_path, monkeypatch, capsys):
    from aecnav_cli.viz import rerun_view

    monkeypatch.setattr(rerun_view, "rerun_cli", lambda: None)
    path = fake_rrd(tmp_path)
    assert path.is_file() and "saved without rerun's footer" in capsys.readouterr().err
    assert BASE <= entities(path)  # still a whole recording, read by streaming
