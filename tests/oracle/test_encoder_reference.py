"""The oracle encoder's fast paths (the strided images taken once, the bincount in place of a sort,
the goal coverage gathered into a kept buffer) against the plain numpy code they replaced: bit for
bit the same features on random frames with many instances, rooms and goal-like things."""

import numpy as np
import pytest

from aecnav_cli.kinds import Observation, Truth
from aecnav_plugins.encoders.oracle import encoder as E
from aecnav_plugins.encoders.oracle.prior import near_prior, room_prior
from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings
from aecnav_plugins.detectors.oracle.similarity import normalize
from tests.oracle.frames import CAM

import zlib

CATEGORIES = ["chair", "armchair", "table", "sofa", "towel", "bed", "plant", "sink", "Coffee Machine", "stool"]
ROOM_TYPES = ["bedroom", "kitchen", "living_room", "bathroom", "office", "hallway"]


class _Reference(E.OracleEncoder):
    """The encoder with the statistics written as they were before the fast paths (per-statistic
    strided copies, ``np.unique``, fancy indexing)."""

    def _gather(self, lut, ids):
        return lut[ids]

    def _view_error(self, obs, view=None):
        truth, k = obs.truth, self.settings.truth_stride
        ids = truth.instance_ids[::k, ::k].ravel().astype(np.int64)
        rooms = truth.extra.get("room_ids")
        if rooms is not None:
            r = rooms[::k, ::k].ravel().astype(np.int64)
            things = np.where(ids > 0, ids, np.where(r >= 0, -2 - r, 0))
        else:
            things = ids
        keys, counts = np.unique(things, return_counts=True)
        if rooms is not None:
            keys, counts = keys[keys != 0], counts[keys != 0]
        scene = str(truth.extra.get("scene_id", ""))
        return float(sum(c * self._offset(scene, int(t)) for t, c in zip(keys, counts)) / ids.size)

    def _view_rng(self, obs, view=None):
        truth, k = obs.truth, self.settings.truth_stride
        h = zlib.crc32(np.ascontiguousarray(truth.instance_ids[::k, ::k]).tobytes())
        rooms = truth.extra.get("room_ids")
        if rooms is not None:
            h = zlib.crc32(np.ascontiguousarray(rooms[::k, ::k]).tobytes(), h)
        h = zlib.crc32(str(truth.extra.get("scene_id", "")).encode(), h)
        return np.random.default_rng([h, self._goal_crc])

    def semantic_prior(self, obs, view=None):
        s, truth = self.settings, obs.truth
        k = s.truth_stride
        rooms = truth.extra.get("room_ids")
        types = truth.extra.get("room_types", {})
        if self._uniform:
            return float(room_prior(self.goal, ""))
        room_term = 0.0
        if rooms is not None:
            r = rooms[::k, ::k].ravel()
            r = r[r >= 0]
            if len(r):
                counts = np.bincount(r)
                nz = np.flatnonzero(counts)
                room_term = float(sum(counts[i] * room_prior(self.goal, types.get(int(i), "")) for i in nz) / counts.sum())
        ids = truth.instance_ids[::k, ::k].ravel()
        counts = np.bincount(ids)
        total = ids.size
        obj_term = 0.0
        for i in np.flatnonzero(counts[1:] >= s.min_object_share * total) + 1:
            cat = truth.categories.get(int(i))
            if cat is not None:
                obj_term = max(obj_term, near_prior(self.goal, normalize(cat)))
        return s.prior_room_weight * room_term + (1.0 - s.prior_room_weight) * obj_term


def _random_frame(rng: np.random.Generator, rooms: bool, id_base: int) -> Observation:
    """Blocks of instances (some ids far above the rest, some with no category) over rooms (some -1)."""
    h, w = CAM.height, CAM.width
    ids = np.zeros((h, w), np.int32)
    depth = rng.uniform(0.3, 6.0, (h, w)).astype(np.float32)
    depth[rng.random((h, w)) < 0.05] = 0.0  # invalid depths
    cats = {}
    for _ in range(int(rng.integers(0, 12))):
        r0, c0 = int(rng.integers(0, h - 4)), int(rng.integers(0, w - 4))
        i = int(rng.integers(1, 40)) + (id_base if rng.random() < 0.3 else 0)
        ids[r0:r0 + int(rng.integers(1, 50)), c0:c0 + int(rng.integers(1, 70))] = i
        if rng.random() < 0.85:
            cats[i] = CATEGORIES[int(rng.integers(len(CATEGORIES)))]
    room = np.repeat(rng.integers(-1, 5, (1, w // 20)), 20, axis=1).repeat(h, axis=0).astype(np.int16)
    extra = {"room_types": {i: ROOM_TYPES[i % len(ROOM_TYPES)] for i in range(5)}, "scene_id": f"s{int(rng.integers(3))}"}
    if rooms:
        extra["room_ids"] = room
    return Observation(np.zeros((h, w, 3), np.uint8), depth, CAM, np.eye(4), 0.0, Truth(ids, cats, extra))


@pytest.mark.parametrize("noise_model", ["visible", "iid"])
@pytest.mark.parametrize("rooms", [True, False])
def test_fast_statistics_give_the_reference_features_bit_for_bit(noise_model, rooms):
    rng = np.random.default_rng(7)
    settings = OracleEncoderSettings(noise_model=noise_model)
    fast, ref = E.OracleEncoder(settings), _Reference(settings)
    goal_like = 0
    for n in range(60):
        goal = ["chair", "bed", "sink", "coffee_machine"][n % 4]
        if n % 15 == 0:
            fast.reset(goal, [], n)
            ref.reset(goal, [], n)
        obs = _random_frame(rng, rooms, id_base=[0, 500, 3_000_000][n % 3])
        a, b = fast.encode(obs), ref.encode(obs)
        assert a.scene_score == b.scene_score, n
        assert a.patch_scores.dtype == b.patch_scores.dtype and np.array_equal(a.patch_scores, b.patch_scores), n
        assert a.shared["semantic_prior"] == b.shared["semantic_prior"], n
        goal_like += int(b.patch_scores.max() > 0.1)
    assert goal_like >= 10  # the coverage path (gather and resize) ran, not only the empty view


def test_sorted_counts_is_unique_with_counts():
    rng = np.random.default_rng(3)
    for values in (rng.integers(-7, 30, 500), rng.integers(0, 5_000_000, 50), np.zeros(0, np.int64), np.array([-2, -2, 9])):
        keys, counts = E._sorted_counts(values)
        k_ref, c_ref = np.unique(values, return_counts=True)
        assert np.array_equal(keys, k_ref) and np.array_equal(counts, c_ref)
