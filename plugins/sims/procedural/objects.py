"""Object builders: one function per category, each a few primitives with realistic sizes.

A builder takes a numpy Generator and returns parts in the object's frame (origin at the footprint
centre on the floor, front = +x). Shapes differ per category on purpose (a chair has legs and a back,
a bench a long board and no back, a stool a round seat, a sofa a padded block with arms), so that
silhouettes carry the category as they do in real images, while confusable pairs stay close.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from aecnav_plugins.sims.procedural.parts import (
    TEX_FABRIC, TEX_METAL, TEX_PLAIN, TEX_SCREEN, TEX_WOOD, Part, box, cyl, jitter, sphere,
)

WOOD = [(150, 105, 60), (110, 75, 45), (190, 150, 100), (80, 55, 35), (205, 180, 140)]
FABRIC = [(120, 130, 150), (150, 60, 55), (90, 110, 80), (200, 190, 170), (70, 70, 80), (170, 140, 90), (60, 90, 130)]
WHITE = [(235, 235, 230), (245, 245, 245), (225, 228, 232)]
METAL = [(160, 165, 170), (90, 95, 100), (200, 200, 205), (40, 40, 45)]
DARK = [(25, 25, 30), (40, 40, 45), (15, 18, 25)]
VIVID = [(200, 60, 60), (60, 120, 200), (230, 200, 60), (80, 170, 110), (230, 140, 60), (160, 90, 180)]
GREEN = [(60, 130, 50), (40, 100, 40), (90, 150, 60), (50, 115, 75)]
POT = [(170, 90, 60), (220, 220, 215), (60, 60, 65), (150, 130, 110)]


def _c(rng: np.random.Generator, palette, amount: float = 0.08):
    return jitter(rng, palette[rng.integers(len(palette))], amount)


def chair(rng):
    w, seat_h = rng.uniform(0.42, 0.5), rng.uniform(0.43, 0.48)
    wood, cloth = _c(rng, WOOD), _c(rng, FABRIC)
    legs = [box(sx * (w / 2 - 0.03), sy * (w / 2 - 0.03), 0, 0.04, 0.04, seat_h, wood, TEX_WOOD) for sx in (-1, 1) for sy in (-1, 1)]
    return legs + [box(0, 0, seat_h, w, w, 0.05, cloth, TEX_FABRIC),
                   box(-w / 2 + 0.02, 0, seat_h + 0.05, 0.04, w, rng.uniform(0.4, 0.5), wood, TEX_WOOD)]


def armchair(rng):
    w, cloth = rng.uniform(0.75, 0.9), _c(rng, FABRIC)
    return [box(0, 0, 0.05, 0.8, w, 0.37, cloth, TEX_FABRIC), box(-0.3, 0, 0.42, 0.2, w, 0.45, cloth, TEX_FABRIC),
            box(0.05, w / 2 - 0.08, 0.42, 0.7, 0.16, 0.2, cloth, TEX_FABRIC), box(0.05, -w / 2 + 0.08, 0.42, 0.7, 0.16, 0.2, cloth, TEX_FABRIC)]


def sofa(rng):
    w, d, cloth = rng.uniform(1.7, 2.4), rng.uniform(0.85, 0.95), _c(rng, FABRIC)
    return [box(0, 0, 0.08, d, w, 0.35, cloth, TEX_FABRIC), box(-d / 2 + 0.11, 0, 0.43, 0.22, w, 0.42, cloth, TEX_FABRIC),
            box(0.05, w / 2 - 0.1, 0.43, d - 0.1, 0.2, 0.2, cloth, TEX_FABRIC), box(0.05, -w / 2 + 0.1, 0.43, d - 0.1, 0.2, 0.2, cloth, TEX_FABRIC),
            box(0, 0, 0, d - 0.1, w - 0.1, 0.08, _c(rng, DARK), TEX_PLAIN)]


def bench(rng):
    w, h, wood = rng.uniform(1.1, 1.6), rng.uniform(0.42, 0.48), _c(rng, WOOD)
    parts = [box(0, 0, h, 0.38, w, 0.05, wood, TEX_WOOD)]
    parts += [box(0, sy * (w / 2 - 0.08), 0, 0.34, 0.05, h, wood, TEX_WOOD) for sy in (-1, 1)]
    if rng.random() < 0.3:  # a padded bench: a cushion strip on top
        parts.append(box(0, 0, h + 0.05, 0.36, w - 0.05, 0.05, _c(rng, FABRIC), TEX_FABRIC))
    return parts


def stool(rng):
    h, r, metal = rng.choice([0.46, 0.65, 0.75]), rng.uniform(0.15, 0.19), _c(rng, METAL)
    return [cyl(0, 0, 0, 0.18, 0.03, metal, TEX_METAL), cyl(0, 0, 0.03, 0.025, h - 0.08, metal, TEX_METAL),
            cyl(0, 0, h - 0.05, r, 0.05, _c(rng, FABRIC + WOOD), TEX_FABRIC), cyl(0, 0, 0.25, r * 0.8, 0.02, metal, TEX_METAL)]


def seating(rng):  # MP3D "seating": an ottoman / pouf
    cloth = _c(rng, FABRIC)
    if rng.random() < 0.5:
        return [cyl(0, 0, 0, rng.uniform(0.25, 0.32), 0.42, cloth, TEX_FABRIC)]
    s = rng.uniform(0.5, 0.7)
    return [box(0, 0, 0.05, s, s, 0.37, cloth, TEX_FABRIC), box(0, 0, 0, s - 0.1, s - 0.1, 0.05, _c(rng, DARK))]


def table(rng, kind: str | None = None):
    kind = kind or rng.choice(["dining", "coffee", "side"])
    d, w, h = {"dining": (rng.uniform(0.8, 1.0), rng.uniform(1.2, 1.8), 0.75), "coffee": (0.6, rng.uniform(0.9, 1.2), 0.42),
               "side": (0.45, 0.45, 0.55)}[kind]
    wood = _c(rng, WOOD)
    legs = [box(sx * (d / 2 - 0.05), sy * (w / 2 - 0.05), 0, 0.05, 0.05, h - 0.04, wood, TEX_WOOD) for sx in (-1, 1) for sy in (-1, 1)]
    return legs + [box(0, 0, h - 0.04, d, w, 0.04, wood, TEX_WOOD)]


def desk(rng):
    w, wood = rng.uniform(1.1, 1.5), _c(rng, WOOD + WHITE)
    return [box(0, 0, 0.72, 0.7, w, 0.03, wood, TEX_WOOD), box(0, w / 2 - 0.02, 0, 0.66, 0.03, 0.72, wood, TEX_WOOD),
            box(0, -w / 2 + 0.22, 0, 0.6, 0.4, 0.72, wood, TEX_WOOD), box(0.31, -w / 2 + 0.22, 0.5, 0.02, 0.36, 0.15, _c(rng, DARK))]


def bed(rng):
    w, wood, sheet = rng.choice([0.95, 1.4, 1.6, 1.8]), _c(rng, WOOD), _c(rng, WHITE + FABRIC)
    return [box(0, 0, 0.1, 2.05, w + 0.06, 0.22, wood, TEX_WOOD), box(0.02, 0, 0.32, 1.98, w, 0.22, _c(rng, WHITE), TEX_FABRIC),
            box(0.25, 0, 0.54, 1.45, w + 0.02, 0.04, sheet, TEX_FABRIC), box(-1.0, 0, 0, 0.06, w + 0.06, rng.uniform(0.9, 1.2), wood, TEX_WOOD),
            box(0, 0, 0, 1.9, w - 0.1, 0.1, _c(rng, DARK))]


def nightstand(rng):
    wood = _c(rng, WOOD + WHITE)
    return [box(0, 0, 0.08, 0.4, 0.45, 0.47, wood, TEX_WOOD), box(0.205, 0, 0.32, 0.01, 0.38, 0.16, _c(rng, WOOD), TEX_WOOD),
            box(0, 0, 0, 0.36, 0.41, 0.08, _c(rng, DARK))]


def chest_of_drawers(rng):
    w, h, wood = rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.1), _c(rng, WOOD + WHITE)
    parts = [box(0, 0, 0.06, 0.48, w, h - 0.06, wood, TEX_WOOD), box(0, 0, 0, 0.44, w - 0.04, 0.06, _c(rng, DARK))]
    n = 3 if h < 0.95 else 4
    for i in range(n):
        z = 0.1 + i * (h - 0.12) / n
        parts.append(box(0.245, 0, z, 0.01, w - 0.08, (h - 0.12) / n - 0.03, jitter(rng, wood, 0.04), TEX_WOOD))
        parts.append(box(0.255, 0, z + 0.08, 0.02, 0.12, 0.02, _c(rng, METAL), TEX_METAL))
    return parts


def cabinet(rng, tall: bool | None = None, width: float | None = None):
    tall = rng.random() < 0.5 if tall is None else tall
    w = rng.uniform(0.7, 1.1) if width is None else width
    h, wood = (rng.uniform(1.7, 2.0) if tall else rng.uniform(0.5, 0.7)), _c(rng, WOOD + WHITE)
    parts = [box(0, 0, 0, 0.45, w, h, wood, TEX_WOOD)]
    for sy in (-1, 1):
        parts.append(box(0.228, sy * w / 4, 0.04, 0.006, w / 2 - 0.03, h - 0.08, jitter(rng, wood, 0.05), TEX_WOOD))
        parts.append(box(0.235, sy * 0.05, h * 0.5, 0.02, 0.02, 0.12, _c(rng, METAL), TEX_METAL))
    return parts


def bookshelf(rng):
    w, h, wood = rng.uniform(0.7, 1.2), rng.uniform(1.5, 2.0), _c(rng, WOOD)
    parts = [box(-0.14, 0, 0, 0.02, w, h, wood, TEX_WOOD)] + [box(0, sy * (w / 2 - 0.01), 0, 0.3, 0.02, h, wood, TEX_WOOD) for sy in (-1, 1)]
    for z in np.linspace(0.02, h - 0.02, 5):
        parts.append(box(0, 0, z, 0.3, w, 0.02, wood, TEX_WOOD))
    for z in np.linspace(0.04, h - 0.4, 4):  # rows of books in several colours
        y = -w / 2 + 0.04
        while y < w / 2 - 0.12:
            t = rng.uniform(0.03, 0.08)
            parts.append(box(0, y + t / 2, z, 0.22, t, rng.uniform(0.18, 0.28), _c(rng, VIVID, 0.15)))
            y += t + 0.005
    return parts


def plant(rng):
    pot_r, pot_h, green = rng.uniform(0.12, 0.22), rng.uniform(0.25, 0.45), _c(rng, GREEN, 0.1)
    parts = [cyl(0, 0, 0, pot_r, pot_h, _c(rng, POT)), cyl(0, 0, pot_h, 0.02, 0.3, (0.35, 0.25, 0.15))]
    for _ in range(rng.integers(3, 6)):
        a, rr = rng.uniform(0, 2 * np.pi), rng.uniform(0, pot_r)
        parts.append(sphere(rr * np.cos(a), rr * np.sin(a), pot_h + rng.uniform(0.25, 0.75), rng.uniform(0.14, 0.26), jitter(rng, green, 0.08), TEX_FABRIC))
    return parts


def lamp(rng):
    h, metal = rng.uniform(1.4, 1.7), _c(rng, METAL)
    return [cyl(0, 0, 0, 0.15, 0.03, metal, TEX_METAL), cyl(0, 0, 0.03, 0.015, h - 0.3, metal, TEX_METAL),
            cyl(0, 0, h - 0.3, 0.2, 0.3, _c(rng, WHITE + [(230, 210, 170)]), TEX_FABRIC)]


def toilet(rng):
    white = _c(rng, WHITE, 0.03)
    return [cyl(0.08, 0, 0, 0.16, 0.38, white), cyl(0.1, 0, 0.38, 0.2, 0.03, white), box(-0.2, 0, 0.38, 0.18, 0.42, 0.4, white),
            box(-0.13, 0, 0.36, 0.3, 0.24, 0.04, white)]


def sink(rng):
    white = _c(rng, WHITE, 0.03)
    if rng.random() < 0.5:  # vanity unit
        return [box(0, 0, 0, 0.48, 0.6, 0.78, _c(rng, WOOD + WHITE), TEX_WOOD), box(0.02, 0, 0.78, 0.5, 0.62, 0.08, white),
                cyl(-0.18, 0, 0.86, 0.02, 0.18, _c(rng, METAL), TEX_METAL)]
    return [cyl(0, 0, 0, 0.09, 0.75, white), box(0.03, 0, 0.72, 0.42, 0.52, 0.14, white), cyl(-0.15, 0, 0.86, 0.02, 0.16, _c(rng, METAL), TEX_METAL)]


def kitchen_sink(rng):  # a basin set into a counter: it stands on the counter top
    steel = _c(rng, METAL[:1] + METAL[2:3], 0.03)
    return [box(0, 0, 0, 0.45, 0.6, 0.03, steel, TEX_METAL), box(0, 0, 0, 0.36, 0.5, 0.035, jitter(rng, (60, 62, 66), 0.02)),
            cyl(-0.18, 0, 0.0, 0.02, 0.3, steel, TEX_METAL), box(-0.1, 0, 0.28, 0.2, 0.03, 0.03, steel, TEX_METAL)]


def bathtub(rng):
    w, white = rng.uniform(1.5, 1.7), _c(rng, WHITE, 0.03)
    return [box(0, 0, 0, 0.75, w, 0.1, white), box(0.33, 0, 0.1, 0.08, w, 0.45, white), box(-0.33, 0, 0.1, 0.08, w, 0.45, white),
            box(0, w / 2 - 0.04, 0.1, 0.58, 0.08, 0.45, white), box(0, -w / 2 + 0.04, 0.1, 0.58, 0.08, 0.45, white),
            box(0, 0, 0.1, 0.58, w - 0.16, 0.02, jitter(rng, (200, 215, 225), 0.03))]


def shower(rng):
    steel, glass = _c(rng, METAL), jitter(rng, (185, 210, 215), 0.03)
    return [box(0, 0, 0, 0.9, 0.9, 0.08, _c(rng, WHITE, 0.03)), box(0, 0.44, 0.08, 0.9, 0.02, 1.9, glass),
            box(0.44, -0.1, 0.08, 0.02, 0.7, 1.9, glass), cyl(-0.4, 0, 0.08, 0.015, 1.95, steel, TEX_METAL), cyl(-0.3, 0, 1.95, 0.1, 0.03, steel, TEX_METAL)]


def towel(rng):  # hangs on a wall: the builder's z is the top of the bar
    colour = _c(rng, VIVID + WHITE, 0.1)
    w = rng.uniform(0.35, 0.6)
    return [box(0.03, 0, -rng.uniform(0.5, 0.8), 0.03, w, 0.6, colour, TEX_FABRIC), box(0.03, 0, -0.02, 0.04, w + 0.15, 0.02, _c(rng, METAL), TEX_METAL)]


def tv_monitor(rng):
    w = rng.uniform(0.9, 1.4)
    h = w * 0.58
    return [box(0, 0, 0, 0.2, 0.3, 0.03, _c(rng, DARK)), box(-0.02, 0, 0.03, 0.04, 0.06, 0.06, _c(rng, DARK)),
            box(0, 0, 0.08, 0.05, w, h, _c(rng, DARK, 0.03)), box(0.026, 0, 0.1, 0.002, w - 0.04, h - 0.04, (0.08, 0.1, 0.14), TEX_SCREEN)]


def computer_monitor(rng):
    w = rng.uniform(0.45, 0.65)
    h = w * 0.6
    return [box(0, 0, 0, 0.18, 0.22, 0.02, _c(rng, DARK + METAL[:1])), box(-0.03, 0, 0.02, 0.03, 0.05, 0.12, _c(rng, DARK)),
            box(0, 0, 0.12, 0.04, w, h, _c(rng, DARK + METAL[:1], 0.03)), box(0.021, 0, 0.135, 0.002, w - 0.03, h - 0.03, (0.1, 0.12, 0.16), TEX_SCREEN)]


def microwave(rng):
    body = _c(rng, WHITE + METAL)
    return [box(0, 0, 0, 0.36, 0.5, 0.3, body, TEX_METAL), box(0.181, 0.05, 0.05, 0.004, 0.32, 0.2, (0.1, 0.11, 0.13), TEX_SCREEN),
            box(0.181, -0.19, 0.05, 0.004, 0.08, 0.2, _c(rng, DARK))]


def refrigerator(rng):
    body = _c(rng, WHITE + METAL[:1] + METAL[2:3], 0.04)
    return [box(0, 0, 0, 0.7, 0.75, 1.8, body, TEX_METAL), box(0.352, 0, 1.15, 0.006, 0.73, 0.01, _c(rng, DARK)),
            box(0.36, 0.3, 1.25, 0.03, 0.03, 0.35, _c(rng, METAL), TEX_METAL), box(0.36, 0.3, 0.6, 0.03, 0.03, 0.4, _c(rng, METAL), TEX_METAL)]


def printer(rng):
    body = _c(rng, WHITE + [(60, 60, 65)], 0.04)
    return [box(-0.02, 0, 0, 0.34, 0.42, 0.2, body, TEX_PLAIN), box(0.13, 0, 0.07, 0.1, 0.28, 0.02, jitter(rng, (245, 245, 245), 0.01)),
            box(0.152, 0, 0.13, 0.004, 0.32, 0.03, _c(rng, DARK)), box(-0.06, 0.13, 0.2, 0.12, 0.1, 0.01, (0.2, 0.5, 0.3), TEX_SCREEN)]


def coffee_machine(rng):
    body = _c(rng, DARK + METAL + [(170, 30, 30)])
    return [box(-0.03, 0, 0, 0.28, 0.24, 0.36, body, TEX_METAL), box(0.08, 0, 0, 0.12, 0.2, 0.03, _c(rng, METAL), TEX_METAL),
            box(0.09, 0, 0.25, 0.12, 0.12, 0.06, _c(rng, DARK)), cyl(0.08, 0, 0.03, 0.045, 0.09, jitter(rng, (230, 230, 225), 0.02))]


def water_dispenser(rng):
    body = _c(rng, WHITE, 0.03)
    return [box(0, 0, 0, 0.32, 0.32, 1.0, body), box(0.162, 0, 0.55, 0.004, 0.2, 0.2, _c(rng, DARK)),
            cyl(0.17, -0.05, 0.7, 0.015, 0.05, (0.2, 0.3, 0.9)), cyl(0.17, 0.05, 0.7, 0.015, 0.05, (0.9, 0.2, 0.2)),
            cyl(0, 0, 1.0, 0.13, 0.42, jitter(rng, (120, 170, 230), 0.05), TEX_SCREEN)]


def trash_can(rng):
    c = _c(rng, METAL + DARK + [(80, 120, 80)])
    if rng.random() < 0.6:
        r, h = rng.uniform(0.12, 0.18), rng.uniform(0.35, 0.6)
        return [cyl(0, 0, 0, r, h, c, TEX_METAL), cyl(0, 0, h, r + 0.01, 0.03, jitter(rng, c, 0.05), TEX_METAL)]
    s, h = rng.uniform(0.25, 0.35), rng.uniform(0.4, 0.65)
    return [box(0, 0, 0, s, s, h, c, TEX_METAL), box(0, 0, h, s + 0.02, s + 0.02, 0.03, jitter(rng, c, 0.05))]


def picture(rng):  # hangs on a wall: z is the bottom edge
    w, h = rng.uniform(0.35, 1.0), rng.uniform(0.3, 0.8)
    frame = _c(rng, WOOD + DARK + [(200, 170, 60)])
    parts = [box(0, 0, 0, 0.03, w, h, frame, TEX_WOOD)]
    for i in range(3):  # a few colour fields: a painting or a photograph
        parts.append(box(0.017, rng.uniform(-w / 4, w / 4), 0.05 + i * (h - 0.1) / 3, 0.004, w * rng.uniform(0.4, 0.85), (h - 0.1) / 3, _c(rng, VIVID + GREEN, 0.2)))
    return parts


def cushion(rng):
    s, c = rng.uniform(0.35, 0.48), _c(rng, VIVID + FABRIC, 0.1)
    return [box(0, 0, 0, 0.14, s, s * 0.9, c, TEX_FABRIC)]


def counter(rng, length: float | None = None):
    length = rng.uniform(1.2, 2.6) if length is None else length
    base, top = _c(rng, WOOD + WHITE), _c(rng, METAL[:1] + [(60, 60, 60), (220, 215, 205)], 0.04)
    parts = [box(-0.02, 0, 0.08, 0.58, length, 0.78, base, TEX_WOOD), box(0, 0, 0.86, 0.62, length, 0.04, top, TEX_METAL),
             box(-0.04, 0, 0, 0.52, length - 0.02, 0.08, _c(rng, DARK))]
    for y in np.arange(-length / 2 + 0.3, length / 2 - 0.1, 0.6):
        parts.append(box(0.265, y, 0.15, 0.006, 0.56, 0.65, jitter(rng, base, 0.04), TEX_WOOD))
    return parts


def fireplace(rng):
    w, stone, dark = rng.uniform(1.2, 1.6), _c(rng, WHITE + [(160, 150, 140), (120, 70, 50)], 0.05), (0.08, 0.07, 0.07)
    return [box(0, 0, 0, 0.5, w + 0.3, 0.06, stone), box(-0.05, w / 2 - 0.1, 0.06, 0.35, 0.2, 1.0, stone), box(-0.05, -w / 2 + 0.1, 0.06, 0.35, 0.2, 1.0, stone),
            box(-0.05, 0, 0.75, 0.35, w, 0.31, stone), box(0.0, 0, 1.06, 0.45, w + 0.2, 0.06, jitter(rng, stone, 0.06)),
            box(-0.17, 0, 0.06, 0.1, w - 0.4, 0.69, dark), sphere(-0.05, 0, 0.15, 0.12, (0.85, 0.4, 0.1))]


def gym_equipment(rng):
    dark, metal = _c(rng, DARK), _c(rng, METAL)
    if rng.random() < 0.5:  # treadmill
        return [box(0, 0, 0, 1.6, 0.7, 0.2, dark), box(0.05, 0, 0.2, 1.4, 0.5, 0.01, (0.15, 0.15, 0.15), TEX_FABRIC),
                box(0.72, 0.3, 0.2, 0.06, 0.06, 1.0, metal, TEX_METAL), box(0.72, -0.3, 0.2, 0.06, 0.06, 1.0, metal, TEX_METAL),
                box(0.72, 0, 1.15, 0.2, 0.7, 0.12, dark)]
    return [box(0, 0, 0, 1.0, 0.5, 0.06, dark), box(-0.25, 0, 0.06, 0.08, 0.08, 0.7, metal, TEX_METAL), box(-0.25, 0, 0.76, 0.3, 0.25, 0.08, dark, TEX_FABRIC),
            box(0.3, 0, 0.06, 0.08, 0.08, 1.0, metal, TEX_METAL), box(0.33, 0, 1.06, 0.1, 0.5, 0.04, metal, TEX_METAL), cyl(0.05, 0, 0.2, 0.2, 0.1, dark)]


def clothes(rng):  # a clothes rack with hanging garments
    metal = _c(rng, METAL)
    parts = [box(0, sy * 0.55, 0, 0.4, 0.04, 0.03, metal, TEX_METAL) for sy in (-1, 1)]
    parts += [cyl(0, sy * 0.55, 0.03, 0.015, 1.55, metal, TEX_METAL) for sy in (-1, 1)] + [box(0, 0, 1.55, 0.03, 1.14, 0.03, metal, TEX_METAL)]
    for y in np.linspace(-0.45, 0.45, rng.integers(4, 8)):
        parts.append(box(0, y, rng.uniform(0.7, 0.95), rng.uniform(0.25, 0.4), 0.06, rng.uniform(0.55, 0.8), _c(rng, VIVID + FABRIC, 0.12), TEX_FABRIC))
    return parts


BUILDERS: dict[str, Callable[[np.random.Generator], list[Part]]] = {
    "chair": chair, "armchair": armchair, "sofa": sofa, "bench": bench, "stool": stool, "seating": seating, "table": table,
    "desk": desk, "bed": bed, "nightstand": nightstand, "chest_of_drawers": chest_of_drawers, "cabinet": cabinet,
    "bookshelf": bookshelf, "plant": plant, "lamp": lamp, "toilet": toilet, "sink": sink, "bathtub": bathtub, "shower": shower,
    "towel": towel, "tv_monitor": tv_monitor, "computer_monitor": computer_monitor, "microwave": microwave,
    "refrigerator": refrigerator, "printer": printer, "coffee_machine": coffee_machine, "water_dispenser": water_dispenser,
    "trash_can": trash_can, "picture": picture, "cushion": cushion, "counter": counter, "fireplace": fireplace,
    "gym_equipment": gym_equipment, "clothes": clothes,
}
"""Category name -> builder. ``kitchen_sink`` builds a category-"sink" basin set into a counter."""

CATEGORIES: tuple[str, ...] = tuple(sorted(BUILDERS))
"""Every category the world can contain (HM3D 6, MP3D 21, real-world targets and distractor-only ones)."""
