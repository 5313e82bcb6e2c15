"""``aecnav datasets inspect`` on datasets in the official layouts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from aecnav_cli.commands.cli import app
from aecnav_cli.datasets import read_objectnav
from tests.datasets import official

REPO = Path(__file__).resolve().parents[2]


def inspect(*args: str):
    return CliRunner().invoke(app, ["datasets", "inspect", *map(str, args)])


def test_reports_splits_scenes_categories_and_counts(tmp_path):
    official.write_hm3d_v2(tmp_path, split="val", per_scene=3)
    official.write_hm3d_v2(tmp_path, split="train", per_scene=2)
    ids = {e.scene_id for e in read_objectnav(tmp_path / "data/datasets/objectnav/hm3d/v2/val/val.json.gz").episodes}
    ids |= {e.scene_id for e in read_objectnav(tmp_path / "data/datasets/objectnav/hm3d/v2/train/train.json.gz").episodes}
    official.touch_scenes(tmp_path, ids)
    res = inspect(tmp_path / "data/datasets/objectnav/hm3d/v2", "--json")
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    splits = {s["split"]: s for s in data["splits"]}
    assert set(splits) == {"train", "val"}
    assert splits["val"]["episodes"] == 6 and splits["train"]["episodes"] == 4
    assert splits["val"]["shards"] == 2 and len(splits["val"]["scenes"]) == 2
    assert splits["val"]["categories"] == {"chair": 4, "bed": 2}
    assert data["missing_scene_files"] == 0 and data["scenes_dir"].endswith("data/scene_datasets")
    only = json.loads(inspect(tmp_path / "data/datasets/objectnav/hm3d/v2", "--split", "val", "--json").output)
    assert [s["split"] for s in only["splits"]] == ["val"]
    assert "no split 'test'" in str(inspect(tmp_path / "data/datasets/objectnav/hm3d/v2", "--split", "test").exception)
    table = inspect(tmp_path / "data/datasets/objectnav/hm3d/v2")
    assert table.exit_code == 0 and "chair 4, bed 2" in table.output and "looked for under" in table.output


def test_flags_a_missing_scene_file_and_exits_1(tmp_path):
    shell = official.write_mp3d(tmp_path)
    ids = sorted({e.scene_id for e in read_objectnav(shell).episodes})
    official.touch_scenes(tmp_path, ids, skip=1)
    res = inspect(shell)
    assert res.exit_code == 1
    assert f"missing val: {ids[1]}" in " ".join(res.output.split())
    data = json.loads(inspect(shell, "--json").output)
    assert [m["scene_id"] for m in data["splits"][0]["missing_scenes"]] == [ids[1]]


def test_ovon_children_and_an_explicit_scenes_dir(tmp_path):
    shell = official.write_ovon(tmp_path / "elsewhere")
    res = inspect(shell, "--json")  # under data/datasets, so scenes are looked for beside it: none exist
    assert res.exit_code == 1 and json.loads(res.output)["splits"][0]["episodes_with_children"] == 1
    scenes = tmp_path / "scenes"
    for e in read_objectnav(shell).episodes:
        (scenes / e.scene_id).parent.mkdir(parents=True, exist_ok=True)
        (scenes / e.scene_id).write_bytes(b"")
    assert inspect(shell, "--scenes-dir", scenes).exit_code == 0


def test_a_broken_dataset_is_one_line_from_the_real_command(tmp_path):
    shell = official.write_hm3d_v2(tmp_path)
    (shell.parent / "content" / "TEEsavR23oF.json.gz").write_bytes(b"\x1f\x8b garbage")
    proc = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "datasets", "inspect", str(shell)], capture_output=True,
                          text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "TEEsavR23oF.json.gz" in lines[0], proc.stderr
    proc = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "datasets", "inspect", str(tmp_path / "nothing")],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2 and "no such file or folder" in proc.stderr
