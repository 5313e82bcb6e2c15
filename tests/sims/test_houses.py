"""Houses: seeded and plain data, multi-room and connected, furnished with the categories that matter."""

import hashlib
import json
import math
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest

from aecnav_plugins.sims.procedural.house import House, generate_house
from aecnav_plugins.sims.procedural.mesh import build_mesh, export_ply
from aecnav_plugins.sims.procedural.navgrid import NavGrid
from aecnav_plugins.sims.procedural.objects import BUILDERS, CATEGORIES
from aecnav_plugins.sims.procedural.parts import local_extent
from aecnav_plugins.sims.procedural.settings import HM3D_CATEGORIES

MP3D_21 = ("chair", "table", "picture", "cabinet", "cushion", "sofa", "bed", "chest_of_drawers", "plant", "sink", "toilet", "stool",
           "towel", "tv_monitor", "shower", "bathtub", "counter", "fireplace", "gym_equipment", "seating", "clothes")
REAL_WORLD = ("printer", "coffee_machine", "trash_can", "water_dispenser", "bench")


@pytest.fixture(scope="module")
def houses():
    return [generate_house(0, i) for i in range(16)]


def test_same_seed_same_house_other_seed_other_house():
    a, b = generate_house(3, 1).to_dict(), generate_house(3, 1).to_dict()
    assert a == b
    assert generate_house(4, 1).to_dict() != a


_CHILD = r"""
import hashlib, json, sys
import numpy as np
from aecnav_plugins.sims.procedural import ProceduralSettings
from aecnav_plugins.sims.procedural.world import ProceduralWorld
from aecnav_plugins.encoders.oracle.encoder import OracleEncoder
from aecnav_plugins.detectors.oracle.detector import OracleDetector
from aecnav_cli.kinds import Action
w = ProceduralWorld(ProceduralSettings(num_scenes=1, episodes_per_scene=2, width=96, height=72))
h = hashlib.sha256()
for e in w.episodes():
    h.update(repr((e.episode_id, e.object_category, e.start_position, e.start_yaw_rad)).encode())
e = w.episodes()[0]
enc, det = OracleEncoder(), OracleDetector()
obs = w.reset(e, 5); enc.reset(e.object_category, ["bench"], 5); det.reset(e.object_category, ["bench"], 5)
for a in [Action.TURN_LEFT] * 6 + [Action.MOVE_FORWARD] * 3:
    f = enc.encode(obs); d = det.detect(obs, f)
    h.update(obs.rgb.tobytes()); h.update(obs.depth_m.tobytes()); h.update(f.patch_scores.tobytes())
    h.update(repr([(round(x.goal_score, 9), round(x.confuser_score, 9), int(x.mask.sum())) for x in d]).encode())
    obs = w.act(a)
h.update(json.dumps(w.metrics(), sort_keys=True).encode())
print(h.hexdigest())
"""


def test_same_seed_same_episodes_frames_and_scores_across_processes():
    # different hash seeds: nothing may depend on Python's randomised str hash
    outs = [subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, check=True,
                           env={"PYTHONHASHSEED": str(s), "PATH": ""}).stdout.strip() for s in (1, 2)]
    assert len(outs[0]) == 64 and outs[0] == outs[1]


def test_house_spec_json_round_trip_and_ply_export(tmp_path, houses):
    h = houses[0]
    path = h.save(tmp_path / "h.house.json")
    back = House.load(path)
    assert back.to_dict() == json.loads(json.dumps(h.to_dict()))
    mesh = build_mesh(back)
    ply = export_ply(mesh, tmp_path / "h.ply")
    import open3d as o3d

    m = o3d.io.read_triangle_mesh(str(ply))
    assert len(m.triangles) == len(mesh.triangles) and m.has_vertex_colors()
    with pytest.raises(ValueError, match="not an AECNav house"):
        House.from_dict({"format": "other"})


def _doors_connect_every_room(house) -> bool:
    """Union-find over the doors: True when every room reaches every other."""
    parent = list(range(len(house.rooms)))

    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i

    for d in house.doors:
        parent[find(d["a"])] = find(d["b"])
    return len({find(i) for i in range(len(house.rooms))}) == 1


def test_houses_have_3_to_10_rooms_doors_that_connect_them_and_real_wall_heights(houses):
    for h in houses:
        assert 3 <= len(h.rooms) <= 10
        assert 2.5 <= h.wall_height <= 3.0
        assert max(h.size_m) <= 25
        for d in h.doors:
            assert 0.9 <= math.dist(d["p0"], d["p1"]) <= 1.0 + 1e-9
        assert _doors_connect_every_room(h)
        for r in h.rooms:
            assert np.sum(h.grid == r.id) >= 4


def _door_count(house):
    return Counter(i for d in house.doors for i in (d["a"], d["b"]))


def test_private_leaves_gives_each_private_room_one_door_to_a_public_room():
    from aecnav_plugins.sims.procedural.floorplan import PUBLIC

    for i in range(16):
        h = generate_house(0, i, private_leaves=True)
        doors = _door_count(h)
        for r in h.rooms:
            if r.type not in PUBLIC:
                assert doors[r.id] == 1, (i, r.type)
                d = next(d for d in h.doors if r.id in (d["a"], d["b"]))
                assert h.rooms[d["b"] if d["a"] == r.id else d["a"]].type in PUBLIC
        assert _doors_connect_every_room(h)


def test_by_default_a_private_room_can_lie_between_two_rooms(houses):
    from aecnav_plugins.sims.procedural.floorplan import PUBLIC

    h = houses[0]  # the floor-plan docstring names this house
    bath = next(r.id for r in h.rooms if r.type == "bathroom")
    assert h.rooms[bath].type not in PUBLIC and _door_count(h)[bath] == 2


def test_the_agent_can_walk_into_almost_every_room(houses):
    reached = total = 0
    for h in houses[:8]:
        nav = NavGrid(h)
        rows, cols = np.nonzero(nav.navigable)
        rooms = set(h.room_at(np.stack([(cols + 0.5) * nav.cell_m, (rows + 0.5) * nav.cell_m], 1)).tolist())
        reached += len(rooms - {-1})
        total += len(h.rooms)
    assert reached / total >= 0.9


def test_houses_hold_the_benchmark_categories(houses):
    seen = Counter(i.category for h in houses for i in h.instances)
    for cat in HM3D_CATEGORIES + REAL_WORLD:
        assert seen[cat] > 0, cat
    assert set(MP3D_21) <= set(CATEGORIES)
    assert sum(seen[c] > 0 for c in MP3D_21) >= 17


def test_seats_have_distinct_silhouettes():
    rng = np.random.default_rng(0)
    ext = {c: local_extent(BUILDERS[c](rng)) for c in ("chair", "bench", "stool", "sofa")}
    kinds = {c: {p.kind for p in BUILDERS[c](rng)} for c in ext}
    assert ext["chair"][2] > 0.8 and ext["bench"][2] < 0.6  # a backrest vs. none
    assert "cyl" in kinds["stool"] and "cyl" not in kinds["chair"]
    assert ext["sofa"][1] > 1.6 and ext["bench"][1] > 1.0 > ext["chair"][1]
    assert len({len(BUILDERS[c](rng)) for c in ("chair", "sofa")}) == 2


def test_confusable_pairs_occur_near_goals(houses):
    def near(h, cat, others, radius):
        hits = n = 0
        for i in (i for i in h.instances if i.category == cat):
            n += 1
            c = i.center()[:2]
            hits += any(j.category in others and np.linalg.norm(j.center()[:2] - c) < radius for j in h.instances)
        return hits, n

    totals = {}
    for cat, others in {"chair": {"armchair", "bench", "stool", "sofa"}, "toilet": {"sink"},
                        "tv_monitor": {"computer_monitor", "microwave", "picture"}, "sofa": {"armchair", "bench", "chair"}}.items():
        hits = sum(near(h, cat, others, 3.0)[0] for h in houses)
        n = sum(near(h, cat, others, 3.0)[1] for h in houses)
        totals[cat] = hits / max(n, 1)
    assert totals["toilet"] > 0.9
    assert totals["tv_monitor"] > 0.5
    assert totals["chair"] > 0.25 and totals["sofa"] > 0.3
