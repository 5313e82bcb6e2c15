"""``aecnav ablate``: every variant of a grid file on the same episodes, then one comparison table.

Grid file (YAML)::

    base: AECNav (full)            # optional: the name of the base row (the base config as given)
    bootstrap_samples: 2000        # optional: resamples of the paired bootstrap
    variants:                      # each: a name, an optional group (a paper table), dotted overrides
      - {name: no gate, group: Table III, set: {nav.gate.enabled: false}}
      - {name: w/o consolidation, group: Table IV, set: {nav.evidence.fusion: none}}
      - {name: VLFM, group: baselines, config: ../baselines/vlfm.yaml}   # a whole method swapped in
    grid:                          # optional: the cartesian product of two (or more) axes
      name: Fig. 4
      set: {}                      # optional overrides shared by every cell
      axes:
        nav.explore.lambda_info: [0.0, 0.5, 1.0, 2.0]
        nav.explore.lambda_dist: [0.0, 0.5, 1.0, 1.5, 2.0]

With ``seeds: [0, 1]`` in the grid file (or ``aecnav ablate --seeds 0,1``) every row runs the episodes
once per ``run.seed`` (the per-episode random streams: the perception's noise draws), in
``runs/<variant>--seed<S>/``, and the table pools them: an (episode, seed) of a row is paired with the
same (episode, seed) of the base, a house is resampled with all its episodes under every seed, and a
column gives each seed's SR. On the embedded sets one seed's SR moves by a few points under any
small change (docs/ablations.md), which one seed's interval does not cover.

Output folder: ``runs/<variant>/`` (a normal results folder each, so an interrupted ablation resumes
by running the same command again), ``ablation.json`` (the manifest), ``table.md``, ``table.csv``
and, for a two-axis grid, ``heatmap.png`` (needs matplotlib). Variants whose resolved configs are
identical (the grid cell lambda_info = lambda_dist = 1 is the base) share one run. Rows that differ
in ``nav`` alone run episode by episode, each worker taking the rows of an episode in turn on one
world, whose frame cache then serves a later row the frames an earlier one rendered
(:mod:`aecnav_cli.bench.gridrun`); the results are those of running them row after row.

A variant's ``config`` (a path relative to the grid file) swaps in another method: the ``nav``,
``encoder`` and ``detector`` settings that file writes are applied to the base config as overrides
(a backend ``type`` it names replaces the base's backend), then the variant's ``set``. Its ``sim``
and ``run`` sections are ignored, so every row runs the base's episodes at the base's settings
(including the command line's ``--set``); a ``--set`` of a ``nav.*`` value the file also writes
loses to the file.

Statistics. Episodes of one house are not independent, so every interval is a house-clustered
bootstrap (:func:`~aecnav_cli.bench.stats.clustered_bootstrap`: resample houses, then episodes
within them), paired over the episodes both rows ran. Besides SR and SPL the table reports the
steps to the first sighting of the goal (the world's ``first_sighting_step``: median and mean over
the episodes that sighted it, and the share that never did) and its paired difference to the base,
an episode that never sighted the goal counting its run's step budget ``nav.control.max_steps``.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import re
from pathlib import Path
from typing import Any, Callable

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.bench.gridrun import group_key, run_group
from aecnav_cli.bench.stats import INTERVAL_NOTE, clustered_bootstrap
from aecnav_cli.bench.summary import summarize_records
from aecnav_cli.errors import AecnavError
from aecnav_cli.files.safeyaml import read_yaml_file

MANIFEST = "ablation.json"
MIN_HOUSES = 5
"""Fewer houses than this and the house-clustered intervals say nothing: with one house a resample
is that house every time, so an interval is the whole range the episodes allow."""
AblationProgress = Callable[[str, int, int, "dict | None"], None]
"""``progress(variant_name, done, total, result)``: as ``run_benchmark``'s progress, per variant."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Variant(_Model):
    """One row of the table: the base config plus ``set`` overrides."""

    name: str = Field(description="row label; also names the run folder")
    group: str | None = Field(None, description="the paper table the row belongs to, e.g. 'Table III'")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted.path: value overrides of the base config")
    config: str | None = Field(None, description="a config file (relative to the grid file) whose nav, encoder and detector "
                               "settings replace the base's before ``set``; its sim and run are ignored (same episodes)")


class Grid(_Model):
    """A cartesian product of axes; a two-axis grid also becomes a heatmap."""

    name: str = Field("grid", description="group label of the grid's rows")
    set: dict[str, Any] = Field(default_factory=dict, description="overrides shared by every cell")
    axes: dict[str, list[Any]] = Field(description="dotted.path: [values]; at least one axis")


class GridFile(_Model):
    """A whole grid file."""

    base: str = Field("base", description="name of the base row (the base config unchanged)")
    bootstrap_samples: int = Field(2000, ge=100, description="house-clustered paired bootstrap resamples for the intervals")
    variants: list[Variant] = Field(default_factory=list, description="explicit rows")
    grid: Grid | None = Field(None, description="optional axes to cross")
    seeds: list[int] | None = Field(None, min_length=1, description="run every row under each of these run.seed values "
                                    "and pool them (the command line's --seeds wins)")


def load_grid(path: Path) -> GridFile:
    """Parse and validate a grid file; a one-line error names what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise AecnavError(f"{path}: no such grid file")
    try:
        data = read_yaml_file(path, "grid file") or {}
        grid = GridFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise AecnavError(f"{path}: {where}: {err['msg']}") from None
    names = [grid.base] + [v.name for v in grid.variants]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise AecnavError(f"{path}: variant names must be unique; repeated: {', '.join(dup)}")
    repeated = sorted({x for x in grid.seeds or [] if grid.seeds.count(x) > 1})
    if repeated:
        raise AecnavError(f"{path}: seeds: each seed once; repeated: {', '.join(map(str, repeated))}")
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


METHOD_SECTIONS = ("nav", "encoder", "detector")
"""The sections a variant's ``config`` file contributes (the method); sim and run stay the base's."""


def _flatten(prefix: str, data: Any) -> list[tuple[str, Any]]:
    if not isinstance(data, dict) or not data:
        return [(prefix, data)]
    items = sorted(data.items(), key=lambda kv: kv[0] != "type")  # a backend type first: it resets the section
    return [pair for k, v in items for pair in _flatten(f"{prefix}.{k}", v)]


def _config_overrides(variant: Variant, grid_path: Path | None) -> list[str]:
    """The dotted overrides a variant's ``config`` file stands for (its nav, encoder and detector settings);
    a relative path is relative to the grid file (to the working directory when there is none)."""
    path = Path(variant.config)
    path = path if path.is_absolute() else (Path(grid_path).parent if grid_path else Path.cwd()) / path
    if not path.is_file():
        raise AecnavError(f"{grid_path}: variant {variant.name!r}: config {variant.config} not found "
                          f"(looked for {path}; paths are relative to the grid file)")
    try:
        data = read_yaml_file(path) or {}
    except AecnavError as exc:
        raise AecnavError(f"{exc} (variant {variant.name!r})") from None
    if not isinstance(data, dict):
        raise AecnavError(f"{path}: a config file must be a mapping of sections (variant {variant.name!r})")
    pairs = [pair for sec in METHOD_SECTIONS if sec in data for pair in _flatten(sec, data[sec] or {})]
    return [f"{k}={json.dumps(v)}" for k, v in pairs if not (isinstance(v, dict) and not v)]


def _overrides(variant: Variant, grid_path: Path | None = None) -> list[str]:
    swapped = _config_overrides(variant, grid_path) if variant.config else []
    return swapped + [f"{k}={json.dumps(v)}" for k, v in variant.set.items()]


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._=-]+", "_", name).strip("_") or "variant"


def parse_seeds(text: str) -> list[int]:
    """``--seeds 0,1,2`` as a list; a one-line error for anything else."""
    parts = [t.strip() for t in str(text).split(",")]
    try:
        seeds = [int(t) for t in parts]
    except ValueError:
        raise AecnavError(f"--seeds {text!r}: give whole numbers separated by commas, e.g. --seeds 0,1") from None
    if len(set(seeds)) != len(seeds):
        raise AecnavError(f"--seeds {text!r}: each seed once")
    return seeds


def run_ablation(
    base_cfg: Any, grid_path: Path, *, episodes: int | None = None, out_dir: Path,
    progress: AblationProgress | None = None, registry: Any = None, runner_factory: Any = None, share_frames: bool = True,
    seeds: list[int] | None = None,
) -> Path:
    """Run every row of ``grid_path`` on ``base_cfg``'s episodes; returns the path of ``table.md``.

    ``episodes`` overrides ``run.episodes`` for every row. ``seeds`` (else the grid file's ``seeds``)
    runs every row once per ``run.seed`` and pools them. Running the same command again resumes.
    ``share_frames``: rows that differ in ``nav`` alone run episode by episode on shared worlds
    (`aecnav_cli.bench.gridrun`: the same results, fewer renders); False runs row after row. Rows
    run with an injected ``registry`` or ``runner_factory`` (tests) always run row after row.
    """
    from aecnav_cli.config import apply_overrides

    grid = load_grid(Path(grid_path))
    out_dir = Path(out_dir)
    if episodes is not None:
        base_cfg = apply_overrides(base_cfg, [f"run.episodes={int(episodes)}"], registry)
    seeds = list(seeds) if seeds is not None else (list(grid.seeds) if grid.seeds is not None else None)
    rows = expand(grid)
    cfgs = [apply_overrides(base_cfg, _overrides(v, grid_path), registry) if (v.set or v.config) else base_cfg for v in rows]
    by_key: dict[str, str] = {}
    manifest_rows = []
    runs: dict[str, tuple[str, Any]] = {}  # folder -> (the first row's name, config), in row order
    for variant, cfg in zip(rows, cfgs):
        per_seed = [(f"runs/{_slug(variant.name)}", cfg)] if seeds is None else [
            (f"runs/{_slug(variant.name)}--seed{sd}", apply_overrides(cfg, [f"run.seed={sd}"], registry)) for sd in seeds]
        folders = []
        for name, c in per_seed:
            folder = by_key.setdefault(json.dumps(R._comparable(c.to_data()), sort_keys=True), name)
            runs.setdefault(folder, (variant.name, c))
            folders.append(folder)
        manifest_rows.append({"name": variant.name, "group": variant.group, "set": variant.set, "config": variant.config,
                              "folder": folders[0], **({"folders": folders} if seeds is not None else {})})
    manifest = {
        "grid_file": str(grid_path), "base": grid.base, "bootstrap_samples": grid.bootstrap_samples,
        "seed": base_cfg.run.seed, "rows": manifest_rows,
        "grid": grid.grid.model_dump() if grid.grid is not None else None,
        **({"seeds": seeds} if seeds is not None else {}),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    R.atomic_write_text(out_dir / MANIFEST, R.to_json(manifest, indent=2) + "\n")
    # rows that differ in nav alone run episode by episode in shared worlds (gridrun); the others one by one
    groups: dict[str, list[str]] = {}
    for folder, (_, cfg) in runs.items():
        shareable = share_frames and registry is None and runner_factory is None and cfg.run.executor == "local"
        groups.setdefault(group_key(cfg) if shareable else f"alone:{folder}", []).append(folder)
    for folders in groups.values():
        names = [runs[f][0] for f in folders]
        if len(folders) > 1:
            cb = (lambda v, d, t, r, _n=names: progress(_n[v], d, t, r)) if progress is not None else None
            run_group([runs[f][1] for f in folders], [out_dir / f for f in folders], progress=cb)
            continue
        folder = out_dir / folders[0]
        cb = (lambda d, t, r, _n=names[0]: progress(_n, d, t, r)) if progress is not None else None
        run_benchmark(runs[folders[0]][1], folder, resume=(folder / R.CONFIG_FILE).exists(), progress=cb,
                      registry=registry, runner_factory=runner_factory)
    return write_tables(out_dir)


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------


def _budget(folder: Path) -> float:
    """The step budget of a run (``nav.control.max_steps`` of its stored config; 500 if unreadable)."""
    try:
        return float(R.read_config_data(folder)["nav"]["control"]["max_steps"])
    except Exception:
        return 500.0


def _sighting_steps(e: dict, budget: float) -> float:
    """Steps to the first sighting, an episode that never sighted the goal counting the budget."""
    v = e.get("first_sighting_step")
    return budget if v is None else float(v)


def ablation_rows(out_dir: Path) -> list[dict[str, Any]]:
    """One dict per manifest row: name, group, summary metrics and the paired differences to the base.

    ``d_sr`` / ``d_spl`` / ``d_sighting`` (with ``_lo`` / ``_hi``): variant minus base over the episodes
    both ran, house-clustered bootstrap interval (``d_sighting`` only when both worlds report
    ``first_sighting_step``).
    """
    out_dir = Path(out_dir)
    manifest = json.loads((out_dir / MANIFEST).read_text())
    seeds = manifest.get("seeds")

    # each row's runs, one per seed (one run without seeds), read once
    by_seed = {r["folder"]: [R.read_episodes(out_dir / f / R.EPISODES_FILE) for f in r.get("folders") or [r["folder"]]]
               for r in manifest["rows"]}
    # a row's episodes by key: the episode id, or with seeds ``<id>--seed<S>`` over every seed's run
    episodes = {folder: {e["episode_id"]: e for e in runs[0]} if seeds is None else
                {f"{e['episode_id']}--seed{sd}": e for sd, run in zip(seeds, runs) for e in run}
                for folder, runs in by_seed.items()}
    budgets = {r["folder"]: _budget(out_dir / r["folder"]) for r in manifest["rows"]}
    base_folder = manifest["rows"][0]["folder"]
    base = episodes[base_folder]
    samples, seed = manifest.get("bootstrap_samples", 2000), int(manifest.get("seed", 0))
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
            "sighting_median": s["first_sighting_median"], "sighting_mean": s["first_sighting_mean"],
            "never_sighted": s["never_sighted"],
            "s_per_episode": s["s_per_episode"], "ms_per_step": s["ms_per_step"], "gate_skip_rate": s["gate_skip_rate"],
            "d_sr": None, "d_sr_lo": None, "d_sr_hi": None, "d_spl": None, "d_spl_lo": None, "d_spl_hi": None,
            "d_sighting": None, "d_sighting_lo": None, "d_sighting_hi": None,
            "houses": len({str(base[k].get("scene_id")) for k in shared}) if shared else 0,
            "same_run_as": None if same_as == row["name"] else same_as,
            "sr_by_seed": None if seeds is None else [summarize_records(run)["sr"] for run in by_seed[row["folder"]]],
        }
        if i > 0 and shared:
            houses = [str(base[k].get("scene_id")) for k in shared]
            for key, get in (("sr", lambda e: float(bool(e.get("success")))), ("spl", lambda e: float(e.get("spl") or 0.0))):
                d = clustered_bootstrap([get(base[k]) for k in shared], [get(eps[k]) for k in shared], houses,
                                        samples=samples, seed=seed)
                out.update({f"d_{key}": d.diff, f"d_{key}_lo": d.lo, f"d_{key}_hi": d.hi})
            both = [k for k in shared if "first_sighting_step" in base[k] and "first_sighting_step" in eps[k]
                    and not base[k].get("error") and not eps[k].get("error")]
            if both:
                d = clustered_bootstrap([_sighting_steps(base[k], budgets[base_folder]) for k in both],
                                        [_sighting_steps(eps[k], budgets[row["folder"]]) for k in both],
                                        [str(base[k].get("scene_id")) for k in both], samples=samples, seed=seed)
                out.update(d_sighting=d.diff, d_sighting_lo=d.lo, d_sighting_hi=d.hi)
        rows.append(out)
    return rows


def _p(x: float | None, signed: bool = False) -> str:
    if x is None:
        return "-"
    v = 100 * x if abs(100 * x) >= 0.05 else 0.0  # no "-0.0"
    return f"{v:+.1f}" if signed else f"{v:.1f}"


def _n(x: float | None, fmt: str) -> str:
    return "-" if x is None else fmt.format(x)


COLUMNS = ("group", "variant", "n", "SR", "SPL", "steps", "first sighting (median / mean)", "never sighted %", "s/episode",
           "ms/step", "gate skip %", "dSR vs base [95% CI]", "dSPL vs base [95% CI]", "d first sighting vs base [95% CI]")
"""Table columns; every interval is house-clustered (``INTERVAL_NOTE``)."""
SEED_COLUMN = "SR by seed"
"""The column after SR of a table run under several seeds (``seeds``): each seed's SR, in order."""


def table_columns(rows: list[dict[str, Any]]) -> tuple[str, ...]:
    """`COLUMNS`, with `SEED_COLUMN` after SR when the rows ran under several seeds."""
    if not any(r.get("sr_by_seed") is not None for r in rows):
        return COLUMNS
    at = COLUMNS.index("SR") + 1
    return COLUMNS[:at] + (SEED_COLUMN,) + COLUMNS[at:]


def _ci(r: dict[str, Any], key: str, fmt) -> str:
    return "-" if r.get(key) is None else f"{fmt(r[key])} [{fmt(r[key + '_lo'])}, {fmt(r[key + '_hi'])}]"


def _cells(r: dict[str, Any]) -> list[str]:
    n = f"{r['n']}" + (f" ({r['errors']} err)" if r["errors"] else "")
    name = r["variant"] + (f" (= {r['same_run_as']})" if r.get("same_run_as") else "")
    sighting = "-" if r.get("sighting_median") is None else f"{r['sighting_median']:.0f} / {r['sighting_mean']:.1f}"
    by_seed = [" / ".join(_p(x) for x in r["sr_by_seed"])] if r.get("sr_by_seed") is not None else []
    return [r["group"], name, n, _p(r["sr"]), *by_seed, _p(r["spl"]), _n(r["steps"], "{:.1f}"), sighting, _p(r.get("never_sighted")),
            _n(r["s_per_episode"], "{:.2f}"), _n(r["ms_per_step"], "{:.1f}"), _p(r["gate_skip_rate"]),
            _ci(r, "d_sr", lambda x: _p(x, True)), _ci(r, "d_spl", lambda x: _p(x, True)),
            _ci(r, "d_sighting", lambda x: f"{x:+.1f}")]


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """The comparison table as GitHub markdown (SR, SPL, skip rate and dSR in percent points)."""
    columns = table_columns(rows)
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in _cells(r)) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def house_warning(rows: list[dict[str, Any]]) -> str | None:
    """One line when the rows' shared episodes come from fewer than MIN_HOUSES houses, else None."""
    houses = max((r["houses"] for r in rows), default=0)
    if not rows or houses >= MIN_HOUSES:
        return None
    n = max((r["n"] for r in rows), default=0)
    return (f"warning: the {n} episodes come from {houses} house{'' if houses == 1 else 's'}, and the intervals resample "
            f"houses: with fewer than {MIN_HOUSES} they cannot tell the variants apart, so no difference in this table "
            f"means anything. Take episodes spread over the houses: --spread-houses (run.spread_houses=true) with "
            f"--episodes N of at least {MIN_HOUSES} houses' worth (docs/ablations.md).")


def write_tables(out_dir: Path) -> Path:
    """(Re)write table.md, table.csv and, for a two-axis grid, heatmap.png from the runs; returns table.md."""
    out_dir = Path(out_dir)
    rows = ablation_rows(out_dir)
    manifest = json.loads((out_dir / MANIFEST).read_text())
    houses = max((r["houses"] for r in rows), default=0)
    note = ("SR, SPL, never sighted, gate skip, dSR and dSPL in %; first sighting in steps (the world's first_sighting_step: "
            "median / mean over the episodes that sighted the goal). Differences are variant - base over the same episodes "
            "(d first sighting counts an episode that never sighted the goal at the step budget); intervals: "
            f"{INTERVAL_NOTE} ({houses} house{'' if houses == 1 else 's'}, {manifest.get('bootstrap_samples', 2000)} resamples, seed {manifest.get('seed', 0)}).\n")
    if manifest.get("seeds") is not None:
        seeds = ", ".join(str(x) for x in manifest["seeds"])
        note += (f"Every row ran each episode under run.seed {seeds}; n counts (episode, seed) pairs, each paired with the "
                 "base's same pair, and a drawn house brings all its pairs. SR by seed: each seed's SR, in that order.\n")
    warn = house_warning(rows)
    head = f"# Ablation: {manifest['grid_file']}\n\n" + (f"> **{warn}**\n\n" if warn else "")
    R.atomic_write_text(out_dir / "table.md", head + table_markdown(rows) + "\n" + note)
    buf = io.StringIO()
    fields = ["group", "variant", "n", "errors", "sr", "spl", "steps", "s_per_episode", "ms_per_step",
              "gate_skip_rate", "d_sr", "d_sr_lo", "d_sr_hi", "folder", "same_run_as", "sighting_median", "sighting_mean",
              "never_sighted", "d_spl", "d_spl_lo", "d_spl_hi", "d_sighting", "d_sighting_lo", "d_sighting_hi", "houses"]
    csv_rows = rows
    if manifest.get("seeds") is not None:
        fields.append("sr_by_seed")  # space-separated, in the order of the manifest's seeds
        csv_rows = [{**r, "sr_by_seed": " ".join("" if x is None else f"{x:.4f}" for x in r["sr_by_seed"])} for r in rows]
    writer = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(csv_rows)
    R.atomic_write_text(out_dir / "table.csv", buf.getvalue())
    grid = manifest.get("grid")
    if grid and len(grid["axes"]) == 2:
        from aecnav_cli.bench.plots import heatmap_png

        png = heatmap_png(rows, grid)
        if png is not None:
            R.atomic_write_bytes(out_dir / "heatmap.png", png)
    return out_dir / "table.md"
