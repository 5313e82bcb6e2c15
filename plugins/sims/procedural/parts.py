"""Primitives, materials and the house's plain data types (numpy only).

Every object is a list of primitives in its own frame: origin at the centre of its footprint on the
floor, local +x is the object's front, +y its left, +z up. ``Instance.parts`` holds them already
moved into the house frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Texture ids, evaluated per hit point by the shader (render_kernel.py).
TEX_PLAIN, TEX_WOOD, TEX_FABRIC, TEX_TILES, TEX_PLASTER, TEX_PLANKS, TEX_CARPET, TEX_SCREEN, TEX_METAL = range(9)


@dataclass
class Part:
    """One primitive.

    kind: "box" (center = box centre, size = (dx, dy, dz) along its own axes, rotated by yaw about z),
    "cyl" (center = centre of the base disc, size = (r, r, h)) or "sphere" (center, size = (r, r, r)).
    color: (3,) floats in [0, 1]; tex: a TEX_* id.
    """

    kind: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    color: tuple[float, float, float]
    tex: int = TEX_PLAIN
    yaw: float = 0.0

    @property
    def z_range(self) -> tuple[float, float]:
        """(z_min, z_max) of the part, metres."""
        if self.kind == "box":
            return self.center[2] - self.size[2] / 2, self.center[2] + self.size[2] / 2
        if self.kind == "cyl":
            return self.center[2], self.center[2] + self.size[2]
        return self.center[2] - self.size[0], self.center[2] + self.size[0]

    def footprint_xy(self) -> np.ndarray:
        """(K, 2) polygon of the part's footprint on the floor (a 16-gon for round parts), metres."""
        cx, cy = self.center[0], self.center[1]
        if self.kind == "box":
            hx, hy = self.size[0] / 2, self.size[1] / 2
            local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            return local @ np.array([[c, s], [-s, c]]) + [cx, cy]
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        r = self.size[0]
        return np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], 1)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "center": list(self.center), "size": list(self.size), "color": list(self.color),
                "tex": self.tex, "yaw": self.yaw}

    @classmethod
    def from_dict(cls, d: dict) -> "Part":
        return cls(d["kind"], tuple(d["center"]), tuple(d["size"]), tuple(d["color"]), int(d["tex"]), float(d["yaw"]))


@dataclass
class Instance:
    """One object instance in the house frame. ``id`` >= 1 (0 is structure: walls, floor, ceiling)."""

    id: int
    category: str
    room_id: int
    position: tuple[float, float, float]
    """Footprint centre, with z the height of its base (0 on the floor, > 0 on a support)."""
    yaw: float
    parts: list[Part] = field(default_factory=list)
    support_id: int = 0
    """Instance id this object stands on (0 = the floor)."""

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (3,), hi (3,)) axis-aligned bounds in the house frame, metres."""
        pts = np.concatenate([p.footprint_xy() for p in self.parts])
        zs = np.array([p.z_range for p in self.parts])
        return (np.array([*pts.min(0), zs[:, 0].min()]), np.array([*pts.max(0), zs[:, 1].max()]))

    def center(self) -> np.ndarray:
        """(3,) centre of the bounds, metres."""
        lo, hi = self.bounds()
        return (lo + hi) / 2

    def to_dict(self) -> dict:
        return {"id": self.id, "category": self.category, "room_id": self.room_id, "position": list(self.position),
                "yaw": self.yaw, "support_id": self.support_id, "parts": [p.to_dict() for p in self.parts]}

    @classmethod
    def from_dict(cls, d: dict) -> "Instance":
        return cls(int(d["id"]), d["category"], int(d["room_id"]), tuple(d["position"]), float(d["yaw"]),
                   [Part.from_dict(p) for p in d["parts"]], int(d.get("support_id", 0)))


def box(x: float, y: float, z0: float, dx: float, dy: float, dz: float, color, tex: int = TEX_PLAIN) -> Part:
    """A box whose bottom face is at height z0, centred on (x, y)."""
    return Part("box", (x, y, z0 + dz / 2), (dx, dy, dz), tuple(float(c) for c in color), tex)


def cyl(x: float, y: float, z0: float, r: float, h: float, color, tex: int = TEX_PLAIN) -> Part:
    """A vertical cylinder of radius r and height h standing at height z0."""
    return Part("cyl", (x, y, z0), (r, r, h), tuple(float(c) for c in color), tex)


def sphere(x: float, y: float, z: float, r: float, color, tex: int = TEX_PLAIN) -> Part:
    """A sphere of radius r centred at (x, y, z)."""
    return Part("sphere", (x, y, z), (r, r, r), tuple(float(c) for c in color), tex)


def place(parts: list[Part], x: float, y: float, z: float, yaw: float) -> list[Part]:
    """Move parts from an object's frame into the house frame: rotate by yaw about z, then translate."""
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for p in parts:
        px, py, pz = p.center
        out.append(Part(p.kind, (x + c * px - s * py, y + s * px + c * py, z + pz), p.size, p.color, p.tex, p.yaw + yaw))
    return out


def local_extent(parts: list[Part]) -> tuple[float, float, float]:
    """(dx, dy, dz) of the parts' bounds in their own frame (yaw 0), metres."""
    pts = np.concatenate([p.footprint_xy() for p in parts])
    top = max(p.z_range[1] for p in parts)
    span = pts.max(0) - pts.min(0)
    return float(span[0]), float(span[1]), float(top)


def jitter(rng: np.random.Generator, rgb, amount: float = 0.08) -> tuple[float, float, float]:
    """Per-instance colour variation: a shared brightness change and a small per-channel one."""
    c = np.asarray(rgb, float) / (255.0 if max(rgb) > 1.0 else 1.0)
    c = c * rng.uniform(1 - 1.5 * amount, 1 + 1.5 * amount) + rng.normal(0, amount / 2, 3)
    return tuple(np.clip(c, 0.0, 1.0).tolist())
