"""Evidence-gated perception (paper Sec. III-A): one encoder pass per frame, the instance decoder
only when the patch score says the target may be in view.

The contract with the backends (``aecnav_cli.kinds``): an :class:`~aecnav_cli.kinds.Encoder` returns
:class:`~aecnav_cli.kinds.Features` with ``scene_score`` (for the value map) and optionally
``patch_scores`` (for the gate); a :class:`~aecnav_cli.kinds.Detector` returns
:class:`~aecnav_cli.kinds.Detection` objects with a full-resolution mask, ``goal_score`` s_g and
``confuser_score`` s_conf. :func:`check_features` and :func:`check_detections` enforce the shapes
and ranges, so a broken backend fails with a message that names it instead of corrupting the beliefs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aecnav_cli.kinds import Detection, Detector, Encoder, Features, Observation
from aecnav_cli.nav.params import GateConfig


MAX_DETECTIONS_PER_FRAME = 100
"""Most detections of one frame the method takes from a detector (the real ones return 20 by default);
the rest, lowest scores first, are dropped and counted (``detections_capped`` of the episode record),
so a backend that returns thousands cannot stall an episode."""
MAX_MASK_FRAMES = 16
"""Most mask area of one frame's detections, in whole frames (16 full-frame masks); beyond it the
lower-scored detections are dropped and counted like those past the count cap."""


class Gate:
    """Open the detector when sigma_patch > tau_gate (Sec. III-A); count the frames it stays shut.

    An encoder without a patch grid (``features.patch_score is None``, the BLIP-2 baseline) leaves the
    gate open, and so does ``enabled=False`` (the "no gate" row of Table III).
    """

    def __init__(self, cfg: GateConfig):
        self.cfg = cfg
        self.calls = 0
        """Frames the gate was asked about."""
        self.skips = 0
        """Frames on which the detector was skipped."""
        self.capped = 0
        """Detections dropped by :func:`cap_detections` (too many, or too much mask area, in one frame)."""

    def reset(self) -> None:
        """Zero the counters (the agent does this per episode)."""
        self.calls = 0
        self.skips = 0
        self.capped = 0

    def is_open(self, features: Features) -> bool:
        """True when the detector should run on this frame; counts the call and any skip."""
        self.calls += 1
        score = features.patch_score
        if not self.cfg.enabled or score is None:
            return True
        if score > self.cfg.tau_gate:
            return True
        self.skips += 1
        return False

    @property
    def skip_rate(self) -> float:
        """Share of frames whose detector call was skipped (the paper: 62.5 % at tau_gate = 0.08)."""
        return self.skips / self.calls if self.calls else 0.0


def check_detections(detections: list[Detection], obs: Observation, backend: str = "detector") -> list[Detection]:
    """Validate a detector's output against the contract; returns it unchanged.

    Raises ValueError naming ``backend`` when a mask is not (H, W) bool at the observation's
    resolution, or a score is not a finite number in [0, 1].
    """
    hw = obs.depth_m.shape
    for i, d in enumerate(detections):
        if not isinstance(d, Detection):
            raise ValueError(f"{backend}: detection {i} is a {type(d).__name__}, expected aecnav_cli.kinds.Detection")
        mask = np.asarray(d.mask)
        if mask.shape != hw or mask.dtype != bool:
            raise ValueError(
                f"{backend}: detection {i} mask is {mask.dtype}{mask.shape}, expected bool{hw} (the observation's resolution)"
            )
        for name in ("goal_score", "confuser_score"):
            s = getattr(d, name)
            if not (isinstance(s, (int, float, np.floating)) and 0.0 <= float(s) <= 1.0):
                raise ValueError(f"{backend}: detection {i} {name}={s!r} is not a number in [0, 1]")
    return detections


def cap_detections(detections: list[Detection], n_pixels: int, max_count: int = MAX_DETECTIONS_PER_FRAME,
                   max_mask_frames: float = MAX_MASK_FRAMES) -> tuple[list[Detection], int]:
    """At most ``max_count`` detections, of at most ``max_mask_frames * n_pixels`` mask pixels in all:
    the best scored (max of goal and confuser score) kept, in their original order; returns (kept, n dropped)."""
    if len(detections) <= min(max_count, max_mask_frames):
        return detections, 0  # the usual case: few enough that even full-frame masks fit
    scores = np.array([max(float(d.goal_score), float(d.confuser_score)) for d in detections])
    order = np.argsort(-scores, kind="stable")[:max_count]
    budget, keep = max_mask_frames * n_pixels, []
    for i in order:  # at most max_count masks: best first, each while its area still fits
        area = int(np.count_nonzero(detections[i].mask))
        if area <= budget:
            keep.append(int(i))
            budget -= area
    keep.sort()
    return [detections[i] for i in keep], len(detections) - len(keep)


def check_features(features: Features, backend: str = "encoder") -> Features:
    """Validate an encoder's output against the contract; returns it unchanged.

    Raises ValueError naming ``backend`` unless ``features`` is a :class:`~aecnav_cli.kinds.Features`
    whose ``scene_score`` is a finite real number and whose ``patch_scores``, when present, is a
    (h, w) array of finite real numbers (an empty one means "no grid", like None). (Cosines lie in [-1, 1], but calibrated or
    biased scores may not, so only finiteness is required: a NaN would silently disable the gate
    and poison the value map.)
    """
    if not isinstance(features, Features):
        raise ValueError(f"{backend}: encode returned a {type(features).__name__}, expected aecnav_cli.kinds.Features")
    s = features.scene_score
    if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, float, np.integer, np.floating)) or not np.isfinite(s):
        raise ValueError(f"{backend}: scene_score={_short(s)} is not a finite number")
    p = features.patch_scores
    if p is not None:
        if not isinstance(p, np.ndarray) or p.ndim != 2:
            shape = getattr(p, "shape", None)
            raise ValueError(f"{backend}: patch_scores is {type(p).__name__}{shape if shape is not None else ''}, "
                             "expected an (h, w) array or None")
        if not np.issubdtype(p.dtype, np.number) or np.issubdtype(p.dtype, np.complexfloating):
            raise ValueError(f"{backend}: patch_scores has dtype {p.dtype}, expected real numbers")
        bad = ~np.isfinite(p)
        if bad.any():
            raise ValueError(f"{backend}: patch_scores{tuple(p.shape)} has {int(bad.sum())} non-finite values (NaN or inf)")
    return features


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


@dataclass
class Perception:
    """What the perception stage hands on for one frame."""

    features: Features
    detections: list[Detection] = field(default_factory=list)
    gate_open: bool = True


def perceive(obs: Observation, encoder: Encoder, detector: Detector, gate: Gate) -> Perception:
    """Encode once, ask the gate, decode instances only when it is open (Sec. III-A)."""
    features = check_features(encoder.encode(obs), getattr(encoder, "backend_name", None) or type(encoder).__name__)
    gate_open = gate.is_open(features)
    detections = check_detections(detector.detect(obs, features), obs, type(detector).__name__) if gate_open else []
    detections, dropped = cap_detections(detections, int(obs.depth_m.size))
    if dropped:
        gate.capped = getattr(gate, "capped", 0) + dropped
    return Perception(features, detections, gate_open)
