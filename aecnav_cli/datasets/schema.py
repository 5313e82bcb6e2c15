"""Field checks of the ObjectNav json.gz layout: each failure is one line naming file, episode and field.

The checks cover what the reader and the worlds use: types, lengths, finiteness and sane ranges
(coordinates and distances within :data:`MAX_COORD_M`, never a boolean). Everything else of a record is
passed through untouched. Imports numpy only.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from aecnav_cli.datasets.jsongz import short
from aecnav_cli.errors import EpisodeFileError

MAX_VIEW_POINTS = 1_000_000
"""More view points than this in one goal is not a real file (and would only cost memory)."""
MAX_COORD_M = 5_000.0
"""Largest magnitude of a coordinate, a radius or a distance in an episode file, metres: a building,
or a campus, is a few kilometres at most; 1e20 is a typo or an attack, and overflows the maps."""


def problem(path: Path, where: str, field: str, what: str) -> EpisodeFileError:
    """The one-line error for ``field`` of the record ``where`` (e.g. "episode 3 (id '17')") in ``path``."""
    return EpisodeFileError(f"{path}: {where}: field '{field}' {what}")


def need_mapping(value: Any, path: Path, where: str, field: str) -> dict:
    if not isinstance(value, dict):
        raise problem(path, where, field, f"must be a mapping, got {type(value).__name__}")
    return value


def need_list(value: Any, path: Path, where: str, field: str) -> list:
    if not isinstance(value, list):
        raise problem(path, where, field, f"must be a list, got {type(value).__name__}")
    return value


def need_text(value: Any, path: Path, where: str, field: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise problem(path, where, field, f"must be a non-empty string, got {short(value)}")
    return value


def need_id(value: Any, path: Path, where: str, field: str) -> Any:
    """An id: a non-empty string or an integer (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, str)) or (isinstance(value, str) and not value.strip()):
        raise problem(path, where, field, f"must be a string or an integer, got {short(value)}")
    return value


def need_vector(value: Any, n: int, path: Path, where: str, field: str) -> list[float]:
    """A list of ``n`` finite numbers (not booleans), each within +-MAX_COORD_M."""
    if not isinstance(value, list) or len(value) != n:
        raise problem(path, where, field, f"must be a list of {n} numbers, got {short(value)}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise problem(path, where, field, f"must hold {n} finite numbers, got {short(value)}")
        if abs(v) > MAX_COORD_M:
            raise problem(path, where, field, f"holds {short(v)}, outside +-{MAX_COORD_M:g} m (a few kilometres); "
                          "is the file in metres?")
        out.append(float(v))
    return out


def need_distance(value: Any, path: Path, where: str, field: str) -> float:
    """A finite number (not a boolean) in [0, MAX_COORD_M]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not 0 <= value <= MAX_COORD_M:
        raise problem(path, where, field, f"must be a finite number in [0, {MAX_COORD_M:g}] m (a distance), got {short(value)}")
    return float(value)


def need_rotation(value: Any, path: Path, where: str, field: str) -> list[float]:
    """A quaternion [x, y, z, w] of non-zero length."""
    q = need_vector(value, 4, path, where, field)
    if sum(c * c for c in q) < 1e-12:
        raise problem(path, where, field, "is a zero quaternion; expected [x, y, z, w] of unit length")
    return q


def need_category_map(value: Any, path: Path, field: str) -> dict[str, int]:
    m = need_mapping(value, path, "header", field)
    for k, v in m.items():
        if isinstance(v, bool) or not isinstance(v, int):
            raise problem(path, "header", f"{field}[{short(k)}]", f"must be an integer id, got {short(v)}")
    return m


def check_episode(d: Any, i: int, path: Path) -> str:
    """Check episode record ``i`` of ``path``; returns the description of the record for later messages."""
    where = f"episode {i}"
    if not isinstance(d, dict):
        raise EpisodeFileError(f"{path}: {where}: must be a mapping of fields, got {type(d).__name__}")
    if "episode_id" not in d:
        raise problem(path, where, "episode_id", "is missing")
    where = f"episode {i} (id {short(d['episode_id'], 40)})"
    need_id(d["episode_id"], path, where, "episode_id")
    for key in ("scene_id", "object_category", "start_position"):
        if key not in d:
            raise problem(path, where, key, "is missing")
    need_text(d["scene_id"], path, where, "scene_id")
    need_text(d["object_category"], path, where, "object_category")
    need_vector(d["start_position"], 3, path, where, "start_position")
    if d.get("start_rotation") is not None:
        need_rotation(d["start_rotation"], path, where, "start_rotation")
    if d.get("info") is not None:
        info = need_mapping(d["info"], path, where, "info")
        if info.get("geodesic_distance") is not None:  # SPL's shortest path
            need_distance(info["geodesic_distance"], path, where, "info.geodesic_distance")
    if d.get("goals") is not None:
        need_list(d["goals"], path, where, "goals")
    children = d.get("children_object_categories")
    if children is not None:
        for c in need_list(children, path, where, "children_object_categories"):
            need_text(c, path, where, "children_object_categories")
    return where


def _number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _plain_numbers(rows: list) -> bool:
    """Every item of every row is an int or a float, never a bool (numpy would read True as 1.0)."""
    return all(type(c) in (int, float) for row in rows for c in row)


def view_point_arrays(vps: list, path: Path, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """A goal's ``view_points`` as arrays, Habitat frame: positions (V, 3) m, rotations (V, 4) [x, y, z, w]
    (identity where absent), iou (V,) (0 where absent) and, when every view point has one (OVON), radius (V,) m.

    The whole list is converted at once; only when that fails is each record checked, to name the bad one.
    """
    if len(vps) > MAX_VIEW_POINTS:
        raise problem(path, where, "view_points", f"has {len(vps)} entries (at most {MAX_VIEW_POINTS})")
    try:
        states = [v["agent_state"] for v in vps]
        positions = [s["position"] for s in states]
        rotations = [s.get("rotation") or [0, 0, 0, 1] for s in states]
        ious = [v.get("iou") or 0.0 for v in vps]
        pts = np.array(positions, dtype=float).reshape(len(vps), 3)
        rots = np.array(rotations, dtype=float).reshape(len(vps), 4)
        iou = np.array(ious, dtype=float).reshape(len(vps))
        radii = [v.get("radius") for v in vps]
        radius = np.array(radii, dtype=float) if vps and all(_number(r) for r in radii) else None
        if (np.isfinite(pts).all() and np.isfinite(rots).all() and np.isfinite(iou).all()
                and (len(vps) == 0 or (np.abs(pts).max() <= MAX_COORD_M and np.abs(rots).max() <= MAX_COORD_M
                                       and (rots * rots).sum(1).min() > 1e-12))
                and (radius is None or ((radius >= 0) & (radius <= MAX_COORD_M)).all())
                and _plain_numbers(positions) and _plain_numbers(rotations) and _plain_numbers([ious])):
            return pts, rots, iou, radius
    except (TypeError, KeyError, ValueError, AttributeError):
        pass
    for j, v in enumerate(vps):  # slow path: find the bad record and say which
        f = f"view_points[{j}]"
        need_mapping(v, path, where, f)
        state = need_mapping(v.get("agent_state"), path, where, f"{f}.agent_state")
        need_vector(state.get("position"), 3, path, where, f"{f}.agent_state.position")
        if state.get("rotation") is not None:
            need_rotation(state["rotation"], path, where, f"{f}.agent_state.rotation")
        if v.get("iou") is not None and not _number(v["iou"]):
            raise problem(path, where, f"{f}.iou", f"must be a finite number, got {short(v['iou'])}")
        if _number(v.get("radius")):
            need_distance(v["radius"], path, where, f"{f}.radius")
    raise problem(path, where, "view_points", "cannot be read as positions and rotations")


def check_goal(d: Any, key: str, j: int, path: Path) -> str:
    """Check goal ``j`` of ``goals_by_category[key]``; returns its description for later messages."""
    where = f"goals_by_category[{short(key, 50)}][{j}]"
    if not isinstance(d, dict):
        raise EpisodeFileError(f"{path}: {where}: must be a mapping of fields, got {type(d).__name__}")
    if "object_id" not in d:
        raise problem(path, where, "object_id", "is missing")
    need_id(d["object_id"], path, where, "object_id")
    if "position" not in d:
        raise problem(path, where, "position", "is missing")
    need_vector(d["position"], 3, path, where, "position")
    if d.get("object_category") is not None:
        need_text(d["object_category"], path, where, "object_category")
    if d.get("view_points") is not None:
        need_list(d["view_points"], path, where, "view_points")
    radius = d.get("radius")
    if radius is not None:
        need_distance(radius, path, where, "radius")
    return where
