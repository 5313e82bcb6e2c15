"""The embedded houses as a Habitat scene dataset and ObjectNav episode set (``aecnav sim export --format habitat``).

Built from the house model (``house.py`` / ``mesh.py``: the triangles the embedded world ray-casts),
never from its renderer. The layout is habitat-lab's, so ``sim.type=habitat`` (or any Habitat
method) reads it with ``data_root=DIR``::

    DIR/data/scene_datasets/aecnav_procedural/
        aecnav_procedural.scene_dataset_config.json       stages: the frame and the semantic files of every house
        <house>/<house>.glb                                render and collision mesh (house frame: z up, +y front)
        <house>/<house>.stage_config.json                  the same stage, spelled out (up, front, assets)
        <house>/<house>.semantic.ply                       per-vertex colour = instance (HM3D's scheme; PLY: no sRGB step)
        <house>/<house>.semantic.txt                       "HM3D Semantic Annotations": id, colour, category, room
        <house>/<house>.navmesh                            recast navmesh for the ObjectNav agent (with habitat-sim only)
    DIR/data/datasets/objectnav/aecnav_procedural/v1/<split>/<split>.json.gz   + content/<house>.json.gz

Frames: a ``.glb`` stage is taken as z up / +y front by habitat-sim (written out in the configs too),
so the house frame's (x, y, z) lands at Habitat's (x, z, -y): ``frames.world_to_habitat``, the map the
episode files use. The semantic PLY gets habitat-sim's fixed PLY rotation (z up to y up) and an
identity ``semantic_up`` / ``semantic_front``, so it lands on the render mesh. Semantic ids are the
embedded world's instance ids (0 = structure), object ids ``<category>_<id>``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import struct
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from aecnav_cli.datasets import ObjectGoal, ObjectNavSet, goals_key, write_objectnav
from aecnav_cli.errors import AecnavError
from aecnav_cli.kinds import EpisodeSpec
from aecnav_plugins.sims.procedural.mesh import HouseMesh, export_ply
from aecnav_plugins.sims.procedural.settings import ProceduralSettings

DATASET = "aecnav_procedural"
SCENE_DATASET_CONFIG = f"{DATASET}.scene_dataset_config.json"
EPISODES_PATH = f"data/datasets/objectnav/{DATASET}/v1/{{split}}/{{split}}.json.gz"
SCENES_PATH = f"data/scene_datasets/{DATASET}"
STAGE_FRAME = {"up": [0.0, 0.0, 1.0], "front": [0.0, 1.0, 0.0], "origin": [0.0, 0.0, 0.0]}
"""The house frame as habitat-sim reads a stage: z up, +y front (its default for .glb, written out)."""
SEMANTIC_FRAME = {"semantic_up": [0.0, 1.0, 0.0], "semantic_front": [0.0, 0.0, -1.0]}
"""Identity: habitat-sim already turns a semantic PLY from z up to y up (GenericSemanticMeshData.cpp)."""
_COLOR_MUL = 0x9E3779  # odd, so id -> id * _COLOR_MUL mod 2^24 is a bijection: distinct instances, distinct colours


def instance_color(ids: np.ndarray) -> np.ndarray:
    """(N,) instance ids -> (N,) 24-bit colours (0 -> 0: structure is habitat-sim's "Unknown" object 0)."""
    return (np.asarray(ids, np.int64) * _COLOR_MUL) & 0xFFFFFF


def _vertex_rgba(mesh: HouseMesh, tri_rgb: np.ndarray) -> np.ndarray:
    """(V, 4) uint8 per-vertex colour from (T, 3) uint8 per-triangle colour (a primitive's vertices are its own)."""
    out = np.full((len(mesh.vertices), 4), 255, np.uint8)
    out[mesh.triangles.reshape(-1), :3] = np.repeat(tri_rgb, 3, 0)
    return out


def write_glb(vertices: np.ndarray, triangles: np.ndarray, rgba: np.ndarray, path: Path) -> None:
    """A glTF 2.0 binary of one triangle mesh with per-vertex colours (COLOR_0), written atomically.

    No materials: glTF's default (white) material times the vertex colour. numpy and json only.
    """
    v = np.ascontiguousarray(vertices, "<f4")
    c = np.ascontiguousarray(rgba, np.uint8)
    i = np.ascontiguousarray(triangles, "<u4").reshape(-1)
    blobs = [v.tobytes(), c.tobytes(), i.tobytes()]
    offsets = np.concatenate([[0], np.cumsum([len(b) for b in blobs])]).tolist()  # each a multiple of 4
    doc = {"asset": {"version": "2.0", "generator": "aecnav sim export"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2, "mode": 4}]}],
           "buffers": [{"byteLength": offsets[-1]}],
           "bufferViews": [{"buffer": 0, "byteOffset": offsets[k], "byteLength": len(b), "target": t}
                           for k, (b, t) in enumerate(zip(blobs, (34962, 34962, 34963)))],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(v), "type": "VEC3",
                          "min": v.min(0).tolist(), "max": v.max(0).tolist()},
                         {"bufferView": 1, "componentType": 5121, "normalized": True, "count": len(c), "type": "VEC4"},
                         {"bufferView": 2, "componentType": 5125, "count": len(i), "type": "SCALAR"}]}
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(js) + 8 + len(binary)
    data = (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(binary), 0x004E4942) + binary)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_stage_glb(mesh: HouseMesh, path: Path) -> None:
    """The render / collision mesh: house-frame vertices, per-vertex albedo."""
    rgb = (np.clip(mesh.tri_color, 0, 1) * 255).round().astype(np.uint8)
    write_glb(mesh.vertices, mesh.triangles, _vertex_rgba(mesh, rgb), path)


def write_semantic_ply(mesh: HouseMesh, path: Path) -> None:
    """The semantic mesh: per-vertex colour ``instance_color`` of the triangle's instance (mesh.export_ply's format)."""
    c = instance_color(mesh.tri_instance)
    rgb = np.stack([(c >> 16) & 255, (c >> 8) & 255, c & 255], 1).astype(np.float32) / 255.0
    export_ply(dataclasses.replace(mesh, tri_color=rgb), path)


def semantic_txt(instances) -> str:
    """habitat-sim's HM3D semantic descriptor: a header line, then ``id,RRGGBB,"category",region`` per instance."""
    lines = ["HM3D Semantic Annotations"]
    for inst in sorted(instances, key=lambda i: i.id):
        lines.append(f'{inst.id},{int(instance_color([inst.id])[0]):06X},"{inst.category}",{inst.room_id}')
    return "\n".join(lines) + "\n"


def stage_config(name: str, navmesh: bool) -> dict:
    cfg = {"render_asset": f"{name}.glb", "collision_asset": f"{name}.glb", "semantic_asset": f"{name}.semantic.ply",
           "semantic_descriptor_filename": f"{name}.semantic.txt", "has_semantic_textures": False, **STAGE_FRAME, **SEMANTIC_FRAME}
    if navmesh:
        cfg["nav_asset"] = f"{name}.navmesh"
    return cfg


def scene_dataset_config() -> dict:
    """Stages found by their ``.glb`` (the episodes' scene_id), each with its semantic files beside it."""
    name = "%%CONFIG_NAME_AS_ASSET_FILENAME%%"
    return {"stages": {"default_attributes": {**STAGE_FRAME, **SEMANTIC_FRAME, "semantic_asset": f"{name}.semantic.ply",
                                              "semantic_descriptor_filename": f"{name}.semantic.txt", "has_semantic_textures": False},
                       "paths": {".glb": ["*/*.glb"]}},
            "objects": {}, "light_setups": {}, "scene_instances": {}}


@dataclass
class ExportReport:
    """What ``export_habitat`` wrote."""

    out: Path
    episodes_file: Path
    scene_dataset_config: Path
    houses: list[str]
    episodes: int
    navmesh: bool
    """True when habitat-sim baked a navmesh per house (and the episodes carry its geodesics)."""
    geodesic_source: str = "grid"
    notes: list[str] = field(default_factory=list)

    def to_data(self) -> dict[str, Any]:
        return {"out": str(self.out), "episodes_file": str(self.episodes_file), "scene_dataset_config": str(self.scene_dataset_config),
                "houses": self.houses, "episodes": self.episodes, "navmesh": self.navmesh, "geodesic_source": self.geodesic_source,
                "notes": self.notes}


NavmeshBaker = Callable[[Path, Path, ProceduralSettings], Any]
"""``(glb, scene_dataset_config, settings) -> baker`` with ``.save(path)`` and ``.geodesic(start_h, ends_h)``."""


def _habitat_baker() -> NavmeshBaker | None:
    try:
        from aecnav_plugins.sims.habitat.navmesh import NavmeshBaker as Baker
        import habitat_sim  # noqa: F401
    except ImportError:
        return None
    return Baker


def export_habitat(settings: ProceduralSettings, out: str | Path, split: str = "val", navmesh: bool | None = None) -> ExportReport:
    """Write the episode set of ``settings`` and its houses under ``out`` (see the module docstring).

    ``out`` must not exist or be empty: everything is written into a temporary folder beside it and
    renamed into place at the end, so an interrupted export leaves nothing half-written.
    ``navmesh``: bake navmeshes with habitat-sim (None = when it is installed; True = required).
    """
    from aecnav_cli.datasets.frames import world_to_habitat
    from aecnav_plugins.sims.procedural.world import ProceduralWorld

    out = Path(out)
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", split) or split in (".", ".."):
        raise AecnavError(f"split {split[:40]!r}: a split is a folder name such as val")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise AecnavError(f"{out}: exists and is not an empty folder; give a new folder to --out (nothing was written)")
    baker_cls = _habitat_baker() if navmesh is not False else None
    if navmesh and baker_cls is None:
        raise AecnavError("baking navmeshes needs habitat-sim (docs/benchmarks.md says how to install it); "
                          "or export without: --no-navmesh")
    world = ProceduralWorld(settings.model_copy(update={"episodes_file": None}))
    data = world.episode_set()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    notes: list[str] = []
    try:
        scenes_root = tmp / SCENES_PATH
        scenes_root.mkdir(parents=True)
        cfg_path = scenes_root / SCENE_DATASET_CONFIG
        cfg_path.write_text(json.dumps(scene_dataset_config(), indent=2))
        new_id: dict[str, str] = {}
        bakers: dict[str, Any] = {}
        for sid in sorted({e.scene_id for e in data.episodes}):
            scene = world.scene(sid)
            name = Path(sid).name.split(".")[0]
            folder = scenes_root / name
            folder.mkdir()
            write_stage_glb(scene.mesh, folder / f"{name}.glb")
            write_semantic_ply(scene.mesh, folder / f"{name}.semantic.ply")
            (folder / f"{name}.semantic.txt").write_text(semantic_txt(scene.house.instances))
            (folder / f"{name}.stage_config.json").write_text(json.dumps(stage_config(name, baker_cls is not None), indent=2))
            scene.house.save(folder / f"{name}.house.json")  # the embedded world's own spec, for side-by-side runs
            new_id[sid] = f"{DATASET}/{name}/{name}.glb"
            if baker_cls is not None:
                bakers[sid] = baker_cls(folder / f"{name}.glb", cfg_path, settings)
                bakers[sid].save(folder / f"{name}.navmesh")
        episodes, goals = [], {}
        rel_cfg = f"./{SCENES_PATH}/{SCENE_DATASET_CONFIG}"
        unreachable = 0
        for e in data.episodes:
            info = {**e.info, "scene_dataset_config": rel_cfg, "aecnav_scene_id": e.scene_id}
            mine = data.goals_for(e)
            if e.scene_id in bakers:
                ends = np.concatenate([world_to_habitat(g.view_points) for g in mine if len(g.view_points)])
                geo = bakers[e.scene_id].geodesic(world_to_habitat(np.asarray(e.start_position)), ends)
                info["aecnav_grid_geodesic_distance"] = info.get("geodesic_distance")
                info["geodesic_distance"] = round(float(geo), 4) if np.isfinite(geo) else None
                unreachable += int(not np.isfinite(geo))
            episodes.append(EpisodeSpec(e.episode_id, new_id[e.scene_id], e.object_category, e.start_position, e.start_yaw_rad, info))
            goals[goals_key(new_id[e.scene_id], e.object_category)] = [_plain_goal(g) for g in mine]
        if unreachable:
            notes.append(f"{unreachable} episode(s) have no navmesh path to a view point (geodesic_distance null)")
        extra = dict(data.extra)
        extra["aecnav"] = {**extra.get("aecnav", {}), "export": "habitat", "scene_dataset": DATASET}
        ep_path = tmp / EPISODES_PATH.format(split=split)
        write_objectnav(ep_path, ObjectNavSet(episodes, goals, data.category_to_task_category_id,
                                              data.category_to_scene_annotation_category_id, extra), shards=True)
        for b in bakers.values():
            b.close()
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        world.close()
    return ExportReport(out, out / EPISODES_PATH.format(split=split), out / SCENES_PATH / SCENE_DATASET_CONFIG,
                        sorted(new_id.values()), len(episodes), bool(bakers), "navmesh" if bakers else "grid", notes)


def _plain_goal(g: ObjectGoal) -> ObjectGoal:
    """The goal as habitat-lab's ObjectGoal takes it: no fields beyond its own (``extra`` would break ``ObjectGoal(**d)``)."""
    return ObjectGoal(int(g.object_id), g.object_category, g.position, g.view_points, g.view_point_yaws, g.view_point_iou,
                      g.radius, g.object_name, g.object_name_id, g.room_id, g.room_name)
