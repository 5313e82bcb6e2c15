"""OracleDetector: ground-truth instances, returned with the errors a real prompted segmenter makes.

For each visible instance related to a prompt: missed with probability ``p_miss``; otherwise one
score per prompt, ``floor + (true - floor) * similarity(category, prompt)`` plus a per-instance bias
and per-frame noise, shrunk with distance and truncation; the goal score is the goal prompt's, the
confuser score the best over the confuser prompts. Each frame may add one false positive. Masks come
from the instance image with a ragged boundary. It reads ``Observation.truth``; the method never does.
"""

from __future__ import annotations

import zlib

import cv2
import numpy as np
from numba import njit

from aecnav_cli.kinds import Detection, Detector, Features, Observation
from aecnav_plugins.detectors.oracle.settings import OracleDetectorSettings
from aecnav_plugins.detectors.oracle.similarity import normalize, similarity

_KERNEL = np.ones((3, 3), np.uint8)


def ragged(mask: np.ndarray, p_flip: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W) bool mask with each pixel of its 1-pixel inner/outer boundary band flipped with probability p_flip."""
    if p_flip <= 0:
        return mask
    m8 = mask.astype(np.uint8)
    band = (cv2.dilate(m8, _KERNEL) != cv2.erode(m8, _KERNEL))
    out = mask.copy()
    idx = np.flatnonzero(band)
    flip = idx[rng.random(len(idx)) < p_flip]
    out.flat[flip] = ~out.flat[flip]
    return out


@njit(cache=True, nogil=True)
def instance_stats(ids, depth):
    """One pass over an (H, W) instance image and its depth: per instance id its pixels, the sum
    (float64, in pixel order, as ``np.bincount`` adds) and count of its valid (> 0) depths, and its
    pixel box (row min, row max, col min, col max; inclusive)."""
    h, w = ids.shape
    lo, hi = 0, 0  # a min and max with no branch that leaves the loop, so the pass vectorises
    for i in range(h):
        for j in range(w):
            lo = min(lo, ids[i, j])
            hi = max(hi, ids[i, j])
    if lo < 0:
        raise ValueError("instance ids must be >= 0 (0 is structure)")
    n = hi + 1
    counts = np.zeros(n, np.int64)
    depth_sum = np.zeros(n)
    depth_n = np.zeros(n, np.int64)
    box = np.empty((n, 4), np.int64)
    box[:, 0] = box[:, 2] = 1 << 40
    box[:, 1] = box[:, 3] = -1
    # run by run along each row (an instance covers runs of pixels): its depths still add in pixel
    # order, in a register, and its count and box change once a run, not once a pixel
    for i in range(h):
        j = 0
        while j < w:
            v = ids[i, j]
            j0 = j
            total = depth_sum[v]
            valid = depth_n[v]
            while j < w and ids[i, j] == v:
                d = depth[i, j]
                if d > 0:
                    total += np.float64(d)
                    valid += 1
                j += 1
            depth_sum[v] = total
            depth_n[v] = valid
            counts[v] += j - j0
            if i < box[v, 0]:
                box[v, 0] = i
            if i > box[v, 1]:
                box[v, 1] = i
            if j0 < box[v, 2]:
                box[v, 2] = j0
            if j - 1 > box[v, 3]:
                box[v, 3] = j - 1
    return counts, depth_sum, depth_n, box


def box_of(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """Pixel box (x0, y0, x1, y1) of a mask, or None when empty."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)


class OracleDetector(Detector):
    """Detector backend ``oracle``."""

    def __init__(self, settings: OracleDetectorSettings | None = None):
        self.settings = settings or OracleDetectorSettings()
        self.prompts: list[str] = []
        self._rng = np.random.default_rng(0)
        self._seed = 0
        self._bias: dict[tuple[int, int], float] = {}
        self._sim: dict[str, list[float]] = {}

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        self.prompts = [normalize(goal)] + [normalize(c) for c in list(confusers)[:3]]
        self._seed = int(seed) & 0xFFFFFFFF
        self._rng = np.random.default_rng([self._seed, zlib.crc32("|".join(self.prompts).encode())])
        self._bias.clear()
        self._sim.clear()

    def _sims(self, category: str) -> list[float]:
        if category not in self._sim:
            self._sim[category] = [similarity(normalize(category), p) for p in self.prompts]  # "Coffee Machine" too
        return self._sim[category]

    def _instance_bias(self, inst: int, j: int) -> float:
        """Fixed for the episode and independent of the order instances are met in."""
        key = (inst, j)
        if key not in self._bias:
            r = np.random.default_rng([self._seed, inst & 0xFFFFFFFF, j, zlib.crc32(self.prompts[j].encode())])
            self._bias[key] = float(r.normal(0.0, self.settings.instance_bias_std))
        return self._bias[key]

    def _scores(self, inst: int, sims: list[float], factor: float) -> np.ndarray:
        s = self.settings
        mean = s.score_floor + (s.score_true - s.score_floor) * np.asarray(sims)
        raw = mean + np.array([self._instance_bias(inst, j) for j in range(len(sims))]) + self._rng.normal(0, s.score_noise_std, len(sims))
        return np.clip(s.score_floor + (raw - s.score_floor) * factor, 0.0, 1.0)

    def _detection(self, mask: np.ndarray, scores: np.ndarray, crop: tuple[int, int, int, int] | None = None) -> Detection:
        """The detection of ``mask`` (H, W) bool; ``crop`` (r0, r1, c0, c1): a box holding the mask
        with a pixel to spare on every side that is not the image's edge, where the ragged band, its
        flips (drawn in the same pixel order) and the box are worked out: the same as on the whole image."""
        conf = scores[1:]
        j = int(np.argmax(conf)) if len(conf) else -1
        if crop is None:
            mask = ragged(mask, self.settings.mask_noise, self._rng)
            box = box_of(mask)
        else:
            r0, r1, c0, c1 = crop
            part = ragged(mask[r0:r1, c0:c1], self.settings.mask_noise, self._rng)
            mask = np.zeros_like(mask)
            mask[r0:r1, c0:c1] = part
            b = box_of(part)
            box = None if b is None else (b[0] + c0, b[1] + r0, b[2] + c0, b[3] + r0)
        return Detection(mask, float(scores[0]), float(conf[j]) if j >= 0 else 0.0,
                         self.prompts[1 + j] if j >= 0 else None, box)

    def detect(self, obs: Observation, features: Features) -> list[Detection]:
        if obs.truth is None:
            raise ValueError("the oracle detector needs ground truth (Observation.truth): use it with a simulator")
        if not self.prompts:
            raise RuntimeError("detect() before reset(): set the prompts first")
        s, rng = self.settings, self._rng
        ids = obs.truth.instance_ids
        h, w = ids.shape
        counts, depth_sum, depth_n, boxes = instance_stats(np.ascontiguousarray(ids), np.ascontiguousarray(obs.depth_m))
        min_px = max(1, int(s.min_pixels_frac * h * w))
        out: list[Detection] = []
        unrelated: list[int] = []
        for inst in np.flatnonzero(counts >= min_px):
            if inst == 0:
                continue
            cat = obs.truth.categories.get(int(inst))
            if cat is None:
                continue
            sims = self._sims(cat)
            if max(sims) < s.min_similarity:
                unrelated.append(int(inst))
                continue
            if rng.random() < s.p_miss:
                continue
            br0, br1, bc0, bc1 = (int(v) for v in boxes[inst])
            d = depth_sum[inst] / depth_n[inst] if depth_n[inst] else s.falloff_end_m
            far = np.clip((d - s.falloff_start_m) / max(s.falloff_end_m - s.falloff_start_m, 1e-6), 0.0, 1.0)
            truncated = br0 == 0 or br1 == h - 1 or bc0 == 0 or bc1 == w - 1  # it touches the image's edge
            factor = (1.0 - s.distance_falloff * far) * (1.0 - s.truncation_penalty * truncated)
            scores = self._scores(int(inst), sims, factor)
            if max(scores) < s.min_score:
                continue
            crop = (max(br0 - 1, 0), min(br1 + 2, h), max(bc0 - 1, 0), min(bc1 + 2, w))
            mask = np.zeros((h, w), bool)
            mask[crop[0]:crop[1], crop[2]:crop[3]] = ids[crop[0]:crop[1], crop[2]:crop[3]] == inst
            out.append(self._detection(mask, scores, crop))
        if rng.random() < s.fp_rate:
            out.append(self._false_positive(ids, unrelated, rng))
        return out

    def _false_positive(self, ids: np.ndarray, unrelated: list[int], rng: np.random.Generator) -> Detection:
        """One false positive: an unrelated object in view, or a patch of wall or floor."""
        s = self.settings
        h, w = ids.shape
        if unrelated and rng.random() < s.fp_object_share:
            mask = ids == unrelated[int(rng.integers(len(unrelated)))]
        else:
            bw, bh = int(rng.integers(w // 16, w // 4)), int(rng.integers(h // 16, h // 4))
            x0, y0 = int(rng.integers(0, w - bw)), int(rng.integers(0, h - bh))
            mask = np.zeros((h, w), bool)
            mask[y0:y0 + bh, x0:x0 + bw] = True
            mask &= ids == 0
            if not mask.any():
                mask[y0:y0 + bh, x0:x0 + bw] = True
        scores = np.concatenate([[rng.uniform(s.fp_goal_score_low, s.fp_goal_score_high)],
                                 rng.uniform(0.0, s.fp_confuser_score_max, len(self.prompts) - 1)])
        return self._detection(mask, scores)
