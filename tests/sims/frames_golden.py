"""Golden frames of the embedded renderer: fixed houses and poses, recorded once, compared by a test.

The houses are stored as their JSON specs (``data/golden_houses/``), so a change to the procedural
generator does not move the fixture; what the fixture pins is mesh building, both renderers (the
OpenGL rasteriser, the default, and the ray caster with its adaptive refinement) and shading.
Re-record only for an intended change of the images:

    python -m tests.sims.frames_golden   # rewrites tests/sims/data/golden_frames.npz
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"
HOUSES = DATA / "golden_houses"
FRAMES = DATA / "golden_frames.npz"
CPU = DATA / "golden_frames.cpu.txt"
"""The CPU the fixture was recorded on: numba compiles the fastmath kernels for the host, so another
instruction set (no FMA, say) may round differently; a failure message names both CPUs."""
GOLDEN_HOUSES = ((0, 0), (0, 5), (0, 7))
"""(seed, index) of the default-set houses in the fixture: 4, 5 and 8 rooms."""
CHANNELS = ("rgb", "depth_m", "instance_ids", "room_ids")


def load_houses():
    """The fixture's houses, {name: House}, from their stored JSON specs."""
    from aecnav_plugins.sims.procedural.house import House

    return {p.name.split(".")[0]: House.load(p) for p in sorted(HOUSES.glob("*.house.json"))}


def poses(house) -> list[tuple[float, float, float]]:
    """(x, y, yaw) house-frame camera positions: each room's centre, three headings, one of them axis-aligned."""
    out = []
    for room in house.rooms:
        rc = np.argwhere(house.grid == room.id)
        cy, cx = rc.mean(0) + 0.5
        for k in range(3):
            out.append((float(cx), float(cy), 0.0 if k == 0 else k * 2 * math.pi / 3 + 0.3))
    return out


def frames(houses: dict) -> dict[str, np.ndarray]:
    """Every fixture frame as ``{f"{house}/{res}/{mode}/{pose}/{channel}": array}``.

    160 x 120 at every pose with adaptive rays, 640 x 480 at the first pose of each room with adaptive
    rays and at one pose per house with one ray per pixel; the rasteriser (mode ``raster``) at 160 x 120
    at every pose and 640 x 480 at two poses per house, where OpenGL through EGL is available.
    """
    from aecnav_plugins.sims.procedural.glrender import gl_available, make_renderer
    from aecnav_plugins.sims.procedural.scene import full_height_walls

    from aecnav_cli.kinds import CameraIntrinsics
    from aecnav_plugins.sims.procedural.mesh import build_mesh
    from aecnav_plugins.sims.procedural.render import Renderer
    from aecnav_cli.datasets.frames import level_camera_pose

    small, full = CameraIntrinsics.from_hfov(160, 120, 79.0, 0.5, 5.0), CameraIntrinsics.from_hfov(640, 480, 79.0, 0.5, 5.0)
    out: dict[str, np.ndarray] = {}
    for name, house in houses.items():
        mesh = build_mesh(house)
        adaptive, exact = Renderer(mesh, house.grid, 1, True), Renderer(mesh, house.grid, 1, False)
        raster = make_renderer("raster", mesh, house.grid, 1, True, full_height_walls(house), house.wall_height) if gl_available()[0] else None
        for i, (x, y, yaw) in enumerate(poses(house)):
            T = level_camera_pose(x, y, 0.88, yaw)
            jobs = [("160x120", "adaptive", adaptive, small)]
            if i % 3 == 0:
                jobs.append(("640x480", "adaptive", adaptive, full))
            if i == 1:
                jobs.append(("640x480", "full", exact, full))
            if raster is not None:
                jobs.append(("160x120", "raster", raster, small))
                if i in (1, 6):
                    jobs.append(("640x480", "raster", raster, full))
            for res, mode, renderer, cam in jobs:
                f = renderer.render(cam, T)
                for ch in CHANNELS:
                    out[f"{name}/{res}/{mode}/{i}/{ch}"] = np.array(f[ch])
    return out


def host_cpu() -> str:
    """LLVM's name of this CPU, whether it has the FMA and AVX-512 instructions numba may use, and the OpenGL
    driver (llvmpipe compiles the shaders for the host too, and another Mesa may round differently)."""
    import llvmlite.binding as llvm

    from aecnav_plugins.sims.procedural.glrender import gl_available, gl_context

    feats = llvm.get_host_cpu_features()
    gl = gl_context().info["GL_VERSION"] if gl_available()[0] else "none"
    return f"{llvm.get_host_cpu_name()} fma={bool(feats.get('fma'))} avx512f={bool(feats.get('avx512f'))} gl={gl}"


DEPTH_ROUNDING_M = 1e-5
"""On another CPU, depth may differ by float32 rounding (seen: at most 1e-6 m, znver3 against rocketlake)."""
RGB_ROUNDING = 2
"""... and a colour channel by this much (the shading's rounding) ..."""
RGB_FLIPS = 5e-4
"""... except on at most this fraction of the pixels, where a value near a shading threshold falls on
the other side of it (seen: at most 4 pixels of a 640 x 480 frame, 1.6e-4 of a 160 x 120 one)."""


def differences(got: np.ndarray, want: np.ndarray, key: str, exact: bool) -> str | None:
    """Why ``got`` is not the recorded ``want`` of fixture key ``key``, or None when it is.

    exact: bit for bit (the CPU the fixture was recorded on); otherwise ids must still be equal, and
    depth and colour may differ by the rounding of another instruction set (the constants above).
    """
    if got.dtype != want.dtype or got.shape != want.shape:
        return f"{got.dtype}{got.shape} instead of {want.dtype}{want.shape}"
    if np.array_equal(got, want):
        return None
    diff = np.abs(got.astype(np.float64) - want.astype(np.float64))
    summary = f"{np.count_nonzero(diff)} px differ, max {diff.max():.3g}"
    if exact:
        return summary
    channel = key.rsplit("/", 1)[1]
    if channel == "depth_m" and diff.max() <= DEPTH_ROUNDING_M:
        return None
    if channel == "rgb":
        flips = np.count_nonzero(diff.max(axis=-1) > RGB_ROUNDING)
        if flips <= RGB_FLIPS * diff.shape[0] * diff.shape[1]:
            return None
        summary += f", {flips} px by more than {RGB_ROUNDING}"
    return summary


def record() -> Path:
    """Store the houses' specs and their frames as rendered by the code of today (atomically)."""
    from aecnav_plugins.sims.procedural.house import generate_house

    HOUSES.mkdir(parents=True, exist_ok=True)
    for seed, index in GOLDEN_HOUSES:
        generate_house(seed, index).save(HOUSES / f"seed{seed}-house{index:03d}.house.json")
    data = frames(load_houses())
    fd, tmp = tempfile.mkstemp(dir=DATA, suffix=".npz")
    os.close(fd)
    np.savez_compressed(tmp, **data)
    os.replace(tmp, FRAMES)
    CPU.write_text(host_cpu() + "\n")
    return FRAMES


if __name__ == "__main__":
    p = record()
    print(f"{p}: {p.stat().st_size / 1e6:.2f} MB")
