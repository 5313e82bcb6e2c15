"""Triangle meshes of a house: per-triangle instance, colour and texture; PLY export.

Every primitive gets its own vertices, so a per-vertex colour equals the primitive's colour and the
exported PLY shows the house as it renders (without the procedural texture).
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from aecnav_plugins.sims.procedural.house import House
from aecnav_plugins.sims.procedural.parts import TEX_PLASTER, Part

_BOX_V = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float) / 2
_BOX_T = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                   [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
CYL_SIDES = 12
SPHERE_LON, SPHERE_LAT = 10, 6


def _cylinder_template(n: int = CYL_SIDES):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], 1)
    v = np.concatenate([np.c_[ring, np.zeros(n)], np.c_[ring, np.ones(n)], [[0, 0, 0], [0, 0, 1]]])
    t = []
    for i in range(n):
        j = (i + 1) % n
        t += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    return v, np.array(t)


def _sphere_template(lon: int = SPHERE_LON, lat: int = SPHERE_LAT):
    th = np.linspace(0, np.pi, lat + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, lon, endpoint=False)
    v = [[0, 0, 1]] + [[math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)] for t in th for p in ph] + [[0, 0, -1]]
    t = []
    for j in range(lon):
        t.append([0, 1 + j, 1 + (j + 1) % lon])
    for i in range(lat - 2):
        for j in range(lon):
            a, b = 1 + i * lon + j, 1 + i * lon + (j + 1) % lon
            t += [[a, a + lon, b], [b, a + lon, b + lon]]
    last = len(v) - 1
    for j in range(lon):
        t.append([last, 1 + (lat - 2) * lon + (j + 1) % lon, 1 + (lat - 2) * lon + j])
    return np.array(v, float), np.array(t)


_CYL = _cylinder_template()
_SPH = _sphere_template()


def part_triangles(p: Part) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float64, triangles (T, 3) int) of one primitive in the house frame."""
    if p.kind == "box":
        v, t = _BOX_V * np.asarray(p.size), _BOX_T
        c, s = math.cos(p.yaw), math.sin(p.yaw)
        v = v @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.asarray(p.center)
    elif p.kind == "cyl":
        v, t = _CYL[0] * [p.size[0], p.size[1], p.size[2]] + np.asarray(p.center), _CYL[1]
    elif p.kind == "sphere":
        v, t = _SPH[0] * p.size[0] + np.asarray(p.center), _SPH[1]
    else:
        raise ValueError(f"unknown primitive kind '{p.kind}' (box, cyl, sphere)")
    return v, t


@dataclass
class HouseMesh:
    """A house as one triangle soup with per-triangle attributes (house frame, metres)."""

    vertices: np.ndarray
    """(V, 3) float32."""
    triangles: np.ndarray
    """(T, 3) uint32."""
    tri_instance: np.ndarray
    """(T,) int32, instance id per triangle, 0 = structure (walls, floor, ceiling)."""
    tri_color: np.ndarray
    """(T, 3) float32 albedo in [0, 1]."""
    tri_tex: np.ndarray
    """(T,) int32 texture id (parts.TEX_*)."""
    tri_part: np.ndarray | None = None
    """(T,) int32 index of the primitive (a convex box, cylinder or sphere) each triangle belongs to."""


def build_mesh(house: House) -> HouseMesh:
    """Walls, floors (one quad per 1 m cell), a ceiling over the whole plan, and every instance."""
    items: list[tuple[Part, int]] = [(w, 0) for w in house.walls]
    for r, c in np.argwhere(house.grid >= 0):
        room = house.rooms[int(house.grid[r, c])]
        items.append((Part("box", (c + 0.5, r + 0.5, -0.01), (1.0, 1.0, 0.02), room.floor_color, room.floor_tex), 0))
    sx, sy = house.size_m
    items.append((Part("box", (sx / 2, sy / 2, house.wall_height + 0.01), (sx + 0.2, sy + 0.2, 0.02), (0.93, 0.93, 0.9), TEX_PLASTER), 0))
    for inst in house.instances:
        items += [(p, inst.id) for p in inst.parts]
    verts, tris, inst_ids, colors, texs, parts = [], [], [], [], [], []
    n = 0
    for k, (p, iid) in enumerate(items):
        v, t = part_triangles(p)
        verts.append(v)
        tris.append(t + n)
        n += len(v)
        inst_ids.append(np.full(len(t), iid, np.int32))
        colors.append(np.repeat(np.asarray(p.color, np.float32)[None], len(t), 0))
        texs.append(np.full(len(t), p.tex, np.int32))
        parts.append(np.full(len(t), k, np.int32))
    return HouseMesh(np.concatenate(verts).astype(np.float32), np.concatenate(tris).astype(np.uint32),
                     np.concatenate(inst_ids), np.concatenate(colors), np.concatenate(texs), np.concatenate(parts))


def export_ply(mesh: HouseMesh, path: str | Path) -> Path:
    """Write a binary little-endian PLY with per-vertex colours (atomically)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    vcol = np.zeros((len(mesh.vertices), 3), np.uint8)
    vcol[mesh.triangles.ravel()] = np.repeat((mesh.tri_color * 255).round().astype(np.uint8), 3, 0)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(mesh.vertices)}\nproperty float x\nproperty float y\n"
              f"property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face {len(mesh.triangles)}\n"
              "property list uchar int vertex_indices\nend_header\n").encode()
    vdt = np.dtype([("p", "<f4", 3), ("c", "u1", 3)])
    v = np.empty(len(mesh.vertices), vdt)
    v["p"], v["c"] = mesh.vertices, vcol
    fdt = np.dtype([("n", "u1"), ("i", "<i4", 3)])
    f = np.empty(len(mesh.triangles), fdt)
    f["n"], f["i"] = 3, mesh.triangles.astype(np.int32)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "wb") as fh:
        fh.write(header)
        fh.write(v.tobytes())
        fh.write(f.tobytes())
    os.replace(tmp, path)
    return path
