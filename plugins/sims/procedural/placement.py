"""Placement rules: against walls, beside and in front of other objects, on supports, on walls.

Footprints are checked on a fine occupancy grid (0.05 m): an object must stand inside its room's
usable floor (the room minus the wall thickness), off other footprints and out of the door zones
(a door's width plus margins, 0.9 m deep on both sides), so furniture never blocks a door.
Object yaws are multiples of 90 degrees, so footprints are axis-aligned rectangles.
"""

from __future__ import annotations

import math

import numpy as np

from aecnav_plugins.sims.procedural.floorplan import FloorPlan
from aecnav_plugins.sims.procedural.objects import BUILDERS
from aecnav_plugins.sims.procedural.parts import Instance, Part, local_extent, place

FINE_M = 0.05
WALL_HALF_M = 0.06
DOOR_ZONE_DEPTH_M = 0.9


class Placer:
    """Keeps the floor occupancy of one house while its rooms are furnished."""

    def __init__(self, plan: FloorPlan, rng: np.random.Generator):
        self.plan, self.rng = plan, rng
        k = int(round(1.0 / FINE_M))
        self.room_fine = np.repeat(np.repeat(plan.grid, k, 0), k, 1).astype(np.int16)  # (rows, cols) room per fine cell
        # usable: every cell within the wall half-thickness (plus 1 cell) has the same room label
        # (cells whose centre lies within the wall's half thickness; the outside counts as another label)
        size = 2 * int(math.ceil(WALL_HALF_M / FINE_M - 0.5)) + 1
        padded = np.pad(self.room_fine, size, constant_values=-1)
        from scipy import ndimage  # here: its import (half a second) is not paid by a process that builds no house

        same = ndimage.maximum_filter(padded, size) == ndimage.minimum_filter(padded, size)
        self.usable = same[size:-size, size:-size] & (self.room_fine >= 0)
        self.occ = np.zeros_like(self.usable)
        self.keepout = np.zeros_like(self.usable)
        self.reserved = np.zeros_like(self.usable)  # access zones in front of furniture
        for _, _, p0, p1 in plan.doors:
            lo = np.minimum(p0, p1) - 0.15
            hi = np.maximum(p0, p1) + 0.15
            if abs(p0[0] - p1[0]) < 1e-6:  # vertical wall: the zone extends in x
                lo[0], hi[0] = p0[0] - DOOR_ZONE_DEPTH_M, p0[0] + DOOR_ZONE_DEPTH_M
            else:
                lo[1], hi[1] = p0[1] - DOOR_ZONE_DEPTH_M, p0[1] + DOOR_ZONE_DEPTH_M
            self._mark(self.keepout, lo, hi)
        self.instances: list[Instance] = []
        self.hung: list[tuple[np.ndarray, np.ndarray]] = []
        self.on_top: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}

    # ---------------------------------------------------------------- grid helpers
    def _slices(self, lo, hi):
        r0, c0 = int(math.floor(lo[1] / FINE_M)), int(math.floor(lo[0] / FINE_M))
        r1, c1 = int(math.ceil(hi[1] / FINE_M)), int(math.ceil(hi[0] / FINE_M))
        return slice(max(r0, 0), max(r1, 0)), slice(max(c0, 0), max(c1, 0)), (r0 < 0 or c0 < 0 or r1 > self.occ.shape[0] or c1 > self.occ.shape[1])

    def _mark(self, grid, lo, hi):
        rs, cs, _ = self._slices(lo, hi)
        grid[rs, cs] = True

    def free(self, room: int, lo, hi, margin: float = 0.04, ignore_reserved: bool = False) -> bool:
        """True when the rectangle [lo, hi] (xy metres) is usable floor of ``room``, unoccupied, off door zones
        and (unless ``ignore_reserved``) off the access zones of furniture placed before."""
        rs, cs, out = self._slices(np.asarray(lo) - margin, np.asarray(hi) + margin)
        if out or rs.stop <= rs.start or cs.stop <= cs.start:
            return False
        return bool(np.all(self.usable[rs, cs]) and np.all(self.room_fine[rs, cs] == room)
                    and not self.occ[rs, cs].any() and not self.keepout[rs, cs].any()
                    and (ignore_reserved or not self.reserved[rs, cs].any()))

    # ---------------------------------------------------------------- instances
    def _make(self, category, room, parts_local, x, y, z, yaw, support=0) -> Instance:
        inst = Instance(len(self.instances) + 1, category, room, (float(x), float(y), float(z)), float(yaw),
                        place(parts_local, x, y, z, yaw), support)
        self.instances.append(inst)
        return inst

    def _footprint(self, parts_local, x, y, yaw):
        pts = np.concatenate([p.footprint_xy() for p in place(parts_local, x, y, 0.0, yaw)])
        return pts.min(0), pts.max(0)

    def try_at(self, category, room, x, y, yaw, parts=None, access_m: float = 0.0, ignore_reserved: bool = False,
               margin: float = 0.04) -> Instance | None:
        """Put ``category`` on the floor at (x, y, yaw) if its footprint is free.

        ``access_m`` > 0 also needs a free strip that deep in front of it, and reserves that strip, so
        later furniture leaves the object reachable (its view points exist)."""
        parts = parts if parts is not None else BUILDERS[category](self.rng)
        lo, hi = self._footprint(parts, x, y, yaw)
        if not self.free(room, lo, hi, margin=margin, ignore_reserved=ignore_reserved):
            return None
        if access_m > 0:
            f = np.array([math.cos(yaw), math.sin(yaw)]).round()
            a_lo = np.where(f > 0, hi, np.where(f < 0, lo - access_m, lo))
            a_hi = np.where(f > 0, hi + access_m, np.where(f < 0, lo, hi))
            if not self.free(room, a_lo, a_hi, margin=0.0, ignore_reserved=True):
                return None
            self._mark(self.reserved, a_lo, a_hi)
        self._mark(self.occ, lo - 0.02, hi + 0.02)
        return self._make(category, room, parts, x, y, 0.0, yaw)

    def wall_runs(self, room: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Straight wall runs of ``room``: (p0, p1, inward normal), metres, on the wall centreline."""
        g = self.plan.grid
        pad = np.pad(g, 1, constant_values=-1)
        me = pad == room
        runs = []
        for d, (dr, dc) in enumerate(((0, 1), (0, -1), (1, 0), (-1, 0))):
            edge = me & ~np.roll(np.roll(pad == room, -dr, 0), -dc, 1)
            idx = np.argwhere(edge)
            normal = np.array([-dc, -dr], float)
            keyed = sorted((int(c), int(r)) for r, c in idx) if dr == 0 else sorted((int(r), int(c)) for r, c in idx)
            i = 0
            while i < len(keyed):  # merge consecutive cells along the wall into one run
                j = i
                while j + 1 < len(keyed) and keyed[j + 1][0] == keyed[i][0] and keyed[j + 1][1] == keyed[j][1] + 1:
                    j += 1
                if dr == 0:  # wall is vertical (x = const), cells run along y (rows)
                    r0, r1, c = keyed[i][1] - 1, keyed[j][1], keyed[i][0] - 1
                    x = c + (1.0 if dc == 1 else 0.0)
                    runs.append((np.array([x, float(r0)]), np.array([x, float(r1)]), normal))
                else:
                    c0, c1, r = keyed[i][1] - 1, keyed[j][1], keyed[i][0] - 1
                    yv = r + (1.0 if dr == 1 else 0.0)
                    runs.append((np.array([float(c0), yv]), np.array([float(c1), yv]), normal))
                i = j + 1
        return runs

    def against_wall(self, category, room, tries: int = 40, parts=None, gap: float = 0.04, access_m: float = 0.45) -> Instance | None:
        """Back against a wall of ``room``, facing into it."""
        runs = self.wall_runs(room)
        lengths = np.array([np.linalg.norm(r[1] - r[0]) for r in runs])
        parts = parts if parts is not None else BUILDERS[category](self.rng)
        dx, dy, _ = local_extent(parts)
        back = -min(float(p.footprint_xy()[:, 0].min()) for p in parts)
        for _ in range(tries):
            i = self.rng.choice(len(runs), p=lengths / lengths.sum())
            p0, p1, n = runs[i]
            u = (p1 - p0) / lengths[i]
            if lengths[i] < dy + 0.1:
                continue
            s = self.rng.uniform(dy / 2 + 0.05, lengths[i] - dy / 2 - 0.05)
            xy = p0 + u * s + n * (WALL_HALF_M + gap + back)
            inst = self.try_at(category, room, xy[0], xy[1], math.atan2(n[1], n[0]), parts, access_m=access_m)
            if inst is not None:
                return inst
        return None

    def relative(self, anchor: Instance, category, forward: float, left: float, turn: float = 0.0, parts=None,
                 access_m: float = 0.0, ignore_reserved: bool = False):
        """At (forward, left) metres in ``anchor``'s frame, facing anchor yaw + turn (a deliberate grouping
        may stand in the anchor's access zone: ``ignore_reserved``)."""
        parts = parts if parts is not None else BUILDERS[category](self.rng)
        c, s = math.cos(anchor.yaw), math.sin(anchor.yaw)
        x = anchor.position[0] + c * forward - s * left
        y = anchor.position[1] + s * forward + c * left
        # groupings set their own gaps, so only a token margin here (cells are 5 cm)
        return self.try_at(category, anchor.room_id, x, y, anchor.yaw + turn, parts, access_m, ignore_reserved, margin=0.0)

    def beside(self, anchor: Instance, category, gap: float = 0.05) -> Instance | None:
        """Next to ``anchor`` along the same wall (left or right side, at random)."""
        parts = BUILDERS[category](self.rng)
        a_dy = local_extent([_unplace(p, anchor) for p in anchor.parts])[1]
        dy = local_extent(parts)[1]
        back_a = -min(float(_unplace(p, anchor).footprint_xy()[:, 0].min()) for p in anchor.parts)
        back = -min(float(p.footprint_xy()[:, 0].min()) for p in parts)
        for side in self.rng.permutation([-1, 1]):
            inst = self.relative(anchor, category, back - back_a, side * (a_dy / 2 + dy / 2 + gap), parts=parts, access_m=0.45)
            if inst is not None:
                return inst
        return None

    def on(self, support: Instance, category, parts=None, z_top: float | None = None, tries: int = 20) -> Instance | None:
        """On top of ``support`` (its highest part unless ``z_top``), off the other objects on it."""
        parts = parts if parts is not None else BUILDERS[category](self.rng)
        lo_s, hi_s = support.bounds()
        z = hi_s[2] if z_top is None else z_top
        for _ in range(tries):
            yaw = support.yaw
            fl, fh = self._footprint(parts, 0, 0, yaw)
            span = (hi_s[:2] - lo_s[:2]) - (fh - fl) - 0.04
            if np.any(span < 0):
                return None
            xy = lo_s[:2] + 0.02 - fl + self.rng.random(2) * span
            lo, hi = fl + xy, fh + xy
            others = self.on_top.setdefault(support.id, [])
            if any(np.all(lo < oh) and np.all(ol < hi) for ol, oh in others):
                continue
            others.append((lo, hi))
            return self._make(category, support.room_id, parts, xy[0], xy[1], z, yaw, support.id)
        return None

    def hang(self, category, room, z: float, tries: int = 20) -> Instance | None:
        """On a wall of ``room`` at height z (pictures, towels, wall-mounted TVs)."""
        runs = self.wall_runs(room)
        lengths = np.array([np.linalg.norm(r[1] - r[0]) for r in runs])
        parts = BUILDERS[category](self.rng)
        dy = local_extent(parts)[1]
        for _ in range(tries):
            i = self.rng.choice(len(runs), p=lengths / lengths.sum())
            p0, p1, n = runs[i]
            if lengths[i] < dy + 0.3:
                continue
            s = self.rng.uniform(dy / 2 + 0.1, lengths[i] - dy / 2 - 0.1)
            u = (p1 - p0) / lengths[i]
            xy = p0 + u * s + n * (WALL_HALF_M + 0.005)
            lo, hi = self._footprint(parts, xy[0], xy[1], math.atan2(n[1], n[0]))
            rs, cs, out = self._slices(lo + n * 0.06 - 0.05, hi + n * 0.06 + 0.05)
            if out or self.keepout[rs, cs].any():
                continue
            if any(np.all(lo < oh[:2] + 0.1) and np.all(ol[:2] - 0.1 < hi) for ol, oh in self.hung):
                continue
            # not in front of tall furniture standing at this wall
            if self.occ[rs, cs].any() and z < 2.0:
                tall = [j for j in self.instances if j.room_id == room and j.bounds()[1][2] > z - 0.05 and j.support_id == 0]
                if any(np.all(lo - 0.1 < t.bounds()[1][:2]) and np.all(t.bounds()[0][:2] < hi + 0.1) for t in tall):
                    continue
            self.hung.append((np.array([*lo, z]), np.array([*hi, z])))
            return self._make(category, room, parts, xy[0], xy[1], z, math.atan2(n[1], n[0]))
        return None


def _unplace(p: Part, inst: Instance) -> Part:
    """A part of ``inst`` moved back into the instance's own frame."""
    c, s = math.cos(-inst.yaw), math.sin(-inst.yaw)
    dx, dy = p.center[0] - inst.position[0], p.center[1] - inst.position[1]
    return Part(p.kind, (c * dx - s * dy, s * dx + c * dy, p.center[2] - inst.position[2]), p.size, p.color, p.tex, p.yaw - inst.yaw)
