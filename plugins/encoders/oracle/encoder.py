"""OracleEncoder: scene and patch scores computed from ground truth, shaped like C-RADIO cosines.

Scene score = base + w_prior * prior + w_goal * (goal pixel share, saturating) + noise, where the
prior mixes the room types in view (how likely the goal is in such a room) with the strongest object
co-occurrence in view. Patch scores = background (lifted a little by the prior) + smooth and white
noise + per-patch coverage of goal-like pixels x a noisy peak, where "goal-like" is the category's
similarity to the goal prompt (so confusers raise spurious peaks), shrunk with distance; now and
then a random spurious peak. It reads ``Observation.truth``; the method never does.
"""

from __future__ import annotations

import zlib

import cv2
import numpy as np

from aecnav_cli.kinds import Encoder, Features, Observation
from aecnav_plugins.detectors.oracle.similarity import normalize, similarity
from aecnav_plugins.encoders.oracle.prior import near_prior, room_prior
from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings

class OracleEncoder(Encoder):
    """Encoder backend ``oracle``."""

    def __init__(self, settings: OracleEncoderSettings | None = None):
        self.settings = settings or OracleEncoderSettings()
        self.goal = ""
        self._rng = np.random.default_rng(0)
        self._g: dict[str, float] = {}

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        self.goal = normalize(goal)
        self._rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(("encoder|" + self.goal).encode())])
        self._g.clear()

    def _goal_likeness(self, category: str) -> float:
        if category not in self._g:
            g = similarity(category, self.goal)
            self._g[category] = g if g >= self.settings.min_similarity else 0.0
        return self._g[category]

    def semantic_prior(self, obs: Observation) -> float:
        """Prior in [0, 1] that the goal is in or near what the frame shows (rooms and objects)."""
        s, truth = self.settings, obs.truth
        k = s.truth_stride
        rooms = truth.extra.get("room_ids")
        types = truth.extra.get("room_types", {})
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
                obj_term = max(obj_term, near_prior(self.goal, cat))
        return s.prior_room_weight * room_term + (1.0 - s.prior_room_weight) * obj_term

    def encode(self, obs: Observation) -> Features:
        if obs.truth is None:
            raise ValueError("the oracle encoder needs ground truth (Observation.truth): use it with a simulator")
        s, rng, truth = self.settings, self._rng, obs.truth
        ids = truth.instance_ids
        k = s.truth_stride
        ids_s, depth_s = ids[::k, ::k].ravel(), obs.depth_m[::k, ::k].ravel()
        n = max(int(ids.max()) + 1, max(truth.categories, default=0) + 1)
        counts = np.bincount(ids_s, minlength=n)
        valid = depth_s > 0
        mean_d = np.bincount(ids_s[valid], weights=depth_s[valid], minlength=n) / np.maximum(np.bincount(ids_s[valid], minlength=n), 1)
        lut = np.zeros(n, np.float32)
        goal_share = 0.0
        for i in np.flatnonzero(counts):
            cat = truth.categories.get(int(i))
            if i == 0 or cat is None:
                continue
            g = self._goal_likeness(cat)
            if g > 0:
                far = np.clip((mean_d[i] - s.falloff_start_m) / max(s.falloff_end_m - s.falloff_start_m, 1e-6), 0.0, 1.0)
                lut[i] = g * (1.0 - s.distance_falloff * far)
                goal_share += g * g * counts[i] / ids_s.size
        coverage = cv2.resize(lut[ids], (s.patch_cols, s.patch_rows), interpolation=cv2.INTER_AREA)
        prior = self.semantic_prior(obs)
        smooth = cv2.resize(rng.normal(0.0, s.patch_lowfreq_std, (6, 6)).astype(np.float32), (s.patch_cols, s.patch_rows),
                            interpolation=cv2.INTER_LINEAR)
        patch = (s.patch_bg_mean + s.patch_prior_gain * prior + smooth
                 + rng.normal(0.0, s.patch_noise_std, (s.patch_rows, s.patch_cols))
                 + coverage * rng.normal(s.goal_peak_mean, s.goal_peak_std)).astype(np.float32)
        if rng.random() < s.spurious_rate:
            patch[rng.integers(s.patch_rows), rng.integers(s.patch_cols)] += rng.uniform(s.spurious_min, s.spurious_max)
        scene = (s.scene_base + s.scene_prior_weight * prior + s.scene_goal_weight * min(1.0, goal_share / s.scene_goal_saturation)
                 + rng.normal(0.0, s.scene_noise_std))
        return Features(float(np.clip(scene, 0.0, 1.0)), patch, {"image_size": ids.shape, "semantic_prior": prior})
