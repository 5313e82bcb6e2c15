"""`aecnav sim export --format habitat` without habitat-sim (no navmesh): the files, the CLI, the refusals."""

from __future__ import annotations

import json
import struct

import numpy as np
from typer.testing import CliRunner

from aecnav_cli.commands.cli import app
from aecnav_cli.errors import AecnavError


def _glb(path):
    data = path.read_bytes()
    magic, version, total = struct.unpack("<III", data[:12])
    n, kind = struct.unpack("<II", data[12:20])
    assert (magic, version, total, kind) == (0x46546C67, 2, len(data), 0x4E4F534A)
    doc = json.loads(data[20:20 + n])
    m, k2 = struct.unpack("<II", data[20 + n:28 + n])
    assert k2 == 0x004E4942 and 28 + n + m == len(data)
    binary = data[28 + n:]
    acc = doc["accessors"]
    views = doc["bufferViews"]
    pos = np.frombuffer(binary, "<f4", acc[0]["count"] * 3, views[0]["byteOffset"]).reshape(-1, 3)
    idx = np.frombuffer(binary, "<u4", acc[2]["count"], views[2]["byteOffset"])
    return doc, pos, idx


def test_export_writes_the_house_mesh_and_habitat_layout(tmp_path):
    from aecnav_plugins.sims.procedural import ProceduralSettings
    from aecnav_plugins.sims.procedural.habitat_export import instance_color
    from aecnav_plugins.sims.procedural.world import ProceduralWorld

    out = tmp_path / "ds"
    res = CliRunner().invoke(app, ["sim", "export", "--format", "habitat", "--out", str(out), "--scenes", "1",
                                   "--episodes-per-scene", "2", "--no-navmesh", "--set", "sim.width=64", "--set", "height=48"])
    assert res.exit_code == 0, res.output
    house = out / "data/scene_datasets/aecnav_procedural/house000"
    doc, pos, idx = _glb(house / "house000.glb")
    settings = ProceduralSettings(num_scenes=1, episodes_per_scene=2, width=64, height=48)
    world = ProceduralWorld(settings)
    mesh = world.scene(world.episodes()[0].scene_id).mesh
    np.testing.assert_array_equal(pos, mesh.vertices)  # the embedded world's own triangles, house frame
    np.testing.assert_array_equal(idx, mesh.triangles.reshape(-1))
    lines = (house / "house000.semantic.txt").read_text().splitlines()
    assert lines[0] == "HM3D Semantic Annotations" and len(lines) == 1 + len(world.scene(world.episodes()[0].scene_id).house.instances)
    ids = [int(line.split(",")[0]) for line in lines[1:]]
    colours = {int(line.split(",")[1], 16) for line in lines[1:]}
    assert len(colours) == len(ids) and 0 not in colours  # one colour per instance; 0 is the structure's
    assert instance_color(np.arange(1, 5000)).size == np.unique(instance_color(np.arange(1, 5000))).size
    stage = json.loads((house / "house000.stage_config.json").read_text())
    assert stage["up"] == [0.0, 0.0, 1.0] and stage["front"] == [0.0, 1.0, 0.0] and "nav_asset" not in stage
    assert not (house / "house000.navmesh").exists()
    res = CliRunner().invoke(app, ["datasets", "inspect", str(out / "data/datasets/objectnav/aecnav_procedural/v1"), "--json"])
    assert res.exit_code == 0 and json.loads(res.output)["missing_scene_files"] == 0
    world.close()


def test_export_refusals_are_one_line_and_write_nothing(tmp_path):
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "results.json").write_text("{}")
    for args, words in ((["--out", str(tmp_path / "used")], "not an empty folder"),
                        (["--out", str(tmp_path / "new"), "--format", "obj"], "only export format"),
                        (["--out", str(tmp_path / "new"), "--split", "../x"], "folder name"),
                        (["--out", str(tmp_path / "new"), "--set", "sim.num_scenes=0"], "num_scenes")):
        res = CliRunner().invoke(app, ["sim", "export", "--no-navmesh", *args])
        # aecnav's main() prints an AecnavError as one line and exits 2; CliRunner hands us the exception
        assert isinstance(res.exception, AecnavError) and words in str(res.exception), res.output
        assert "\n" not in str(res.exception)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["used"]  # no half-written export, no temp folder left
    assert (tmp_path / "used" / "results.json").read_text() == "{}"
