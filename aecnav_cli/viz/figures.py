"""The paper's summary figures from result folders, as PNG (matplotlib, the ``viz`` extra).

- :func:`tradeoff_figure`: success rate against runtime, one labelled point per config (Fig. 1, top right);
- :func:`lambda_heatmap`: success rate over lambda_info x lambda_dist from an ablation folder (Fig. 4).

Inputs are the files ``aecnav run`` / ``aecnav ablate`` write (aecnav_cli/bench/results.py,
aecnav_cli/bench/ablate.py): a results folder's ``summary.json`` (keys ``sr``, ``s_per_episode``,
``ms_per_step``) and ``config.yaml``; an ablation folder's ``table.csv`` (columns ``variant``,
``sr``, ``s_per_episode``, ``ms_per_step``, ``folder``) whose ``folder`` column names each row's
results folder.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Literal

import yaml

from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import atomic_write_bytes

XAxis = Literal["auto", "ms_per_step", "s_per_episode"]
_X_LABEL = {"ms_per_step": "decision time per step (ms, all stages but sensing)", "s_per_episode": "wall time per episode (s)"}


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg", force=True)  # files only: never open a window
        import matplotlib.pyplot as plt
    except ImportError:
        raise AecnavError("figures need matplotlib: pip install 'aecnav[viz]'") from None
    return plt


def _save(fig: Any, out_png: Path) -> Path:
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(Path(out_png), buf.getvalue())
    return Path(out_png)


def _num(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _read_table(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def config_points(result_dirs: list[Path]) -> list[dict[str, Any]]:
    """One point per config: ``{"label", "sr", "ms_per_step", "s_per_episode"}``.

    A folder with ``summary.json`` is one config (labelled by its folder name); an ablation folder
    (``table.csv``) gives one point per distinct results folder of its table (labelled by variant).
    """
    points: list[dict[str, Any]] = []
    for d in map(Path, result_dirs):
        if (d / "summary.json").is_file():
            try:
                s = json.loads((d / "summary.json").read_text(encoding="utf-8"))
            except ValueError as exc:
                raise AecnavError(f"{d / 'summary.json'}: not valid JSON ({exc})") from None
            points.append({"label": d.name, "sr": _num(s.get("sr")), "ms_per_step": _num(s.get("ms_per_step")),
                           "s_per_episode": _num(s.get("s_per_episode"))})
        elif (d / "table.csv").is_file():
            seen: set[str] = set()
            for row in _read_table(d / "table.csv"):
                key = row.get("folder") or row.get("variant") or ""
                if key in seen:
                    continue  # grid cells identical to the base share its run
                seen.add(key)
                points.append({"label": row.get("variant") or key, "sr": _num(row.get("sr")),
                               "ms_per_step": _num(row.get("ms_per_step")), "s_per_episode": _num(row.get("s_per_episode"))})
        else:
            raise AecnavError(f"{d}: not a results folder (no summary.json) nor an ablation folder (no table.csv)")
    return points


def spread_labels(fig: Any, ax: Any, texts: list[Any], gap_px: float = 2.0, max_rows: int = 12) -> list[tuple[str, tuple]]:
    """Move annotation labels up or down (whole label heights) so that none overlaps another label
    or the title, staying inside the axes where a free spot exists; returns each label's text and
    final display box (x0, y0, x1, y1), pixels from the figure's bottom left. Near points get their
    labels stacked beside them instead of one unreadable blot."""
    renderer = fig.canvas.get_renderer()
    placed: list[Any] = [ax.title.get_window_extent(renderer)] if ax.get_title() else []
    top, bottom = ax.bbox.y1, ax.bbox.y0
    to_points = 72.0 / fig.dpi
    out: list[tuple[str, tuple]] = []
    for t in sorted(texts, key=lambda t: t.get_window_extent(renderer).y0):
        dx, dy0 = t.xyann
        step = t.get_window_extent(renderer).height + gap_px
        for k in [0] + [s * r for r in range(1, max_rows + 1) for s in (1, -1)]:
            t.xyann = (dx, dy0 + k * step * to_points)
            bb = t.get_window_extent(renderer)
            if bb.y1 <= top and bb.y0 >= bottom and not any(bb.overlaps(b) for b in placed):
                break
        else:
            t.xyann = (dx, dy0)  # no free spot within reach: leave it where it was
        bb = t.get_window_extent(renderer)
        placed.append(bb)
        out.append((t.get_text(), (bb.x0, bb.y0, bb.x1, bb.y1)))
    return out


def tradeoff_figure(result_dirs: list[Path], out_png: Path, *, x: XAxis = "auto", labels_out: list | None = None) -> Path:
    """Success rate (%) against runtime, one labelled point per config; returns ``out_png``.

    x: ``ms_per_step`` (the method's decision time per step), ``s_per_episode`` (wall time), or
    ``auto``: ms per step when every config has it, else seconds per episode. A log axis when the
    runtimes span more than a factor of 20.
    """
    if not result_dirs:
        raise AecnavError("tradeoff_figure: give at least one results folder")
    pts = [p for p in config_points(result_dirs) if p["sr"] is not None]
    if not pts:
        raise AecnavError("tradeoff_figure: no folder has a success rate (sr) yet")
    if x == "auto":
        x = "ms_per_step" if all(p["ms_per_step"] is not None for p in pts) else "s_per_episode"
    pts = [p for p in pts if p[x] is not None]
    if not pts:
        raise AecnavError(f"tradeoff_figure: no folder reports {x}")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    xs = [p[x] for p in pts]
    ys = [100.0 * p["sr"] for p in pts]
    ax.scatter(xs, ys, s=46, c=[f"C{i % 10}" for i in range(len(pts))], zorder=3, edgecolors="black", linewidths=0.5)
    texts = [ax.annotate(p["label"], (xv, yv), textcoords="offset points", xytext=(6, 4), fontsize=8)
             for p, xv, yv in zip(pts, xs, ys)]
    if min(xs) > 0 and max(xs) / min(xs) > 20:
        ax.set_xscale("log")
    ax.set_xlabel(_X_LABEL[x])
    ax.set_ylabel("success rate (%)")
    ax.set_title("success-runtime trade-off")
    ax.grid(True, alpha=0.3)
    ax.margins(0.15)
    fig.canvas.draw()  # labels are measured in the final layout
    boxes = spread_labels(fig, ax, texts)
    if labels_out is not None:
        labels_out.extend(boxes)
    return _save(fig, out_png)


def _lambda(cfg: dict[str, Any], key: str) -> float | None:
    return _num(((cfg.get("nav") or {}).get("explore") or {}).get(key))


def lambda_points(ablation_dir: Path) -> list[tuple[float, float, float]]:
    """(lambda_info, lambda_dist, sr) of every row of an ablation folder, read from each row's config.yaml."""
    ablation_dir = Path(ablation_dir)
    table = ablation_dir / "table.csv"
    if not table.is_file():
        raise AecnavError(f"{ablation_dir}: no table.csv (run `aecnav ablate` into this folder first)")
    out: dict[tuple[float, float], float] = {}
    for row in _read_table(table):
        sr, folder = _num(row.get("sr")), row.get("folder")
        if sr is None or not folder:
            continue
        cfg_path = ablation_dir / folder / "config.yaml"
        if not cfg_path.is_file():
            continue
        cfg = yaml.safe_load(cfg_path.read_text(encoding="utf-8")) or {}
        li, ld = _lambda(cfg, "lambda_info"), _lambda(cfg, "lambda_dist")
        if li is not None and ld is not None:
            out[(li, ld)] = sr
    return [(li, ld, sr) for (li, ld), sr in sorted(out.items())]


def lambda_heatmap(ablation_dir: Path, out_png: Path) -> Path:
    """Success rate (%) over lambda_info (rows) x lambda_dist (columns), annotated; returns ``out_png``.

    Cells the ablation did not run stay blank. Needs at least two distinct values on one axis.
    """
    pts = lambda_points(ablation_dir)
    infos = sorted({p[0] for p in pts})
    dists = sorted({p[1] for p in pts})
    if len(pts) < 2 or (len(infos) < 2 and len(dists) < 2):
        raise AecnavError(f"{ablation_dir}: the ablation varies neither nav.explore.lambda_info nor lambda_dist over its rows")
    import numpy as np

    mat = np.full((len(infos), len(dists)), np.nan)
    for li, ld, sr in pts:
        mat[infos.index(li), dists.index(ld)] = 100.0 * sr
    plt = _plt()
    fig, ax = plt.subplots(figsize=(1.4 + 0.9 * len(dists), 1.2 + 0.7 * len(infos)))
    im = ax.imshow(mat, cmap="viridis", origin="lower", aspect="auto")
    ax.set_xticks(range(len(dists)), [f"{v:g}" for v in dists])
    ax.set_yticks(range(len(infos)), [f"{v:g}" for v in infos])
    ax.set_xlabel(r"$\lambda_{dist}$ (weight of path cost C)")
    ax.set_ylabel(r"$\lambda_{info}$ (weight of info gain G)")
    ax.set_title("success rate (%)")
    finite = mat[np.isfinite(mat)]
    mid = float(finite.mean()) if finite.size else 0.0
    for (i, j), v in np.ndenumerate(mat):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=8, color="white" if v < mid else "black")
    fig.colorbar(im, ax=ax, shrink=0.85)
    return _save(fig, out_png)
