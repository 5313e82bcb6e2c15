"""Statistics for comparing runs on the same episodes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PairedDiff:
    """Mean of ``variant - base`` over paired episodes, with a bootstrap confidence interval."""

    diff: float
    lo: float
    hi: float
    n: int


def paired_bootstrap(base, variant, *, samples: int = 2000, seed: int = 0, level: float = 0.95) -> PairedDiff:
    """Percentile bootstrap of ``mean(variant - base)`` over paired episodes.

    ``base``, ``variant``: (N,) per-episode values of the same N episodes in the same order (success
    as 0/1 for an SR difference). Resamples episodes with replacement ``samples`` times from a
    ``numpy.random.default_rng(seed)`` stream, so the interval is reproducible.
    """
    a = np.asarray(base, dtype=np.float64)
    b = np.asarray(variant, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired_bootstrap: base and variant must be (N,) arrays of equal length, got {a.shape} and {b.shape}")
    n = a.size
    if n == 0:
        return PairedDiff(float("nan"), float("nan"), float("nan"), 0)
    d = b - a
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(int(samples), n))
    means = d[idx].mean(axis=1)
    tail = (1.0 - level) / 2.0 * 100.0
    lo, hi = np.percentile(means, [tail, 100.0 - tail])
    return PairedDiff(float(d.mean()), float(lo), float(hi), n)
