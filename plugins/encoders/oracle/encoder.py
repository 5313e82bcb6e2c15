"""OracleEncoder: scene and patch scores computed from ground truth, shaped like C-RADIO cosines.

Scene score = base + w_prior * prior + w_goal * (goal pixel share, saturating) + error, where the
prior mixes the room types in view (how likely the goal is in such a room) with the strongest object
co-occurrence in view. Patch scores = background (lifted a little by the prior) + smooth and white
noise + per-patch coverage of goal-like pixels x a noisy peak, where "goal-like" is the category's
similarity to the goal prompt (so confusers raise spurious peaks), shrunk with distance; now and
then a random spurious peak. It reads ``Observation.truth``; the method never does.

Noise model (``noise_model``), and why. A real encoder is a deterministic function of the image:
the same view gives the same scores, and its errors are biases of what is in view (a wall colour
or a cabinet that happens to sit closer to the prompt in embedding space), not fresh noise. That
matters for the method because the value map fuses many frames per cell: i.i.d. per-frame noise
averages out there, a bias tied to a surface does not, and the two rank frontiers differently
(an audit of the semantic prior found that swapping one for the other changed which exploration variant wins).

- ``visible`` (default): the scene-score error is the pixel-share-weighted mean of fixed offsets,
  one per visible instance and one per room surface (the walls, floor and ceiling of a room, from
  ``truth.extra["room_ids"]``), each drawn once from N(0, ``scene_noise_std``) with a generator
  seeded by (``truth.extra["scene_id"]``, the thing, the goal): a view filled by one surface is off
  by exactly that surface's offset, a mixed view by the mix, every time it is seen and in every
  episode. The patch noise, goal peak and spurious peaks are drawn from a generator seeded by a hash
  of the view (the strided instance and room images and the goal): deterministic in the view, but
  with no structure below this model's resolution. The episode seed changes nothing.
- ``iid``: the earlier default, kept for comparison: every draw comes from one stream seeded by
  the episode seed, so the same view scores differently each time (scene noise i.i.d. per frame).

A goal the prior does not know (``prior.knows``; every procedural category is known) gets the
default prior in every room, as it always did, but no longer silently: ``reset`` warns once per
goal (``unknown_goal="uniform"``, the default), or stops with a one-line
:class:`~aecnav_cli.errors.UnknownGoalError` (``unknown_goal="error"``). Its patches still respond
to its own instances. Categories from the truth are normalised like prompts ("Coffee Machine"
matches ``coffee_machine``): a sim that spells its categories otherwise used to score every frame
as empty (SR 0) and now raises patch responses on its goal instances.
"""

from __future__ import annotations

import warnings
import zlib

import cv2
import numpy as np

from aecnav_cli.errors import UnknownGoalError
from aecnav_cli.kinds import Encoder, Features, Observation
from aecnav_plugins.detectors.oracle.similarity import normalize, similarity
from aecnav_plugins.encoders.oracle.prior import KNOWN_GOALS, knows, near_prior, room_prior
from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings

def _sorted_counts(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(values, return_counts=True)`` for integers of a small range, by one ``np.bincount``
    (no sort): the distinct values ascending and how often each occurs. A range much wider than the
    values are many (ids numbered in the millions) takes the sort instead."""
    if values.size == 0:
        return values.astype(np.int64), np.zeros(0, np.int64)
    lo, hi = int(values.min()), int(values.max())
    if hi - lo > 4 * values.size + 4096:
        return np.unique(values, return_counts=True)
    counts = np.bincount(values - lo)
    keys = np.flatnonzero(counts)
    return keys + lo, counts[keys]


class _View:
    """The strided ground-truth images one frame's statistics read (``truth_stride``), taken once:
    ids (int64, as the counts index them), ids_raw and rooms (C-contiguous, in their own dtypes: the bytes
    the view's hash reads)."""

    __slots__ = ("ids", "ids_raw", "rooms")

    def __init__(self, obs: Observation, k: int):
        truth = obs.truth
        self.ids_raw = np.ascontiguousarray(truth.instance_ids[::k, ::k])
        self.ids = self.ids_raw.astype(np.int64, copy=False)
        rooms = truth.extra.get("room_ids")
        self.rooms = None if rooms is None else np.ascontiguousarray(rooms[::k, ::k])


class OracleEncoder(Encoder):
    """Encoder backend ``oracle``."""

    def __init__(self, settings: OracleEncoderSettings | None = None):
        self.settings = settings or OracleEncoderSettings()
        self.goal = ""
        self._rng = np.random.default_rng(0)
        self._g: dict[str, float] = {}
        self._offsets: dict[tuple[str, int], float] = {}  # (scene id, thing) -> fixed scene-score offset ('visible')
        self._goal_crc = 0
        self._uniform = False  # the goal is unknown to the prior and unknown_goal == "uniform"
        self._warned: set[str] = set()
        self._lut_image = np.empty(0, np.float32)  # `_gather`'s output, kept between frames of one size

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        goal_n = normalize(goal)
        if not knows(goal_n):
            if self.settings.unknown_goal == "error":
                raise UnknownGoalError(
                    f"oracle encoder: its semantic prior does not know the goal {goal!r} (no room or object suggests it); "
                    f"use one of {', '.join(sorted(KNOWN_GOALS))}, or set encoder.unknown_goal=uniform to score every room alike")
            if goal_n not in self._warned:
                self._warned.add(goal_n)
                warnings.warn(f"oracle encoder: its semantic prior does not know the goal {goal!r}: every room gets the default "
                              f"prior {room_prior(goal_n, '')} (encoder.unknown_goal=uniform); only the goal's own pixels raise "
                              "its scores", UserWarning, stacklevel=2)
        if goal_n != self.goal:
            self._offsets.clear()
        self.goal, self._uniform = goal_n, not knows(goal_n)
        self._goal_crc = zlib.crc32(("encoder|" + self.goal).encode())
        self._rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, self._goal_crc])
        self._g.clear()

    def _goal_likeness(self, category: str) -> float:
        if category not in self._g:
            g = similarity(normalize(category), self.goal)
            self._g[category] = g if g >= self.settings.min_similarity else 0.0
        return self._g[category]

    def _offset(self, scene: str, thing: int) -> float:
        """Fixed scene-score offset of one visible thing (instance id > 0, or -2 - room id for a room surface)."""
        key = (scene, thing)
        if key not in self._offsets:
            rng = np.random.default_rng([zlib.crc32(f"{scene}|{thing}".encode()), self._goal_crc])
            self._offsets[key] = float(rng.normal(0.0, self.settings.scene_noise_std))
        return self._offsets[key]

    def _view_error(self, obs: Observation, view: "_View | None" = None) -> float:
        """'visible' model: pixel-share-weighted mean of the fixed offsets of what the view shows."""
        v = view or _View(obs, self.settings.truth_stride)
        ids = v.ids.ravel()
        if v.rooms is not None:
            r = v.rooms.ravel().astype(np.int64)
            things = np.where(ids > 0, ids, np.where(r >= 0, -2 - r, 0))
        else:
            things = ids  # no room image: every surface counts as one background thing, id 0
        keys, counts = _sorted_counts(things)
        if v.rooms is not None:  # thing 0 is then a pixel that hit nothing (no instance, room -1): it shows nothing
            keys, counts = keys[keys != 0], counts[keys != 0]
        scene = str(obs.truth.extra.get("scene_id", ""))
        return float(sum(c * self._offset(scene, int(t)) for t, c in zip(keys, counts)) / ids.size)

    def _view_rng(self, obs: Observation, view: "_View | None" = None) -> np.random.Generator:
        """'visible' model: a generator seeded by a hash of the view, so the same view draws the same noise."""
        v = view or _View(obs, self.settings.truth_stride)
        h = zlib.crc32(v.ids_raw)
        if v.rooms is not None:
            h = zlib.crc32(v.rooms, h)
        h = zlib.crc32(str(obs.truth.extra.get("scene_id", "")).encode(), h)
        return np.random.default_rng([h, self._goal_crc])

    def semantic_prior(self, obs: Observation, view: "_View | None" = None) -> float:
        """Prior in [0, 1] that the goal is in or near what the frame shows (rooms and objects)."""
        s, truth = self.settings, obs.truth
        v = view or _View(obs, s.truth_stride)
        rooms = v.rooms
        types = truth.extra.get("room_types", {})
        if self._uniform:  # unknown_goal == "uniform": no room or object knowledge of this goal
            return float(room_prior(self.goal, ""))
        room_term = 0.0
        if rooms is not None:
            r = rooms.ravel()
            r = r[r >= 0]
            if len(r):
                counts = np.bincount(r)
                nz = np.flatnonzero(counts)
                room_term = float(sum(counts[i] * room_prior(self.goal, types.get(int(i), "")) for i in nz) / counts.sum())
        ids = v.ids.ravel()
        counts = np.bincount(ids)
        total = ids.size
        obj_term = 0.0
        for i in np.flatnonzero(counts[1:] >= s.min_object_share * total) + 1:
            cat = truth.categories.get(int(i))
            if cat is not None:
                obj_term = max(obj_term, near_prior(self.goal, normalize(cat)))
        return s.prior_room_weight * room_term + (1.0 - s.prior_room_weight) * obj_term

    def _gather(self, lut: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """``lut[ids]`` (float32, the shape of ``ids``) into a buffer kept between frames: ``np.take`` with an
        output is a third cheaper than fancy indexing, which allocates the 1.2 MB frame anew each time."""
        if self._lut_image.shape != ids.shape:
            self._lut_image = np.empty(ids.shape, np.float32)
        return np.take(lut, ids, out=self._lut_image)

    def encode(self, obs: Observation) -> Features:
        if obs.truth is None:
            raise ValueError("the oracle encoder needs ground truth (Observation.truth): use it with a simulator")
        s, truth = self.settings, obs.truth
        visible = s.noise_model == "visible"
        view = _View(obs, s.truth_stride)  # the strided images, taken once for every statistic below
        rng = self._view_rng(obs, view) if visible else self._rng
        ids = truth.instance_ids
        k = s.truth_stride
        ids_s, depth_s = view.ids.ravel(), obs.depth_m[::k, ::k].ravel()
        n = max(int(ids_s.max()) + 1, max(truth.categories, default=0) + 1)  # ids the strided counts can meet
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
        if lut.any():
            lut = np.pad(lut, (0, max(int(ids.max()) + 1 - n, 0)))  # an id off the strided grid scores 0
            coverage = cv2.resize(self._gather(lut, ids), (s.patch_cols, s.patch_rows), interpolation=cv2.INTER_AREA)
        else:  # nothing goal-like in view (most frames): the area average of zeros
            coverage = np.zeros((s.patch_rows, s.patch_cols), np.float32)
        prior = self.semantic_prior(obs, view)
        smooth = cv2.resize(rng.normal(0.0, s.patch_lowfreq_std, (6, 6)).astype(np.float32), (s.patch_cols, s.patch_rows),
                            interpolation=cv2.INTER_LINEAR)
        patch = (s.patch_bg_mean + s.patch_prior_gain * prior + smooth
                 + rng.normal(0.0, s.patch_noise_std, (s.patch_rows, s.patch_cols))
                 + coverage * rng.normal(s.goal_peak_mean, s.goal_peak_std)).astype(np.float32)
        if rng.random() < s.spurious_rate:
            patch[rng.integers(s.patch_rows), rng.integers(s.patch_cols)] += rng.uniform(s.spurious_min, s.spurious_max)
        scene = (s.scene_base + s.scene_prior_weight * prior + s.scene_goal_weight * min(1.0, goal_share / s.scene_goal_saturation)
                 + (self._view_error(obs, view) if visible else rng.normal(0.0, s.scene_noise_std)))
        return Features(float(np.clip(scene, 0.0, 1.0)), patch, {"image_size": ids.shape, "semantic_prior": prior})
