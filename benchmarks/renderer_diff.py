"""Where the rasteriser's frames and the ray caster's differ, at the same camera poses.

    python benchmarks/renderer_diff.py [--layout hm3d --houses 10 --poses 40 --width 160 --height 120 --seed 0
                                        --every-pixel]

For the first episode of each of the first ``--houses`` houses of the set (``--layout hm3d``: the
HM3D-sized set; ``flat``: the default set), renders ``--poses`` seeded navigable poses with a random
heading through both renderers (``sim.renderer: raster`` and ``raycast`` with its default
every-other-pixel casts; ``--every-pixel`` casts every pixel) and counts the pixels whose instance ids differ, whose depths differ by more
than 2 cm, and the goal's pixels in each; then the category pairs (rasteriser's, ray caster's) of the
pixels whose ids differ, most frequent first ("0": nothing, a wall or the floor). Ends with one JSON
line. Needs OpenGL through EGL (the rasteriser); CPU only.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import numpy as np

from aecnav_cli.datasets.frames import level_camera_pose
from aecnav_plugins.sims.procedural.glrender import GLRenderer, make_renderer
from aecnav_plugins.sims.procedural.settings import ProceduralSettings
from aecnav_plugins.sims.procedural.world import ProceduralWorld


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layout", default="hm3d", choices=["flat", "hm3d"])
    ap.add_argument("--houses", type=int, default=10)
    ap.add_argument("--poses", type=int, default=40)
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--every-pixel", action="store_true", help="the ray caster casts every pixel (sim.adaptive_rays: false)")
    a = ap.parse_args()
    extra = dict(num_scenes=50, episodes_per_scene=2) if a.layout == "hm3d" else {}
    s = ProceduralSettings(layout=a.layout, width=a.width, height=a.height, **extra)
    world = ProceduralWorld(s)
    firsts: dict[str, object] = {}
    for ep in world.episodes():
        firsts.setdefault(ep.scene_id, ep)
    rng = np.random.default_rng(a.seed)
    n = dict(pixels=0, ids_differ=0, depth_differs=0, goal_pixels_raster=0, goal_pixels_raycast=0)
    pairs: Counter = Counter()
    for ep in list(firsts.values())[: a.houses]:
        scene = world.scene(ep.scene_id)
        raster = scene.renderer
        if not isinstance(raster, GLRenderer):
            raise SystemExit("error: the rasteriser needs OpenGL 3.3 through EGL, which this machine lacks")
        raycast = make_renderer("raycast", scene.mesh, scene.house.grid, 0, s.adaptive_rays and not a.every_pixel)
        cells = np.argwhere(scene.nav.navigable)
        goal_ids = np.array(sorted(int(g.object_id) for g in scene.goals(ep.object_category)), np.int64)
        names = scene.categories
        for _ in range(a.poses):
            x, y = scene.nav.to_xy(cells[rng.integers(len(cells))][None])[0]
            pose = level_camera_pose(x, y, s.camera_height, rng.uniform(-np.pi, np.pi))
            fa, fb = raster.render(world.camera, pose), raycast.render(world.camera, pose)
            ia, ib = np.asarray(fa["instance_ids"]), np.asarray(fb["instance_ids"])
            differ = ia != ib
            n["pixels"] += ia.size
            n["ids_differ"] += int(differ.sum())
            n["depth_differs"] += int((np.abs(np.asarray(fa["depth_m"]) - np.asarray(fb["depth_m"])) > 0.02).sum())
            n["goal_pixels_raster"] += int(np.isin(ia, goal_ids).sum())
            n["goal_pixels_raycast"] += int(np.isin(ib, goal_ids).sum())
            pairs.update((names.get(int(i), str(i)), names.get(int(j), str(j))) for i, j in zip(ia[differ], ib[differ]))
    cast = "every pixel cast" if a.every_pixel else "every other pixel cast"
    print(f"{a.houses} houses x {a.poses} poses at {a.width}x{a.height} ({a.layout}; ray caster: {cast}):")
    print(f"  instance ids differ at {100 * n['ids_differ'] / n['pixels']:.4f} % of pixels, depth (> 2 cm) at "
          f"{100 * n['depth_differs'] / n['pixels']:.4f} %; goal pixels {n['goal_pixels_raster']} (raster) / "
          f"{n['goal_pixels_raycast']} (ray caster)")
    for (ra, rb), count in pairs.most_common(10):
        print(f"  {count:6d}  raster {ra} / ray caster {rb}")
    print(json.dumps({**n, "pairs": [[ra, rb, c] for (ra, rb), c in pairs.most_common(25)]}))


if __name__ == "__main__":
    main()
