"""The official ObjectNav datasets as Habitat lays them out on disk, and how to find their files.

Paths follow habitat-lab's configs (config/habitat/dataset/objectnav/{hm3d,mp3d}.yaml) and the
HM3D-OVON release (naokiyokoyama/ovon, unpacked under ``data/datasets/ovon/hm3d/``)::

    data/datasets/objectnav/hm3d/v2/{split}/{split}.json.gz   + {split}/content/{scene}.json.gz
    data/datasets/objectnav/mp3d/v1/{split}/{split}.json.gz   + {split}/content/{scene}.json.gz
    data/datasets/ovon/hm3d/{split}/{split}.json.gz           + {split}/content/{scene}.json.gz
    data/datasets/objectnav/aecnav_procedural/v1/{split}/...  (``aecnav sim export --format habitat``)
    data/scene_datasets/<scene_id>                            (scene_id as written in the episodes)

Category ids are habitat-lab's (and VLFM's) order. Imports nothing heavy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from aecnav_cli.errors import EpisodeFileError

HM3D_CATEGORIES = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")
"""HM3D ObjectNav (v1 and v2) goal categories, in task-id order."""
MP3D_CATEGORIES = ("chair", "table", "picture", "cabinet", "cushion", "sofa", "bed", "chest_of_drawers", "plant", "sink",
                   "toilet", "stool", "towel", "tv_monitor", "shower", "bathtub", "counter", "fireplace", "gym_equipment",
                   "seating", "clothes")
"""MP3D ObjectNav goal categories, in task-id order."""
SCENE_DATASETS_PREFIX = "data/scene_datasets/"
"""habitat-lab strips this from a scene_id before joining it to ``scenes_dir``."""


@dataclass(frozen=True)
class Benchmark:
    """One official ObjectNav benchmark: where its episodes live and how it scores."""

    name: str
    data_path: str
    """Episode file template, relative to the folder holding ``data/`` (``{split}`` is replaced)."""
    split: str
    """The split the paper reports."""
    success_distance: float
    """Metres to the nearest view point at STOP that count as success."""
    categories: tuple[str, ...] = ()
    """Goal categories in task-id order; empty for open-vocabulary sets (OVON has hundreds)."""
    children: bool = False
    """OVON: an episode's ``children_object_categories`` also count as its goals."""
    split_aliases: dict[str, str] = field(default_factory=dict)
    """Paper split name -> folder name, tried when the paper's name is not on disk."""


BENCHMARKS: dict[str, Benchmark] = {
    "hm3d_v2": Benchmark("hm3d_v2", "data/datasets/objectnav/hm3d/v2/{split}/{split}.json.gz", "val", 0.1, HM3D_CATEGORIES),
    "mp3d": Benchmark("mp3d", "data/datasets/objectnav/mp3d/v1/{split}/{split}.json.gz", "val", 0.1, MP3D_CATEGORIES),
    # OVON's code names its validation splits val_seen / val_unseen_easy / val_unseen_hard, the paper
    # val_seen / val_seen_synonyms / val_unseen; the aliases bridge the two (check your download).
    "ovon": Benchmark("ovon", "data/datasets/ovon/hm3d/{split}/{split}.json.gz", "val_unseen", 0.25, (), True,
                      {"val_seen_synonyms": "val_unseen_easy", "val_unseen": "val_unseen_hard"}),
    # the embedded houses as `aecnav sim export --format habitat` writes them (categories: the file's)
    "aecnav_procedural": Benchmark("aecnav_procedural", "data/datasets/objectnav/aecnav_procedural/v1/{split}/{split}.json.gz",
                                   "val", 0.1),
}


def episode_file(benchmark: Benchmark, split: str, root: str | Path = ".") -> Path:
    """The split file of ``benchmark`` under ``root`` (the folder holding ``data/``); falls back to the
    split alias when the paper's split name is not on disk."""
    root = Path(root)
    path = root / benchmark.data_path.format(split=split)
    alias = benchmark.split_aliases.get(split)
    if not path.exists() and alias and (root / benchmark.data_path.format(split=alias)).exists():
        return root / benchmark.data_path.format(split=alias)
    return path


def scene_file(scene_id: str, scenes_dir: str | Path) -> Path:
    """Where habitat-lab looks for ``scene_id``: a leading ``data/scene_datasets/`` is stripped, the rest
    joined to ``scenes_dir`` (an absolute scene_id is kept as it is)."""
    sid = scene_id[len(SCENE_DATASETS_PREFIX):] if scene_id.startswith(SCENE_DATASETS_PREFIX) else scene_id
    return Path(sid) if Path(sid).is_absolute() else Path(scenes_dir) / sid


def default_scenes_dir(path: str | Path) -> Path | None:
    """``.../data/scene_datasets`` for a path under ``.../data/datasets/``, else None."""
    p = Path(path).resolve()
    for parent in [p, *p.parents]:
        if parent.name == "datasets" and parent.parent.name == "data":
            return parent.parent / "scene_datasets"
    return None


def find_splits(path: str | Path) -> list[tuple[str, Path]]:
    """``(split, file)`` of every split under ``path``: a split file itself, a split folder holding
    ``{name}.json.gz``, or a dataset folder whose sub-folders are split folders (sorted by name)."""
    path = Path(path)
    if not path.exists():
        raise EpisodeFileError(f"{path}: no such file or folder; give a split file ({{split}}.json.gz) or a dataset folder")
    if path.is_file():
        name = path.name[: -len(".json.gz")] if path.name.endswith(".json.gz") else path.stem
        return [(name, path)]
    own = path / f"{path.name}.json.gz"
    if own.is_file():
        return [(path.name, own)]
    found = [(d.name, d / f"{d.name}.json.gz") for d in sorted(path.iterdir()) if (d / f"{d.name}.json.gz").is_file()]
    if not found:
        raise EpisodeFileError(f"{path}: holds no split ({{split}}/{{split}}.json.gz); point at e.g. "
                               "data/datasets/objectnav/hm3d/v2 or one split's .json.gz")
    return found
