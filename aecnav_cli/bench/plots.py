"""Plots for reports and ablations, as PNG bytes. matplotlib is optional (the ``viz`` extra):
every function returns None when it is missing."""

from __future__ import annotations

import io
from typing import Any, Sequence

import numpy as np


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg", force=True)  # files only: never open a window
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def _plain_text(fn: Any) -> Any:
    """Run a plot function with mathtext and TeX off: its labels are user text (an open-vocabulary
    target, a category name such as "$\\frac{1}{$", a variant name), drawn as written, never parsed."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if _plt() is None:
            return None
        import matplotlib

        with matplotlib.rc_context({"text.parse_math": False, "text.usetex": False}):
            return fn(*args, **kwargs)

    return wrapper


def have_matplotlib() -> bool:
    return _plt() is not None


def _png(fig: Any) -> bytes:
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


@_plain_text
def heatmap_png(rows: list[dict[str, Any]], grid: dict[str, Any]) -> bytes | None:
    """SR and SPL (percent) over a two-axis grid; ``rows`` as :func:`ablate.ablation_rows` returns them."""
    plt = _plt()
    if plt is None:
        return None
    (key_r, vals_r), (key_c, vals_c) = list(grid["axes"].items())
    mats = {m: np.full((len(vals_r), len(vals_c)), np.nan) for m in ("sr", "spl")}
    for row in rows:
        if row["group"] != grid["name"] or key_r not in row["set"] or key_c not in row["set"]:
            continue
        i, j = vals_r.index(row["set"][key_r]), vals_c.index(row["set"][key_c])
        for m in mats:
            if row[m] is not None:
                mats[m][i, j] = 100.0 * row[m]
    fig, axes = plt.subplots(1, 2, figsize=(4.2 + 1.2 * len(vals_c), 0.6 + 0.9 * len(vals_r)), squeeze=False)
    for ax, (m, mat) in zip(axes[0], mats.items()):
        im = ax.imshow(mat, cmap="viridis", origin="lower", aspect="auto")
        ax.set_xticks(range(len(vals_c)), [str(v) for v in vals_c])
        ax.set_yticks(range(len(vals_r)), [str(v) for v in vals_r])
        ax.set_xlabel(key_c.rsplit(".", 1)[-1])
        ax.set_ylabel(key_r.rsplit(".", 1)[-1])
        ax.set_title(f"{m.upper()} (%) - {grid['name']}")
        finite = mat[np.isfinite(mat)]
        mid = float(finite.mean()) if finite.size else 0.0
        for (i, j), v in np.ndenumerate(mat):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.1f}", ha="center", va="center", color="white" if v < mid else "black", fontsize=8)
        fig.colorbar(im, ax=ax, shrink=0.8)
    return _png(fig)


def _integer_axis(axis: Any) -> None:
    """Ticks on whole numbers only (counts: a run of 3 episodes has no 2.5th)."""
    from matplotlib.ticker import MaxNLocator

    axis.set_major_locator(MaxNLocator(integer=True))


def integer_bins(vals: np.ndarray, bins: int) -> np.ndarray:
    """At most ``bins`` bins of whole-number width whose edges fall between integers (for integer data)."""
    lo, hi = int(np.floor(vals.min())), int(np.ceil(vals.max()))
    width = max(1, int(np.ceil((hi - lo + 1) / bins)))
    return np.arange(lo, hi + width + 1, width) - 0.5


@_plain_text
def hist_png(values: Sequence[float], title: str, xlabel: str, bins: int = 20, *, integer_x: bool = False) -> bytes | None:
    """A histogram of ``values`` (None skipped) counting episodes: the count axis has whole-number ticks.

    integer_x: the values are whole numbers (steps): bins of integer width and whole-number x ticks.
    """
    plt = _plt()
    vals = np.asarray([v for v in values if v is not None], dtype=np.float64)
    if plt is None or vals.size == 0:
        return None
    fig, ax = plt.subplots(figsize=(4.6, 3.0))
    ax.hist(vals, bins=integer_bins(vals, bins) if integer_x else bins, color="#4c72b0", edgecolor="white")
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("episodes")
    _integer_axis(ax.yaxis)
    if integer_x:
        _integer_axis(ax.xaxis)
    return _png(fig)


@_plain_text
def bars_png(labels: Sequence[str], series: dict[str, Sequence[float]], title: str, ylabel: str,
             *, integer_y: bool = False) -> bytes | None:
    """Grouped bars: one group per label, one bar per series; ``integer_y``: counts, whole-number ticks."""
    plt = _plt()
    if plt is None or not labels:
        return None
    fig, ax = plt.subplots(figsize=(max(4.6, 0.55 * len(labels) * max(1, len(series))), 3.2))
    width = 0.8 / max(1, len(series))
    x = np.arange(len(labels))
    for k, (name, vals) in enumerate(series.items()):
        ax.bar(x + (k - (len(series) - 1) / 2) * width, [np.nan if v is None else v for v in vals], width, label=name)
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    if integer_y:
        _integer_axis(ax.yaxis)
    if len(series) > 1:
        ax.legend(fontsize=8)
    return _png(fig)
