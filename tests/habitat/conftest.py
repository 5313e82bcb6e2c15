"""Fixtures of the habitat backend's tests: the habitat-sim stand-in and small datasets on disk."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.datasets import official
from tests.habitat import habitat_sim_standin as standin_module

SID = "hm3d_v0.2/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"
DATASET_CONFIG = "./data/scene_datasets/hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json"
IDENTITY = [0.0, 0.0, 0.0, 1.0]  # facing -z in Habitat = +y (yaw pi/2) in AECNav's frame


def vp_goal(obj_id: int, category: str, vps: list[tuple[float, float]], centre=(2.0, -0.8)) -> dict:
    g = official.goal(obj_id, category, centre[0], centre[1])
    g["view_points"] = [{"agent_state": {"position": [x, 0.0, z], "rotation": IDENTITY}, "iou": 0.5} for x, z in vps]
    return g


def metric_episodes() -> dict:
    """Four episodes on the stand-in's floor (x, z in Habitat metres):
    near: start 0.05 m from the chair's view point; line: 2 m straight to the bed's; wall: the
    toilet's view point behind the wall (geodesic 2*sqrt(13), Euclidean 4); sofa: two instances, the
    nearer view point 1 m away."""
    def ep(eid, cat, x, z):
        e = official.episode(0, SID, cat, DATASET_CONFIG)
        e.update(episode_id=eid, start_position=[x, 0.0, z], start_rotation=IDENTITY)
        return e
    base = Path(SID).name
    return {
        "category_to_task_category_id": {c: i for i, c in enumerate(official.HM3D_CATEGORIES)},
        "category_to_scene_annotation_category_id": {c: i for i, c in enumerate(official.HM3D_CATEGORIES)},
        "episodes": [ep("near", "chair", 2.0, 0.05), ep("line", "bed", 2.0, 2.0), ep("wall", "toilet", -2.0, 0.0),
                     ep("sofa", "sofa", 2.0, 4.0)],
        "goals_by_category": {
            f"{base}_chair": [vp_goal(7, "chair", [(2.0, 0.0)])],
            f"{base}_bed": [vp_goal(8, "bed", [(2.0, 0.0)])],
            f"{base}_toilet": [vp_goal(9, "toilet", [(2.0, 0.0)])],
            f"{base}_sofa": [vp_goal(10, "sofa", [(4.0, 4.0)]), vp_goal(11, "sofa", [(1.0, 4.0)])],
        },
    }


def scene_files(root: Path, scene_ids) -> None:
    official.touch_scenes(root, scene_ids)
    cfg = root / DATASET_CONFIG[2:]
    cfg.parent.mkdir(parents=True, exist_ok=True)
    cfg.write_text("{}")


@pytest.fixture
def standin(monkeypatch):
    mod = standin_module.install(monkeypatch)
    mod.SCENES.clear()
    mod.SCENES["TEEsavR23oF.basis.glb"] = mod.StandinScene(objects=[
        # ids as habitat-sim names them; the pixel value (semantic_id) differs from the id's number
        mod.StandinObject("chair_7", 107, "armchair", (2.0, 0.5, -0.8)),
        mod.StandinObject("lamp_3", 103, "lamp", (3.0, 1.0, -0.8)),
    ])
    yield mod
    mod.SCENES.clear()


@pytest.fixture
def metric_root(tmp_path) -> Path:
    """data_root with the four metric episodes as the HM3D-v2 val split, its scene file and dataset config."""
    official.dump(tmp_path / "data/datasets/objectnav/hm3d/v2/val/val.json.gz", metric_episodes())
    scene_files(tmp_path, [SID])
    return tmp_path


# ------------------------------------------------------------------ the real habitat-sim, on an exported house
import importlib.util  # noqa: E402
import os  # noqa: E402

HAVE_HABITAT = importlib.util.find_spec("habitat_sim") is not None
needs_habitat = pytest.mark.skipif(not HAVE_HABITAT, reason="habitat-sim is not importable here (CI installs the wheel "
                                   "from ../shared/wheels; users get it from conda: docs/benchmarks.md)")
REAL_W, REAL_H = 80, 60
"""Small sensors: llvmpipe renders every pixel on the CPU."""


@pytest.fixture(scope="session")
def exported(tmp_path_factory):
    """One embedded house and 5 short episodes, exported as a Habitat dataset (navmesh baked with habitat-sim)."""
    if not HAVE_HABITAT:
        pytest.skip("habitat-sim is not importable here")
    os.environ.setdefault("HABITAT_SIM_LOG", "quiet")
    os.environ.setdefault("MAGNUM_LOG", "quiet")
    from aecnav_plugins.sims.procedural import ProceduralSettings
    from aecnav_plugins.sims.procedural.habitat_export import export_habitat

    settings = ProceduralSettings(num_scenes=1, episodes_per_scene=5, start_geodesic_max=8.0, width=REAL_W, height=REAL_H)
    report = export_habitat(settings, tmp_path_factory.mktemp("habitat") / "export", navmesh=True)
    report.settings = settings
    return report


@pytest.fixture(scope="session")
def real_world(exported):
    """One HabitatWorld on the real habitat-sim for the whole session (its first renderer takes 6-25 s on llvmpipe)."""
    from aecnav_plugins.sims.habitat import HabitatSettings
    from aecnav_plugins.sims.habitat.world import HabitatWorld

    world = HabitatWorld(HabitatSettings(dataset="aecnav_procedural", data_root=str(exported.out), width=REAL_W, height=REAL_H))
    yield world
    world.close()
