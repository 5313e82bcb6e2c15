"""The renderers' observations are pinned: RGB, depth, instance and room ids of fixed poses in three
stored houses, at 160 x 120 and 640 x 480, rasterised, ray cast adaptively and one ray per pixel, equal the recorded frames
bit for bit on the CPU they were recorded on (``frames_golden.py`` records them), and within float
rounding on another one."""

import numpy as np
import pytest

from aecnav_plugins.sims.procedural.glrender import gl_available
from tests.sims.frames_golden import CPU, FRAMES, differences, frames, host_cpu, load_houses


@pytest.fixture(scope="module")
def rendered():
    return frames(load_houses())


@pytest.fixture(scope="module")
def golden():
    with np.load(FRAMES) as d:
        return {k: d[k] for k in d.files}


def test_fixture_covers_three_houses_both_resolutions_and_both_renderers(golden):
    keys = {k.rsplit("/", 2)[0] for k in golden}
    assert {k.split("/")[0] for k in keys} == {"seed0-house000", "seed0-house005", "seed0-house007"}
    assert {k.split("/", 1)[1] for k in keys} == {"160x120/adaptive", "640x480/adaptive", "640x480/full", "160x120/raster",
                                                 "640x480/raster"}
    assert len(golden) >= 4 * 120


def test_every_frame_equals_the_recorded_one(rendered, golden):
    recorded_on, here = CPU.read_text().strip(), host_cpu()
    exact = recorded_on == here
    if not gl_available()[0]:  # the rasteriser's frames are not made here: compare the ray caster's
        golden = {k: v for k, v in golden.items() if "/raster/" not in k}
    assert sorted(rendered) == sorted(golden)
    bad = [f"{k}: {why}" for k, want in golden.items() if (why := differences(rendered[k], want, k, exact))]
    how = "bit for bit" if exact else "within rounding"
    where = f"recorded on {recorded_on}, running on {here}, compared {how}"
    assert not bad, f"{len(bad)} of {len(golden)} arrays changed ({where}):\n" + "\n".join(bad[:20])


def _frame(shape=(120, 160)):
    rng = np.random.default_rng(0)
    return {"rgb": rng.integers(0, 256, (*shape, 3), dtype=np.uint8),
            "depth_m": rng.uniform(0.5, 5.0, shape).astype(np.float32),
            "instance_ids": rng.integers(-1, 40, shape).astype(np.int32)}


def test_another_cpus_rounding_passes_and_a_real_change_does_not():
    want = _frame()
    # what a CPU without AVX-512 gave on the fixture: depth a few float32 ulps off nearly everywhere,
    # a handful of shaded pixels near a threshold, ids the same
    depth = want["depth_m"] + np.float32(4e-7) * np.sign(np.random.default_rng(1).standard_normal(want["depth_m"].shape)).astype(np.float32)
    rgb = want["rgb"].copy()
    rgb[5, 7] = 255 - rgb[5, 7]
    for k in want:
        assert differences(want[k], want[k], k, exact=True) is None
    assert differences(depth, want["depth_m"], "h/r/m/depth_m", exact=False) is None
    assert differences(rgb, want["rgb"], "h/r/m/rgb", exact=False) is None
    assert differences(depth, want["depth_m"], "h/r/m/depth_m", exact=True) is not None
    assert differences(rgb, want["rgb"], "h/r/m/rgb", exact=True) is not None
    # changes a code change would make: depth off by a millimetre, ids moved, the shading brighter
    assert differences(want["depth_m"] + np.float32(1e-3), want["depth_m"], "h/r/m/depth_m", exact=False) is not None
    ids = want["instance_ids"].copy()
    ids[0, 0] += 1
    assert differences(ids, want["instance_ids"], "h/r/m/instance_ids", exact=False) is not None
    brighter = np.clip(want["rgb"].astype(np.int16) + 3, 0, 255).astype(np.uint8)
    assert differences(brighter, want["rgb"], "h/r/m/rgb", exact=False) is not None
    assert differences(want["rgb"][:-1], want["rgb"], "h/r/m/rgb", exact=False) is not None
