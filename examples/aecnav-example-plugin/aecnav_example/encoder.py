"""The backend itself; imported only when a run selects it."""

import numpy as np

from aecnav_cli.kinds import Encoder, Features, Observation


class ColorPriorEncoder(Encoder):
    def __init__(self, settings):
        self.settings = settings

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        self.goal = goal

    def encode(self, obs: Observation) -> Features:
        s = self.settings
        distance = np.linalg.norm(obs.rgb.astype(np.float32) - np.asarray(s.rgb, np.float32), axis=-1)
        match = (distance < s.tolerance).astype(np.float32)
        h, w = match.shape[0] // s.patch, match.shape[1] // s.patch
        grid = match[: h * s.patch, : w * s.patch].reshape(h, s.patch, w, s.patch).mean(axis=(1, 3))
        return Features(scene_score=float(match.mean()), patch_scores=grid.astype(np.float32))
