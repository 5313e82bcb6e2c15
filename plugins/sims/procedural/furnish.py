"""Room recipes: what stands in each room type, and where.

Probabilities are rough frequencies of real homes. Confusable pairs are placed together on
purpose, because that is where real detectors fail: armchairs and sofas beside chairs, benches at
dining tables and at the foot of beds, stools at kitchen islands, the sink beside the toilet,
monitors and microwaves in the rooms where TVs are sought.
"""

from __future__ import annotations

import math

import numpy as np

from aecnav_plugins.sims.procedural.objects import cabinet, counter, kitchen_sink, table
from aecnav_plugins.sims.procedural.parts import local_extent
from aecnav_plugins.sims.procedural.placement import Placer


def _maybe(rng, p: float) -> bool:
    return bool(rng.random() < p)


def _n(rng, lo: int, hi: int) -> int:
    return int(rng.integers(lo, hi + 1))


def _wall_items(pl: Placer, room: int, items: list[tuple[str, float]]) -> None:
    for cat, p in items:
        if _maybe(pl.rng, p):
            pl.against_wall(cat, room)


def _pictures(pl: Placer, room: int, lo: int, hi: int) -> None:
    for _ in range(_n(pl.rng, lo, hi)):
        pl.hang("picture", room, pl.rng.uniform(1.2, 1.6))


def _room_center(pl: Placer, room: int) -> np.ndarray:
    cells = np.argwhere(pl.plan.grid == room)
    return cells.mean(0)[::-1] + 0.5


def _dining_group(pl: Placer, room: int, bench_p: float) -> None:
    """A table in the open, chairs around it; one long side may get a bench instead (chair/bench confusion)."""
    rng = pl.rng
    c = _room_center(pl, room)
    parts = table(rng, "dining")
    for _ in range(15):
        yaw = float(rng.choice([0.0, math.pi / 2]))
        t = pl.try_at("table", room, c[0] + rng.normal(0, 0.4), c[1] + rng.normal(0, 0.4), yaw, parts)
        if t is not None:
            break
    else:
        return
    d, w, _ = local_extent(parts)  # d across the table (local x), w along it (local y)
    bench_side = rng.choice([-1, 1]) if _maybe(rng, bench_p) else 0
    for side in (-1, 1):  # the long sides, at local x = -d/2 and +d/2
        if side == bench_side:
            pl.relative(t, "bench", side * (d / 2 + 0.3), 0.0)
            continue
        n = 1 if w < 1.3 else 2 if w < 1.7 else 3
        for k in range(n):
            pl.relative(t, "chair", side * (d / 2 + 0.32), (k - (n - 1) / 2) * (w / n), turn=math.pi if side > 0 else 0.0)
    for end in (-1, 1):  # chairs at the table's ends face along -end * y
        if _maybe(rng, 0.4):
            pl.relative(t, "chair", 0.0, end * (w / 2 + 0.32), turn=-end * math.pi / 2)


def _desk(pl: Placer, room: int, printer_p: float) -> None:
    """A desk against a wall, its chair, usually a monitor (tv/monitor confusion), sometimes a printer."""
    rng = pl.rng
    desk = pl.against_wall("desk", room)
    if desk is None:
        return
    pl.relative(desk, "chair", 0.68, 0.0, turn=math.pi, ignore_reserved=True)
    if _maybe(rng, 0.85):
        pl.on(desk, "computer_monitor")
    if _maybe(rng, printer_p):
        pl.on(desk, "printer")


def _living_room(pl: Placer, r: int) -> None:
    rng = pl.rng
    sofa = pl.against_wall("sofa", r)
    if sofa is not None:
        for _ in range(_n(rng, 0, 3)):
            pl.on(sofa, "cushion", z_top=0.43)
        if _maybe(rng, 0.7):
            pl.relative(sofa, "table", 1.05, 0.0, parts=table(rng, "coffee"), ignore_reserved=True)
        if _maybe(rng, 0.5):
            pl.beside(sofa, "armchair")
        if _maybe(rng, 0.3):
            pl.beside(sofa, "chair")
    if _maybe(rng, 0.75):
        stand = pl.against_wall("cabinet", r, parts=cabinet(rng, tall=False, width=rng.uniform(1.3, 1.8)))
        if stand is not None:
            pl.on(stand, "tv_monitor")
    elif _maybe(rng, 0.6):
        pl.hang("tv_monitor", r, rng.uniform(0.95, 1.15))
    _wall_items(pl, r, [("armchair", 0.4), ("plant", 0.7), ("plant", 0.3), ("lamp", 0.4), ("fireplace", 0.3),
                        ("bookshelf", 0.3), ("bench", 0.2), ("chair", 0.5), ("gym_equipment", 0.08), ("trash_can", 0.1)])
    if _maybe(rng, 0.25):  # a home-office corner
        _desk(pl, r, printer_p=0.4)
    if _maybe(rng, 0.3):
        c = _room_center(pl, r)
        pl.try_at("seating", r, c[0] + rng.normal(0, 0.6), c[1] + rng.normal(0, 0.6), 0.0)
    _pictures(pl, r, 1, 3)


def _kitchen(pl: Placer, r: int) -> None:
    rng = pl.rng
    for k in range(_n(rng, 1, 2)):
        c = pl.against_wall("counter", r, parts=counter(rng))
        if c is None:
            continue
        if k == 0 and _maybe(rng, 0.9):
            pl.on(c, "sink", parts=kitchen_sink(rng))
        for cat, p in (("coffee_machine", 0.6), ("microwave", 0.6), ("plant", 0.1), ("trash_can", 0.05)):
            if _maybe(rng, p):
                pl.on(c, cat)
        if _maybe(rng, 0.3):  # a stool at the counter (stool/chair confusion)
            pl.relative(c, "stool", 0.55, rng.uniform(-0.4, 0.4), ignore_reserved=True)
    _wall_items(pl, r, [("refrigerator", 0.8), ("trash_can", 0.7), ("water_dispenser", 0.3), ("cabinet", 0.3), ("plant", 0.2)])
    if _maybe(rng, 0.4):  # an island with bar stools (stool/chair confusion)
        cen = _room_center(pl, r)
        parts = counter(rng, rng.uniform(1.2, 1.8))
        isl = pl.try_at("counter", r, cen[0] + rng.normal(0, 0.3), cen[1] + rng.normal(0, 0.3), float(rng.choice([0, math.pi / 2])), parts)
        if isl is not None:
            length = local_extent(parts)[1]
            for k in range(_n(rng, 2, 3)):
                pl.relative(isl, "stool", 0.62, (k - 1) * min(0.55, length / 3))
    elif _maybe(rng, 0.7):
        _dining_group(pl, r, bench_p=0.3)
    _pictures(pl, r, 0, 1)


def _dining_room(pl: Placer, r: int) -> None:
    _dining_group(pl, r, bench_p=0.4)
    _wall_items(pl, r, [("cabinet", 0.6), ("plant", 0.6), ("chest_of_drawers", 0.2), ("lamp", 0.2), ("bench", 0.15),
                        ("trash_can", 0.1), ("armchair", 0.15)])
    _pictures(pl, r, 1, 2)


def _bedroom(pl: Placer, r: int) -> None:
    rng = pl.rng
    bed = pl.against_wall("bed", r)
    if bed is not None:
        for _ in range(_n(rng, 1, 2)):
            pl.on(bed, "cushion", z_top=0.54)
        for _ in range(_n(rng, 0, 2)):
            pl.beside(bed, "nightstand", gap=0.08)
        if _maybe(rng, 0.35):  # a bench at the foot of the bed (bench/sofa/chair confusion)
            pl.relative(bed, "bench", 1.3, 0.0, ignore_reserved=True)
    _wall_items(pl, r, [("chest_of_drawers", 0.6), ("cabinet", 0.5), ("plant", 0.35), ("clothes", 0.25), ("lamp", 0.2),
                        ("trash_can", 0.15), ("armchair", 0.2), ("gym_equipment", 0.08), ("seating", 0.2)])
    if _maybe(rng, 0.4):
        _desk(pl, r, printer_p=0.3)
    if _maybe(rng, 0.25):
        stand = pl.against_wall("cabinet", r, parts=cabinet(rng, tall=False, width=rng.uniform(1.3, 1.8)))
        if stand is not None:
            pl.on(stand, "tv_monitor")
    _pictures(pl, r, 1, 2)


def _bathroom(pl: Placer, r: int) -> None:
    rng = pl.rng
    toilet = pl.against_wall("toilet", r, tries=80, access_m=0.3)
    sink = pl.beside(toilet, "sink", gap=0.15) if toilet is not None and _maybe(rng, 0.7) else None
    if sink is None:
        pl.against_wall("sink", r, tries=80, access_m=0.3)
    _wall_items(pl, r, [("bathtub", 0.5), ("shower", 0.4), ("trash_can", 0.6), ("plant", 0.15), ("cabinet", 0.15)])
    for _ in range(_n(rng, 1, 2)):
        pl.hang("towel", r, rng.uniform(1.1, 1.5))
    _pictures(pl, r, 0, 1)


def _office(pl: Placer, r: int) -> None:
    rng = pl.rng
    _desk(pl, r, printer_p=0.4)
    if _maybe(rng, 0.5):
        stand = pl.against_wall("cabinet", r, parts=cabinet(rng, tall=False, width=rng.uniform(1.3, 1.8)))
        if stand is not None:
            pl.on(stand, "printer" if _maybe(rng, 0.85) else "microwave")
    _wall_items(pl, r, [("bookshelf", 0.6), ("cabinet", 0.4), ("trash_can", 0.7), ("water_dispenser", 0.35), ("plant", 0.5),
                        ("armchair", 0.2), ("stool", 0.15), ("chair", 0.3), ("gym_equipment", 0.1), ("bench", 0.1), ("lamp", 0.2)])
    _pictures(pl, r, 1, 2)


def _hallway(pl: Placer, r: int) -> None:
    _wall_items(pl, r, [("bench", 0.45), ("plant", 0.4), ("cabinet", 0.4), ("trash_can", 0.2), ("water_dispenser", 0.15),
                        ("clothes", 0.25), ("lamp", 0.15), ("seating", 0.15), ("stool", 0.1)])
    _pictures(pl, r, 1, 3)


RECIPES = {"living_room": _living_room, "kitchen": _kitchen, "dining_room": _dining_room, "bedroom": _bedroom,
           "bathroom": _bathroom, "office": _office, "hallway": _hallway}
"""Room type -> furnishing function."""


def furnish(pl: Placer) -> None:
    """Furnish every room of ``pl``'s plan, largest rooms first (they take the big pieces)."""
    areas = np.bincount(pl.plan.grid[pl.plan.grid >= 0].ravel(), minlength=len(pl.plan.room_types))
    for r in np.argsort(-areas, kind="stable"):
        RECIPES[pl.plan.room_types[r]](pl, int(r))
