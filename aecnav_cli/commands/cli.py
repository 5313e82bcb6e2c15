"""The `aecnav` command. Thin: parse, load the config, call into the rest.

Nothing heavy is imported at module level: `aecnav --help` and `aecnav plugins` must not import
torch, open3d or cv2.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from aecnav_cli import __version__
from aecnav_cli.errors import EXIT_INTERRUPTED, AecnavError

app = typer.Typer(
    name="aecnav",
    help="Zero-shot, open-vocabulary object-goal navigation (AECNav).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
config_app = typer.Typer(help="Show and validate run configs.", no_args_is_help=True)
app.add_typer(config_app, name="config")

# markup off: paths, targets, category names and --set keys are the user's text, never rich markup
# ("x[/red].yaml" is a file name); colour comes from Text styles only (see _tagged)
console = Console(markup=False)
err_console = Console(stderr=True, markup=False)


def _tagged(tag: str, style: str, text: str) -> Text:
    """``tag`` in ``style``, then ``text`` as it is (no markup parsed in it)."""
    return Text.assemble((tag, style), " ", str(text))

SetOption = typer.Option(None, "--set", help="override a config field: dotted.path=value (YAML-typed); repeatable")
TrustOption = typer.Option(False, "--trust-remote-code", help="allow backends to run code the config names (torch.hub, "
                           "Hugging Face remote code, pickles, checkouts on sys.path); see docs/security.md")


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"aecnav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version_callback, is_eager=True, help="print the version and exit"),
    debug: bool = typer.Option(False, "--debug", help="print tracebacks of handled errors, refusals and Ctrl-C "
                               "(= AECNAV_DEBUG=1), for a bug report"),
) -> None:
    """Zero-shot, open-vocabulary object-goal navigation (AECNav)."""
    if debug:
        import os

        os.environ["AECNAV_DEBUG"] = "1"  # worker processes inherit it


# --- plugins -----------------------------------------------------------------------------------


@app.command()
def plugins(
    as_json: bool = typer.Option(False, "--json", help="print plain data instead of a table"),
    options: bool = typer.Option(False, "--options", help="also list each backend's settings"),
) -> None:
    """List the installed plugins and the backends they register."""
    from aecnav_cli.registry import get_registry

    registry = get_registry()
    rows = []
    for spec in registry.backends():
        row = {
            "kind": spec.kind,
            "name": spec.name,
            "plugin": spec.plugin,
            "distribution": spec.distribution,
            "version": spec.version,
            "status": "ok",
            "ready": spec.missing() or "yes",
            "description": spec.description,
        }
        if options:
            row["options"] = {
                name: {
                    "type": _type_name(field.annotation, field.metadata, name, field),
                    "default": _plain(field.get_default(call_default_factory=True)),
                    "description": field.description,
                }
                for name, field in spec.settings.model_fields.items()
            }
        rows.append(row)
    for (kind, name), specs in registry.conflicts().items():
        owners = "both " + " and ".join(f"{s.distribution} ({s.plugin})" for s in specs)
        if len({s.distribution for s in specs}) == 1:  # one package's two entry points: its bug, not a clash
            owners = f"{specs[0].distribution} twice (entry points {', '.join(s.plugin for s in specs)})"
        rows.append({"kind": kind, "name": name, "plugin": ", ".join(s.plugin for s in specs),
                     "distribution": ", ".join(s.distribution for s in specs), "version": "",
                     "status": "conflict", "ready": "", "description": f"registered by {owners}; select one as "
                     + " or ".join(f"type: {s.qualified}" for s in specs)})
    for spec in registry.shadowed():
        rows.append({"kind": spec.kind, "name": spec.qualified, "plugin": spec.plugin, "distribution": spec.distribution,
                     "version": spec.version, "status": "shadowed", "ready": spec.missing() or "yes",
                     "description": f"shares the built-in's name '{spec.name}', which keeps selecting the built-in; "
                                    f"select this one as type: {spec.qualified}"})
    for info in registry.plugins:
        if info.status != "ok":
            rows.append({"kind": "-", "name": info.name, "plugin": info.name, "distribution": info.distribution,
                         "version": info.version, "status": info.status, "ready": "", "description": info.error or ""})
    if as_json:
        sys.stdout.write(json.dumps(rows, indent=2) + "\n")
        return
    if console.width < WIDE_TABLE_COLUMNS:  # a seven-column table wraps every cell: one block per backend instead
        for line in plugin_lines(rows, console.width):
            console.print(line, highlight=False, soft_wrap=True)
        if options:
            _print_options(rows)
        return
    table = Table(title="AECNav backends")
    for col in ("kind", "name", "distribution", "version", "status", "ready", "description"):
        table.add_column(col, overflow="fold")
    for row in rows:
        style = {"ok": "", "not loaded": "dim", "shadowed": "yellow"}.get(row["status"], "red")
        if style == "" and row["ready"] != "yes":
            style = "yellow"
        cells = (row["kind"], row["name"], row["distribution"], row["version"], row["status"], row["ready"], row["description"])
        table.add_row(*cells, style=style)  # the console parses no markup: "[radio]" is text
    console.print(table)
    if options:
        _print_options(rows)


def _print_options(rows: list[dict]) -> None:
    """Each backend's settings: a table per backend, or a block per field in a narrow terminal."""
    for row in rows:
        if "options" not in row:
            continue
        if console.width < WIDE_TABLE_COLUMNS:
            for line in option_lines(row, console.width):
                console.print(line, highlight=False, soft_wrap=True)
            continue
        sub = Table(title=f"{row['kind']} {row['name']}: settings")
        for col in ("field", "type", "default", "description"):
            sub.add_column(col, overflow="fold")
        for name, opt in row["options"].items():
            sub.add_row(name, opt["type"], json.dumps(opt["default"]), opt["description"] or "")
        console.print(sub)


from aecnav_cli.commands.plugin_listing import WIDE_TABLE_COLUMNS, option_lines, plugin_lines  # noqa: E402


def _type_name(annotation, metadata=(), name=None, field=None) -> str:
    from aecnav_cli.config.bounds import added_range
    from aecnav_cli.registry.types import type_name

    added = added_range(name, field) if name is not None else ""  # the sane range where the model sets none
    return type_name(annotation, metadata) + (f", {added}" if added else "")


def _plain(value):
    try:
        json.dumps(value)
        return value
    except TypeError:
        return repr(value)


# --- config ------------------------------------------------------------------------------------


@config_app.command("show")
def config_show(config: Path = typer.Argument(..., help="a run config YAML file"), overrides: Optional[List[str]] = SetOption,
                explain: bool = typer.Option(False, "--explain", help="comment every field with its description, default and range")) -> None:
    """Print the resolved config (defaults filled in, overrides applied) as YAML."""
    from aecnav_cli.config import load_config

    cfg = load_config(config, overrides or [])
    if explain:
        from aecnav_cli.commands.explain import explain_yaml

        sys.stdout.write(explain_yaml(cfg))
        return
    sys.stdout.write(cfg.to_yaml())


@config_app.command("validate")
def config_validate(configs: List[Path] = typer.Argument(..., help="run config YAML files (e.g. configs/paper/*.yaml)"), overrides: Optional[List[str]] = SetOption) -> None:
    """Check configs; exits non-zero with a one-line error at the first invalid one."""
    from aecnav_cli.config import load_config

    from aecnav_cli.trust import trusted_sections

    for config in configs:
        cfg = load_config(config, overrides or [])
        console.print(f"{config}: valid ({cfg.world_kind} {cfg.world.type}, encoder {cfg.encoder.type}, detector {cfg.detector.type})")
        for section in trusted_sections(cfg):  # a stranger's config may say so itself: make it visible
            console.print(f"note: {section}.trust_remote_code is true: the {section} may run code this config names (docs/security.md)")


# --- conformance -------------------------------------------------------------------------------


@app.command()
def check(
    kind: str = typer.Argument(..., help="encoder, detector, sim or robot"),
    name: str = typer.Argument(..., help="the backend's registered name"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="a settings field: field=value; repeatable"),
    trust_remote_code: bool = TrustOption,
) -> None:
    """Run the conformance checks on a backend (for plugin authors)."""
    from aecnav_cli.checker import check_backend

    if trust_remote_code:
        from aecnav_cli.trust import grant

        grant()

    settings = {}
    for text in overrides or []:
        from aecnav_cli.config import parse_override

        path, value = parse_override(text)
        settings[".".join(path)] = value
    report = check_backend(kind, name, settings)
    for line in report.passed:
        console.print(_tagged("ok  ", "green", line), highlight=False)
    for line in report.warnings:
        console.print(_tagged("WARN", "yellow", line), highlight=False)
    for line in report.failed:
        console.print(_tagged("FAIL", "red", line), highlight=False)
    if report.failed:
        raise typer.Exit(1)


# --- run, ablate, report ------------------------------------------------------------------------


@app.command()
def run(
    config: Optional[Path] = typer.Option(None, "--config", "-c", help="run config YAML (e.g. configs/default.yaml)"),
    overrides: Optional[List[str]] = SetOption,
    episodes: Optional[int] = typer.Option(None, "--episodes", "-n", help="run the first N episodes (= --set run.episodes=N)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="results folder (default: results/<timestamp>)"),
    resume: Optional[Path] = typer.Option(None, "--resume", help="continue the run in this folder: only episodes not yet in it"),
    workers: Optional[int] = typer.Option(None, "--workers", "-w", help="parallel worker processes (= --set run.workers=N)"),
    record: bool = typer.Option(False, "--record", help="write a video and a step log per episode (= --set run.record=true)"),
    record_frames: Optional[Path] = typer.Option(None, "--record-frames", help="write the frames (.npz, for benchmarks/step_latency.py) of the episode; a folder for several"),
    target: Optional[str] = typer.Option(None, "--target", help="what to find, in plain words ('coffee machine'): only episodes of that category"),
    retry_errors: bool = typer.Option(False, "--retry-errors", help="with --resume: also rerun the episodes that ended in an error (timeout, crash, exception)"),
    trust_remote_code: bool = TrustOption,
    view: Optional[str] = typer.Option(None, "--view", help="stream every episode live to a viewer: 'rerun' (pip install 'aecnav\\[viz]')"),
    rrd: Optional[Path] = typer.Option(None, "--rrd", help="save every episode as a rerun recording: FILE.rrd (one episode) or a folder"),
) -> None:
    """Run the configured episodes and print SR, SPL, soft SPL, DTG, steps, latency per stage, failure causes.

    Exit code 0 when every episode ran, 1 when some ended in an error (the first is printed), 2 when
    the run could not start or was refused, 3 when the disk is full, 4 when the results folder cannot
    be written (read-only), 5 when it vanished, 130 when interrupted (Ctrl-C); docs/exit-codes.md.
    """
    from aecnav_cli.bench.benchmark import default_out_dir, format_summary_table, run_benchmark
    from aecnav_cli.bench.progress import benchmark_progress
    from aecnav_cli.config import load_config, apply_overrides

    extra = list(overrides or [])
    if episodes is not None:
        extra.append(f"run.episodes={episodes}")
    if workers is not None:
        extra.append(f"run.workers={workers}")
    if record:
        extra.append("run.record=true")
    if resume is not None:
        if out is not None and out != resume:
            raise AecnavError("give either --out or --resume DIR (the run continues in DIR)")
        out_dir = resume
        cfg = load_config(config, extra) if config is not None else None
        if cfg is None and extra:
            from aecnav_cli.bench.results import read_config_data
            from aecnav_cli.config import RunConfig

            cfg = apply_overrides(RunConfig.from_data(read_config_data(resume)), extra)
            from aecnav_cli.bench.results import check_same_config

            check_same_config(read_config_data(resume), cfg.to_data(), resume,
                              fix="drop that --set to continue the run (a resume may change only how it runs), or give a new --out")
    else:
        if config is None:
            raise AecnavError("no config given; pass --config FILE (e.g. --config configs/default.yaml) or --resume DIR")
        cfg = load_config(config, extra)
        out_dir = out or (Path(cfg.run.out) if cfg.run.out else default_out_dir())
    if target is not None:
        if resume is not None:
            raise AecnavError("--target starts a new run; --resume DIR continues one with the target it was started with")
        from aecnav_cli.config.targets import config_with_target

        cfg = config_with_target(cfg, target)
    if trust_remote_code:  # a resume keeps its saved config as it was: the flag then only allows, for this process
        from aecnav_cli.trust import grant

        cfg = grant(cfg if resume is None else None) or cfg
    from aecnav_cli.bench.views import rerun_runner_factory
    from aecnav_cli.viz.rerun_view import recordings_note

    factory = rerun_runner_factory(view, rrd, cfg)  # None without --view/--rrd
    try:
        with benchmark_progress(console) as progress:
            summary = run_benchmark(cfg, out_dir, resume=resume is not None, progress=progress, record_frames=record_frames,
                                    retry_errors=retry_errors, runner_factory=factory)
    except KeyboardInterrupt:
        saved = (Path(out_dir) / "episodes.jsonl").exists()
        err_console.print("interrupted: " + (f"the finished episodes are saved; continue with aecnav run --resume {out_dir}"
                                             if saved else "no episode had finished, nothing was kept"), highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_INTERRUPTED)
    console.print(format_summary_table(summary, title=f"AECNav: {out_dir}"))
    console.print(f"results: {out_dir}/episodes.jsonl, {out_dir}/summary.json, {out_dir}/config.yaml" + recordings_note(out_dir, rrd))
    if summary.get("n_errors"):
        from aecnav_cli.bench.benchmark import errors_message

        err_console.print(_tagged("error:", "red", errors_message(out_dir, summary)), highlight=False, soft_wrap=True)
        raise typer.Exit(1)


@app.command()
def find(
    target: str = typer.Argument(..., help="what to find, in plain words, e.g. 'coffee machine'"),
    config: Optional[Path] = typer.Option(None, "--config", "-c", help="run config YAML (default: the built-in copy of configs/default.yaml)"),
    overrides: Optional[List[str]] = SetOption,
    episodes: Optional[int] = typer.Option(None, "--episodes", "-n", help="run the first N episodes of that target"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="results folder (default: results/<timestamp>)"),
    workers: Optional[int] = typer.Option(None, "--workers", "-w", help="parallel worker processes"),
    record: bool = typer.Option(False, "--record", help="write a video and a step log per episode"),
) -> None:
    """Short for `aecnav run --target TARGET`, on the default config unless --config names another."""
    import inspect

    from aecnav_cli.config.targets import default_config_path

    defaults = {k: getattr(p.default, "default", p.default) for k, p in inspect.signature(run).parameters.items()}
    run(**{**defaults, "config": config or default_config_path(), "overrides": overrides, "episodes": episodes, "out": out,
           "workers": workers, "record": record, "target": target})  # run's other options keep their defaults


@app.command()
def ablate(
    config: Path = typer.Option(..., "--config", "-c", help="the base config YAML"),
    grid: Path = typer.Option(..., "--grid", "-g", help="the grid file (e.g. configs/ablations/quick.yaml)"),
    overrides: Optional[List[str]] = SetOption,
    episodes: Optional[int] = typer.Option(None, "--episodes", "-n", help="episodes per variant"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="ablation folder (default: results/ablate-<timestamp>); rerun to resume"),
    spread_houses: bool = typer.Option(False, "--spread-houses", help="take the episodes round-robin over the houses "
                                       "(run.spread_houses=true): a small subset the intervals can use"),
    seeds: Optional[str] = typer.Option(None, "--seeds", help="run every row under each of these run.seed values and pool "
                                        "them, e.g. 0,1 (the grid file's seeds otherwise)"),
    trust_remote_code: bool = TrustOption,
) -> None:
    """Run every variant of a grid on the same episodes; write table.md, table.csv (and a lambda heatmap)."""
    from aecnav_cli.bench.ablate import parse_seeds, run_ablation
    from aecnav_cli.bench.benchmark import default_out_dir
    from aecnav_cli.bench.progress import ablation_progress
    from aecnav_cli.config import load_config

    from aecnav_cli.files.safeyaml import read_yaml_file

    seed_list = parse_seeds(seeds) if seeds is not None else None  # bad input refused before anything runs
    read_yaml_file(grid, "grid file")  # size, nesting and alias limits before the grid is parsed
    cfg = load_config(config, [*(overrides or []), *(["run.spread_houses=true"] if spread_houses else [])])
    if trust_remote_code:
        from aecnav_cli.trust import grant

        cfg = grant(cfg)
    if out is None:
        stamp = default_out_dir()
        out = stamp.parent / f"ablate-{stamp.name}"
    with ablation_progress(console) as progress:
        table = run_ablation(cfg, grid, episodes=episodes, out_dir=out, progress=progress, seeds=seed_list)
    console.print(Path(table).read_text())
    console.print(f"tables: {table}, {Path(table).with_suffix('.csv')}")
    from aecnav_cli.bench.ablate import ablation_rows, house_warning

    warn = house_warning(ablation_rows(Path(out)))
    if warn:
        console.print(warn, style="bold yellow")  # markup is off: the text is printed as it is


@app.command()
def report(result_dir: Path = typer.Argument(..., help="a run or ablation results folder")) -> None:
    """Write a self-contained report.html (works offline) for a results folder."""
    from aecnav_cli.bench.report import write_report

    if not result_dir.is_dir():
        raise AecnavError(f"{result_dir}: no such results folder")
    console.print(f"report: {write_report(result_dir)}")


@app.command()
def failures(
    result_dir: Path = typer.Argument(..., help="a run's results folder (what aecnav run --out wrote)"),
    as_json: bool = typer.Option(False, "--json", help="print plain data instead of text"),
) -> None:
    """Why each failed episode failed: its cause, a one-line verdict and the evidence (docs/failures.md)."""
    from aecnav_cli.bench.failures import analyse, render_text
    from aecnav_cli.bench.results import to_json

    found = analyse(result_dir)
    if as_json:
        sys.stdout.write(to_json(found, indent=1) + "\n")
    else:
        sys.stdout.write(render_text(found) + "\n")


@app.command()
def replay(
    log: Path = typer.Argument(..., help="a recorded episode's step-log folder"),
    frame: Optional[int] = typer.Option(None, "--frame", help="render only this step, as PNG"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="the file to write (.mp4, .gif or .png)"),
    view: Optional[str] = typer.Option(None, "--view", help="stream the episode to a viewer instead: 'rerun'"),
    rrd: Optional[Path] = typer.Option(None, "--rrd", help="save the episode as a rerun recording (FILE.rrd) instead"),
) -> None:
    """Re-render a recorded episode's video, or one frame, from its step log (or stream it to rerun)."""
    from aecnav_cli.viz.rerun_view import make_target, replay_to_rerun

    target = make_target(view, Path(rrd) if rrd is not None else None, n_episodes=1)
    if target is not None:
        written = replay_to_rerun(log, target)
        console.print(f"streamed {log} to rerun" + (f"; wrote {written}" if written else ""))
        if out is None and frame is None:
            return
    from aecnav_cli.viz.replay import replay as do_replay

    console.print(f"wrote {do_replay(log, out=out, frame=frame)}")


# --- sim ---------------------------------------------------------------------------------------

sim_app = typer.Typer(help="The embedded procedural simulator.", no_args_is_help=True)
app.add_typer(sim_app, name="sim")


@sim_app.command("preview")
def sim_preview(
    seed: int = typer.Option(0, "--seed", help="house set seed"),
    out: Path = typer.Option(Path("preview"), "--out", "-o", help="folder for rgb.png, depth.png, instances.png, plan.png"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="a procedural-sim setting: field=value; repeatable"),
) -> None:
    """Render the start view and the plan of a procedural house with its first episode."""
    from aecnav_cli.config import _validate, parse_override
    from aecnav_cli.registry import get_registry

    spec = get_registry().get("sim", "procedural")
    fields = {}
    for text in overrides or []:
        path, value = parse_override(text)
        fields[".".join(path)] = value
    settings = _validate(spec.settings, fields, "sim")
    from aecnav_plugins.sims.procedural.preview import write_preview

    try:
        result = write_preview(settings, seed, out)
    except ValueError as exc:
        raise AecnavError(str(exc)) from None
    console.print(result["description"], highlight=False)


@sim_app.command("export")
def sim_export(
    out: Path = typer.Option(..., "--out", "-o", help="a new (or empty) folder; it gets data/scene_datasets and data/datasets as habitat-lab lays them out"),
    fmt: str = typer.Option("habitat", "--format", help="habitat: a Habitat scene dataset and ObjectNav json.gz episodes"),
    seed: Optional[int] = typer.Option(None, "--seed", help="house set seed (= --set sim.seed=N)"),
    scenes: Optional[int] = typer.Option(None, "--scenes", help="houses (= --set sim.num_scenes=N)"),
    episodes_per_scene: Optional[int] = typer.Option(None, "--episodes-per-scene", help="episodes per house (= --set sim.episodes_per_scene=N)"),
    split: str = typer.Option("val", "--split", help="split folder name of the episodes"),
    navmesh: Optional[bool] = typer.Option(None, "--navmesh/--no-navmesh", help="bake navmeshes with habitat-sim (default: when it is installed)"),
    overrides: Optional[List[str]] = typer.Option(None, "--set", help="a procedural-sim setting: [sim.]field=value; repeatable"),
) -> None:
    """Write the embedded houses and their episodes in Habitat's format (docs/benchmarks.md: any Habitat method can run them)."""
    from aecnav_cli.config import _validate, parse_override
    from aecnav_cli.registry import get_registry

    if fmt != "habitat":
        raise AecnavError(f"--format {fmt!r}: the only export format is 'habitat'")
    fields = {}
    for text in overrides or []:
        path, value = parse_override(text)
        fields[".".join(path[1:] if path[:1] == ["sim"] and len(path) > 1 else path)] = value
    for key, value in (("seed", seed), ("num_scenes", scenes), ("episodes_per_scene", episodes_per_scene)):
        if value is not None:
            fields[key] = value
    settings = _validate(get_registry().get("sim", "procedural").settings, fields, "sim")
    from aecnav_plugins.sims.procedural.habitat_export import export_habitat

    report = export_habitat(settings, out, split=split, navmesh=navmesh)
    console.print(f"wrote {report.episodes} episodes in {len(report.houses)} house(s) to {report.out} "
                  f"(navmesh: {'baked with habitat-sim' if report.navmesh else 'none; habitat-lab >= 0.2.5 recomputes it'})", highlight=False)
    console.print(f"episodes: {report.episodes_file}", highlight=False)
    for note in report.notes:
        console.print(f"note: {note}", highlight=False)


# --- robot (aecnav_cli/commands/robot.py) -------------------------------------------------------------

from aecnav_cli.commands.robot import robot_app  # noqa: E402  (typer and rich only)
app.add_typer(robot_app, name="robot")

# --- confusers ---------------------------------------------------------------------------------

confusers_app = typer.Typer(help="Confuser categories per target (the LLM-generated cache).", no_args_is_help=True)
app.add_typer(confusers_app, name="confusers")


@confusers_app.command("generate")
def confusers_generate(
    targets: str = typer.Option(..., "--targets", help="comma-separated target names, e.g. 'chair,coffee machine'"),
    provider: str = typer.Option("openai-compatible", "--provider", help="only 'openai-compatible' (DeepSeek, ollama, vLLM, OpenAI...)"),
    base_url: str = typer.Option(..., "--base-url", envvar="AECNAV_LLM_BASE_URL", help="API root, e.g. http://localhost:11434/v1"),
    model: str = typer.Option(..., "--model", envvar="AECNAV_LLM_MODEL", help="model name at that endpoint"),
    api_key_env: str = typer.Option("OPENAI_API_KEY", "--api-key-env", help="environment variable holding the API key (unset = none)"),
    cache: Optional[Path] = typer.Option(None, "--cache", help="confuser cache file (default: configs/confusers.json)"),
    overwrite: bool = typer.Option(False, "--overwrite", help="replace targets already in the cache"),
    proxy: Optional[str] = typer.Option(None, "--proxy", envvar="AECNAV_LLM_PROXY", help="http://HOST:PORT of a proxy to "
                                        "tunnel an https --base-url through (http_proxy and its kin are ignored)"),
    timeout: float = typer.Option(120.0, "--timeout", help="seconds one request may take in all (connecting: 10 s at "
                                  "most, a silent server: 30 s); a server trickling its answer is given up on then"),
) -> None:
    """Ask an LLM for up to three visually similar categories per target and merge them into the cache."""
    import os

    from aecnav_cli.commands.confusers_llm import generate_confusers, merge_generated

    if provider != "openai-compatible":
        raise AecnavError(f"--provider {provider}: unknown; use 'openai-compatible' (any endpoint with /chat/completions)")
    names = [t.strip() for t in targets.split(",") if t.strip()]
    try:
        generated = generate_confusers(names, base_url=base_url, model=model, api_key=os.environ.get(api_key_env),
                                       timeout_s=timeout, proxy=proxy)
    except ValueError as exc:
        raise AecnavError(str(exc)) from None
    table, changed = merge_generated(generated, model=model, path=cache, overwrite=overwrite)
    for target, confusers in generated.items():
        mark = "" if target in changed else " (kept the cached entry; --overwrite replaces it)"
        console.print(f"{target}: {', '.join(confusers) or '-'}{mark}", highlight=False)
    console.print(f"cache: {table.path}")


from aecnav_cli.datasets.cli import datasets_app  # noqa: E402 (typer and rich only)

app.add_typer(datasets_app, name="datasets")


def debug_requested() -> bool:
    """``aecnav --debug ...`` or ``AECNAV_DEBUG=1``: show the tracebacks of handled errors too."""
    import os

    return os.environ.get("AECNAV_DEBUG", "").strip().lower() in ("1", "true", "yes")


def _print_error(text: str) -> None:
    err_console.print(_tagged("error:", "red", text), highlight=False, soft_wrap=True)


def main() -> None:
    """Console-script entry point: user errors print one line and exit with their code (docs/exit-codes.md),
    no traceback unless ``--debug`` or ``AECNAV_DEBUG=1`` asks for one."""
    import errno
    import os
    import traceback

    try:
        app()
    except AecnavError as exc:
        if debug_requested():
            traceback.print_exc()
        _print_error(str(exc))
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:  # outside a run's own handling (start-up, a report, a download)
        if debug_requested():
            traceback.print_exc()
        err_console.print("interrupted", highlight=False)
        sys.exit(EXIT_INTERRUPTED)
    except OSError as exc:  # a full or read-only disk met outside a results folder's own handling
        from aecnav_cli.errors import results_io_error

        if exc.errno not in (errno.ENOSPC, errno.EROFS, getattr(errno, "EDQUOT", errno.ENOSPC)):
            raise
        if debug_requested():
            traceback.print_exc()
        where = Path(exc.filename).parent if exc.filename else Path.cwd()
        err = results_io_error(exc, where, "writing", "run the command again")
        _print_error(str(err))
        sys.exit(err.exit_code)


if __name__ == "__main__":
    main()
