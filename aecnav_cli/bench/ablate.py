"""``aecnav ablate``: every variant of a grid file on the same episodes, then one comparison table.

Grid file (YAML)::

    base: AECNav (full)            # optional: the name of the base row (the base config as given)
    bootstrap_samples: 2000        # optional: resamples of the paired bootstrap
    variants:                      # each: a name, an optional group (a paper table), dotted overrides
      - {name: no gate, group: Table III, set: {nav.gate.enabled: false}}
      - {name: w/o consolidation, group: Table IV, set: {nav.evidence.fusion: none}}
    grid:                          # optional: the cartesian product of two (or more) axes
      name: Fig. 4
      set: {}                      # optional overrides shared by every cell
      axes:
        nav.explore.lambda_info: [0.0, 0.5, 1.0, 2.0]
        nav.explore.lambda_dist: [0.0, 0.5, 1.0, 1.5, 2.0]

Output folder: ``runs/<variant>/`` (a normal results folder each, so an interrupted ablation resumes
by running the same command again), ``ablation.json`` (the manifest), ``table.md``, ``table.csv``
and, for a two-axis grid, ``heatmap.png`` (needs matplotlib). Variants whose resolved configs are
identical (the grid cell lambda_info = lambda_dist = 1 is the base) share one run.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import re
from pathlib import Path
from typing import Any, Callable

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.bench.stats import paired_bootstrap
from aecnav_cli.bench.summary import summarize_records
from aecnav_cli.errors import AecnavError

MANIFEST = "ablation.json"
AblationProgress = Callable[[str, int, int, "dict | None"], None]
"""``progress(variant_name, done, total, result)``: as ``run_benchmark``'s progress, per variant."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Variant(_Model):
    """One row of the table: the base config plus ``set`` overrides."""

    name: str = Field(description="row label; also names the run folder")
    group: str | None = Field(None, description="the paper table the row belongs to, e.g. 'Table III'")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted.path: value overrides of the base config")


class Grid(_Model):
    """A cartesian product of axes; a two-axis grid also becomes a heatmap."""

    name: str = Field("grid", description="group label of the grid's rows")
    set: dict[str, Any] = Field(default_factory=dict, description="overrides shared by every cell")
    axes: dict[str, list[Any]] = Field(description="dotted.path: [values]; at least one axis")


class GridFile(_Model):
    """A whole grid file."""

    base: str = Field("base", description="name of the base row (the base config unchanged)")
    bootstrap_samples: int = Field(2000, ge=100, description="paired bootstrap resamples for the SR interval")
    variants: list[Variant] = Field(default_factory=list, description="explicit rows")
    grid: Grid | None = Field(None, description="optional axes to cross")


def load_grid(path: Path) -> GridFile:
    """Parse and validate a grid file; a one-line error names what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise AecnavError(f"{path}: no such grid file")
    try:
        data = yaml.safe_load(path.read_text()) or {}
        grid = GridFile.model_validate(data)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark else ""
        raise AecnavError(f"{path}:{where} is not valid YAML ({getattr(exc, 'problem', None) or 'parse error'})") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise AecnavError(f"{path}: {where}: {err['msg']}") from None
    names = [grid.base] + [v.name for v in grid.variants]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise AecnavError(f"{path}: variant names must be unique; repeated: {', '.join(dup)}")
    if grid.grid is not None and (not grid.grid.axes or any(not v for v in grid.grid.axes.values())):
        raise AecnavError(f"{path}: grid.axes needs at least one axis, each with at least one value")
    return grid


def _fmt_value(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, str) else v


def expand(grid: GridFile) -> list[Variant]:
    """All rows: the base first, then the explicit variants, then the grid cells in axis order."""
    rows = [Variant(name=grid.base, group=None, set={})] + list(grid.variants)
    if grid.grid is not None:
        keys = list(grid.grid.axes)
        for values in itertools.product(*(grid.grid.axes[k] for k in keys)):
            label = " ".join(f"{k.rsplit('.', 1)[-1]}={_fmt_value(v)}" for k, v in zip(keys, values))
            rows.append(Variant(name=label, group=grid.grid.name, set={**grid.grid.set, **dict(zip(keys, values))}))
    return rows


def _overrides(variant: Variant) -> list[str]:
    return [f"{k}={json.dumps(v)}" for k, v in variant.set.items()]


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", name).strip("_") or "variant"


def run_ablation(
    base_cfg: Any, grid_path: Path, *, episodes: int | None = None, out_dir: Path,
    progress: AblationProgress | None = None, registry: Any = None, runner_factory: Any = None,
) -> Path:
    """Run every row of ``grid_path`` on ``base_cfg``'s episodes; returns the path of ``table.md``.

    ``episodes`` overrides ``run.episodes`` for every row. Running the same command again resumes.
    """
    from aecnav_cli.config import apply_overrides

    grid = load_grid(Path(grid_path))
    out_dir = Path(out_dir)
    if episodes is not None:
        base_cfg = apply_overrides(base_cfg, [f"run.episodes={int(episodes)}"], registry)
    rows = expand(grid)
    cfgs = [apply_overrides(base_cfg, _overrides(v), registry) if v.set else base_cfg for v in rows]
    by_key: dict[str, str] = {}
    manifest_rows = []
    for variant, cfg in zip(rows, cfgs):
        key = json.dumps(R._comparable(cfg.to_data()), sort_keys=True)
        folder = by_key.setdefault(key, f"runs/{_slug(variant.name)}")
        manifest_rows.append({"name": variant.name, "group": variant.group, "set": variant.set, "folder": folder})
    manifest = {
        "grid_file": str(grid_path), "base": grid.base, "bootstrap_samples": grid.bootstrap_samples,
        "seed": base_cfg.run.seed, "rows": manifest_rows,
        "grid": grid.grid.model_dump() if grid.grid is not None else None,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    R.atomic_write_text(out_dir / MANIFEST, R.to_json(manifest, indent=2) + "\n")
    done_folders: set[str] = set()
    for row, cfg in zip(manifest_rows, cfgs):
        if row["folder"] in done_folders:
            continue
        done_folders.add(row["folder"])
        folder = out_dir / row["folder"]
        cb = (lambda d, t, r, _n=row["name"]: progress(_n, d, t, r)) if progress is not None else None
        run_benchmark(cfg, folder, resume=(folder / R.CONFIG_FILE).exists(), progress=cb,
                      registry=registry, runner_factory=runner_factory)
    return write_tables(out_dir)


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------


def ablation_rows(out_dir: Path) -> list[dict[str, Any]]:
    """One dict per manifest row: name, group, summary metrics and the paired SR difference to the base."""
    out_dir = Path(out_dir)
    manifest = json.loads((out_dir / MANIFEST).read_text())
    episodes = {r["folder"]: {e["episode_id"]: e for e in R.read_episodes(out_dir / r["folder"] / R.EPISODES_FILE)}
                for r in manifest["rows"]}
    base = episodes[manifest["rows"][0]["folder"]]
    rows = []
    first_of: dict[str, str] = {}
    for i, row in enumerate(manifest["rows"]):
        same_as = first_of.setdefault(row["folder"], row["name"])
        eps = episodes[row["folder"]]
        s = summarize_records(list(eps.values()))
        shared = sorted(set(base) & set(eps))
        out = {
            "group": row["group"] or "", "variant": row["name"], "folder": row["folder"], "set": row["set"],
            "n": s["n_episodes"], "errors": s["n_errors"], "sr": s["sr"], "spl": s["spl"], "steps": s["mean_steps"],
            "s_per_episode": s["s_per_episode"], "ms_per_step": s["ms_per_step"], "gate_skip_rate": s["gate_skip_rate"],
            "d_sr": None, "d_sr_lo": None, "d_sr_hi": None,
            "same_run_as": None if same_as == row["name"] else same_as,
        }
        if i > 0 and shared:
            d = paired_bootstrap([float(bool(base[k].get("success"))) for k in shared],
                                 [float(bool(eps[k].get("success"))) for k in shared],
                                 samples=manifest.get("bootstrap_samples", 2000), seed=int(manifest.get("seed", 0)))
            out.update(d_sr=d.diff, d_sr_lo=d.lo, d_sr_hi=d.hi)
        rows.append(out)
    return rows


def _p(x: float | None, signed: bool = False) -> str:
    if x is None:
        return "-"
    v = 100 * x if abs(100 * x) >= 0.05 else 0.0  # no "-0.0"
    return f"{v:+.1f}" if signed else f"{v:.1f}"


def _n(x: float | None, fmt: str) -> str:
    return "-" if x is None else fmt.format(x)


COLUMNS = ("group", "variant", "n", "SR", "SPL", "steps", "s/episode", "ms/step", "gate skip %", "dSR vs base [95% CI]")


def _cells(r: dict[str, Any]) -> list[str]:
    d = "-" if r["d_sr"] is None else f"{_p(r['d_sr'], True)} [{_p(r['d_sr_lo'], True)}, {_p(r['d_sr_hi'], True)}]"
    n = f"{r['n']}" + (f" ({r['errors']} err)" if r["errors"] else "")
    name = r["variant"] + (f" (= {r['same_run_as']})" if r.get("same_run_as") else "")
    return [r["group"], name, n, _p(r["sr"]), _p(r["spl"]), _n(r["steps"], "{:.1f}"),
            _n(r["s_per_episode"], "{:.2f}"), _n(r["ms_per_step"], "{:.1f}"), _p(r["gate_skip_rate"]), d]


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """The comparison table as GitHub markdown (SR, SPL, skip rate and dSR in percent points)."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "|".join("---" for _ in COLUMNS) + "|"]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in _cells(r)) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_tables(out_dir: Path) -> Path:
    """(Re)write table.md, table.csv and, for a two-axis grid, heatmap.png from the runs; returns table.md."""
    out_dir = Path(out_dir)
    rows = ablation_rows(out_dir)
    manifest = json.loads((out_dir / MANIFEST).read_text())
    note = ("SR, SPL, gate skip and dSR in %; dSR = variant SR - base SR over the same episodes, "
            f"paired bootstrap 95 % interval ({manifest.get('bootstrap_samples', 2000)} resamples, seed {manifest.get('seed', 0)}).\n")
    R.atomic_write_text(out_dir / "table.md", f"# Ablation: {manifest['grid_file']}\n\n" + table_markdown(rows) + "\n" + note)
    buf = io.StringIO()
    fields = ["group", "variant", "n", "errors", "sr", "spl", "steps", "s_per_episode", "ms_per_step",
              "gate_skip_rate", "d_sr", "d_sr_lo", "d_sr_hi", "folder", "same_run_as"]
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    R.atomic_write_text(out_dir / "table.csv", buf.getvalue())
    grid = manifest.get("grid")
    if grid and len(grid["axes"]) == 2:
        from aecnav_cli.bench.plots import heatmap_png

        png = heatmap_png(rows, grid)
        if png is not None:
            R.atomic_write_bytes(out_dir / "heatmap.png", png)
    return out_dir / "table.md"
