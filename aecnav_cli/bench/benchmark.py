"""Run a benchmark into a results folder: fresh, or resumed after a crash, Ctrl-C or kill -9.

This is what ``aecnav run`` calls; the folder layout is described in :mod:`aecnav_cli.bench.results`.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections import Counter
from pathlib import Path
from typing import Any, Callable

import yaml

from aecnav_cli.bench import results as R
from aecnav_cli.bench.executors import LocalPool, Outputs, RunnerFactory, execute
from aecnav_cli.bench.lock import FolderLock
from aecnav_cli.episode.runner import EpisodeRunner, select_episodes
from aecnav_cli.bench.summary import write_summary
from aecnav_cli.errors import AecnavError, results_io_error
from aecnav_cli.kinds import EpisodeSpec

Progress = Callable[[int, int, "dict | None"], None]
"""``progress(done, total, result)``: once with ``result=None`` before the first episode (``done``
counts the episodes a resume found already finished), then once per finished episode."""


def list_episodes(cfg: Any, registry: Any = None) -> list[EpisodeSpec]:
    """The run's episodes of the world's set (``runner.select_episodes``), building only the world."""
    if registry is None:
        from aecnav_cli.registry import get_registry

        registry = get_registry()
    try:
        world = registry.create(cfg.world_kind, cfg.world)
        try:
            specs = list(world.episodes())
        finally:
            world.close()
    except ValueError as exc:  # settings in range that still leave no world (an agent too big for every house)
        raise AecnavError(f"{cfg.world_kind} {cfg.world.type} cannot make its episodes with these settings: "
                          f"{' '.join(str(exc).split())[:300]}; check them with aecnav config show --explain") from exc
    return select_episodes(specs, cfg.run.episodes, cfg.run.spread_houses)


def check_episode_list(specs: list[EpisodeSpec], cfg: Any) -> None:
    """One-line error for an episode set a run cannot use: empty, or with repeated ids."""
    world = f"{cfg.world_kind} {cfg.world.type}"
    if not specs:
        raise AecnavError(f"{world} has no episodes to run; check its episode settings (`aecnav config show`)")
    counts = Counter(s.episode_id for s in specs)
    repeated = [eid for eid, n in counts.items() if n > 1]
    if repeated:
        shown = ", ".join(repr(e)[:80] for e in repeated[:5]) + (f" and {len(repeated) - 5} more" if len(repeated) > 5 else "")
        raise AecnavError(f"{world}'s episode set repeats the episode ids {shown}; results are keyed by id, "
                          "so give every episode its own id")


def default_out_dir(root: Path = Path("results")) -> Path:
    """``results/<UTC timestamp>``, a new folder for a run that names no ``--out``."""
    import datetime as dt

    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y%m%d-%H%M%S")
    out, i = Path(root) / stamp, 1
    while out.exists():
        out, i = Path(root) / f"{stamp}-{i}", i + 1
    return out


def prepare_dir(cfg: Any, out_dir: Path, *, resume: bool, registry: Any = None) -> Any:
    """Create or check ``out_dir`` and return the config to run (the folder's own when ``cfg`` is None)."""
    out_dir = Path(out_dir)
    has_run = (out_dir / R.CONFIG_FILE).exists() or (out_dir / R.EPISODES_FILE).exists()
    if resume:
        stored = R.read_config_data(out_dir)
        R.check_same_confusers(out_dir)
        if cfg is None:
            from aecnav_cli.config import RunConfig

            cfg = RunConfig.from_data(stored, registry)
        else:
            R.check_same_config(stored, cfg.to_data(), out_dir)
            if R.extends(stored, cfg.to_data()):  # a longer run of the same episodes: record the new length
                stored = {**stored, "run": {**(stored.get("run") or {}), "episodes": cfg.run.episodes}}
                R.atomic_write_text(out_dir / R.CONFIG_FILE, yaml.safe_dump(stored, sort_keys=False))
        R.repair_jsonl(out_dir / R.EPISODES_FILE)
        return cfg
    if cfg is None:
        raise AecnavError("no config given; pass --config FILE (or --resume DIR to continue a run)")
    if has_run:
        raise AecnavError(f"{out_dir} already holds a run; continue it with --resume {out_dir}, or choose another --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    R.atomic_write_text(out_dir / R.CONFIG_FILE, yaml.safe_dump(cfg.to_data(), sort_keys=False))
    try:
        from aecnav_cli.registry import get_registry

        versions = (registry or get_registry()).versions_used(cfg)
    except Exception as exc:  # versions are a record, not a reason to refuse a run
        versions = {"error": f"{type(exc).__name__}: {exc}"}
    versions["confusers"] = R.confuser_record()
    R.atomic_write_text(out_dir / R.VERSIONS_FILE, R.to_json(versions, indent=2) + "\n")
    return cfg


def _record_dir(record_frames: Path | None, out_dir: Path, n_todo: int) -> tuple[Path | None, Path | None]:
    """``(folder, single_file)`` for ``record_frames``: a ``.npz`` path records one episode, anything else is a folder."""
    if record_frames is None:
        return None, None
    record_frames = Path(record_frames)
    if record_frames.suffix == ".npz":
        if n_todo != 1:
            raise AecnavError(f"--record-frames {record_frames}: a .npz file holds one episode, this run has {n_todo}; "
                              "pass --episodes 1 or a folder")
        return None, record_frames
    return record_frames, None


def run_benchmark(
    cfg: Any, out_dir: Path, *, resume: bool, progress: Progress | None = None,
    record_frames: Path | None = None, registry: Any = None, runner_factory: RunnerFactory | None = None,
    retry_errors: bool = False,
) -> dict:
    """Run ``cfg``'s episodes into ``out_dir`` and return the summary.

    ``resume``: continue the run in ``out_dir``, running only episodes not yet in its jsonl; ``cfg``
    may be None to use the folder's config, else it must agree with it (``run.workers``/executor may
    differ). ``retry_errors`` (with ``resume``): also rerun the episodes recorded as errors; their new
    lines supersede the old. ``record_frames``: a ``.npz`` file (one episode) or a folder
    (``<episode_id>.npz`` each), format in :class:`aecnav_cli.episode.runner._FrameRecorder`.
    ``registry``/``runner_factory``: the plugin registry and ``factory(cfg) -> EpisodeRunner`` to use
    (tests inject fakes; the factory must be picklable for worker processes; a registry without a
    factory runs the episodes in this process, unisolated, as a registry cannot be sent to one).

    The folder is locked for the whole call (:mod:`aecnav_cli.bench.lock`). A fresh run that fails
    before its first episode is recorded leaves no folder behind (nor the files it wrote in one).
    """
    out_dir = Path(out_dir)
    try:
        return _run_locked(cfg, out_dir, resume, progress, record_frames, registry, runner_factory, retry_errors)
    except OSError as exc:  # a full disk, a read-only or vanished folder: one line and its own exit code
        if not _about_results(exc, out_dir):
            raise  # a backend's own file (weights, an episode set): not the results folder's business
        raise results_io_error(exc, out_dir, "writing the results", _resume_advice(out_dir)) from None


def _about_results(exc: OSError, out_dir: Path) -> bool:
    """Whether ``exc`` is about the results folder: a full or read-only disk, the folder gone, or a path in it."""
    if exc.errno in (errno.ENOSPC, errno.EROFS, getattr(errno, "EDQUOT", errno.ENOSPC)) or not out_dir.is_dir():
        return True
    name = exc.filename
    try:
        return name is not None and Path(os.path.abspath(name)).is_relative_to(Path(os.path.abspath(out_dir)))
    except (TypeError, ValueError):
        return False


def _resume_advice(out_dir: Path) -> str:
    if os.path.lexists(out_dir / R.EPISODES_FILE):
        return f"continue the run with aecnav run --resume {out_dir}"
    return "run it again"


def _run_locked(cfg: Any, out_dir: Path, resume: bool, progress: Progress | None, record_frames: Path | None,
                registry: Any, runner_factory: RunnerFactory | None, retry_errors: bool) -> dict:
    """:func:`run_benchmark` once ``out_dir`` is a Path; OSErrors pass up to be put in one line."""
    if out_dir.exists() and not out_dir.is_dir():
        raise AecnavError(f"{out_dir} is a file, not a folder; give --out a folder for the results")
    if retry_errors and not resume:
        raise AecnavError("--retry-errors reruns the failed episodes of a run: use it with --resume DIR")
    if out_dir.is_dir():
        R.check_results_folder(out_dir)  # a link where a results file belongs: refused before anything is written
    if resume:
        R.read_config_data(out_dir)  # one line when there is no run to resume, before anything is created
    made = [p for p in (out_dir, *out_dir.parents) if not p.exists()]  # what mkdir creates, deepest first
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a parent that is a file, no permission, a read-only disk
        if exc.errno in (errno.ENOSPC, errno.EROFS, errno.EACCES, errno.EPERM):
            raise results_io_error(exc, out_dir.parent if out_dir.parent.is_dir() else out_dir, "creating the results "
                                   "folder", "run it again, or choose another --out") from None
        raise AecnavError(f"cannot create the results folder {out_dir} ({exc.strerror or exc}); choose another --out") from None
    lock = FolderLock(out_dir)
    try:
        lock.acquire()
    except BaseException:
        _remove_if_empty(made)
        raise
    jsonl = out_dir / R.EPISODES_FILE
    wrote: list[Path] = []
    try:
        if not resume and cfg is not None and not (out_dir / R.CONFIG_FILE).exists() and not jsonl.exists():
            wrote = [out_dir / R.CONFIG_FILE, out_dir / R.VERSIONS_FILE]
        cfg = prepare_dir(cfg, out_dir, resume=resume, registry=registry)
        _execute_into(cfg, out_dir, progress, record_frames, registry, runner_factory, retry_errors)
    except BaseException:
        if not jsonl.exists():  # nothing ran: leave no trace of this run
            for path in wrote:
                with contextlib.suppress(OSError):
                    path.unlink(missing_ok=True)
            lock.release()
            _remove_if_empty(made)
        raise
    finally:
        if jsonl.exists():
            with contextlib.suppress(OSError):  # also after Ctrl-C or a failure: the summary of what finished
                write_summary(out_dir)  # (a full disk may refuse it: it is recomputed from the jsonl next time)
        lock.release()
    return write_summary(out_dir)


def _remove_if_empty(folders: list[Path]) -> None:
    """Remove the folders this run created (deepest first) while they are empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return  # not empty (or gone): nothing of the user's is removed


def _execute_into(cfg: Any, out_dir: Path, progress: Progress | None, record_frames: Path | None,
                  registry: Any, runner_factory: RunnerFactory | None, retry_errors: bool) -> None:
    """The body of :func:`run_benchmark` once the folder is locked and prepared."""
    if runner_factory is None:
        runner_factory = EpisodeRunner if registry is None else _RegistryRunner(registry)
    local = cfg.run.executor == "local"
    in_process = local and isinstance(runner_factory, _RegistryRunner)
    one_file = record_frames is not None and Path(record_frames).suffix == ".npz"
    # worker processes start first, so their start-up overlaps the listing of the episodes here
    n_workers = 1 if one_file else max(1, min(cfg.run.workers, cfg.run.episodes or cfg.run.workers))
    pool = LocalPool(cfg, n_workers, runner_factory) if local and not in_process else None
    runner, finished = None, False
    jsonl = out_dir / R.EPISODES_FILE
    try:
        if in_process:
            runner = runner_factory(cfg)  # built once: it also lists the episodes
        specs = runner.episodes() if runner is not None else list_episodes(cfg, registry)
        check_episode_list(specs, cfg)
        done = {r["episode_id"] for r in R.read_episodes(jsonl) if not (retry_errors and r.get("error"))}
        todo = [s for s in specs if s.episode_id not in done]
        folder, single = _record_dir(record_frames, out_dir, len(todo))
        recordings = out_dir / "recordings" if cfg.run.record else None
        outputs = Outputs(frames_dir=folder, recordings_dir=recordings, frames_file=single)
        total, n_done = len(specs), len(specs) - len(todo)
        if pool is not None and todo:
            wait_for_workers(pool, cfg)  # a worker that cannot start fails here, before any progress is drawn
        if progress is not None:
            progress(n_done, total, None)

        def on_result(result: dict) -> None:
            nonlocal n_done
            R.append_jsonl(jsonl, result)
            n_done += 1
            if progress is not None:
                progress(n_done, total, result)

        execute(cfg, todo, on_result, runner_factory=runner_factory, outputs=outputs, runner=runner, pool=pool)
        finished = True
    finally:
        if pool is not None:
            pool.close(wait=finished)  # after an error or Ctrl-C, do not wait for queued episodes
        if runner is not None:
            runner.close()


def wait_for_workers(pool: LocalPool, cfg: Any) -> None:
    """Block until one of ``pool``'s workers has built its backends; a one-line error after ``run.startup_timeout_s``."""
    startup_s = getattr(cfg.run, "startup_timeout_s", None)
    if not pool.wait_ready(startup_s):
        raise AecnavError(
            f"no worker process finished building its backends within run.startup_timeout_s="
            f"{startup_s:g} s (a backend hanging while it loads?); fix the backend, or raise "
            "the limit with --set run.startup_timeout_s=SECONDS"
        )


def first_error(out_dir: Path) -> dict | None:
    """The first episode (in file order) whose latest result is an error, or None."""
    for rec in R.read_episodes(Path(out_dir) / R.EPISODES_FILE):
        if rec.get("error"):
            return rec
    return None


def errors_message(out_dir: Path, summary: dict) -> str:
    """One line for a run whose episodes errored: how many, the first error, where the rest is."""
    rec = first_error(out_dir) or {}
    text = " ".join(str(rec.get("error", "?")).split())
    if len(text) > 300:
        text = text[:297] + "..."
    return (
        f"{summary.get('n_errors')} of {summary.get('n_episodes')} episodes ended in an error; first, "
        f"{rec.get('episode_id')!r} ({rec.get('failure_cause')}): {text}. Tracebacks: the 'traceback' field of "
        f"{Path(out_dir) / R.EPISODES_FILE}; after fixing the cause, rerun them with "
        f"aecnav run --resume {out_dir} --retry-errors"
    )


class _RegistryRunner:
    """A picklable runner factory bound to one registry (only for in-process use with custom registries)."""

    def __init__(self, registry: Any) -> None:
        self.registry = registry

    def __call__(self, cfg: Any) -> EpisodeRunner:
        return EpisodeRunner(cfg, registry=self.registry)


# --------------------------------------------------------------------------------------------


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100.0 * x:.1f}"


def _num(x: float | None, fmt: str = "{:.2f}") -> str:
    return "-" if x is None else fmt.format(x)


COMPILE_SHOWN_S = 0.05
"""The summary table names the compile time from this many seconds on."""


def format_summary_table(summary: dict, title: str = "Benchmark summary"):
    """A rich Table of a summary (SR, SPL and soft SPL in percent, like the paper)."""
    from rich.table import Table

    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        ("episodes", f"{summary.get('n_episodes', 0)}" + (f" ({summary['n_errors']} errors)" if summary.get("n_errors") else "")),
        ("SR (%)", _pct(summary.get("sr"))),
        ("SPL (%)", _pct(summary.get("spl"))),
        ("soft SPL (%)", _pct(summary.get("soft_spl"))),
        ("DTG (m)", _num(summary.get("dtg_m"))),
        ("steps / episode", _num(summary.get("mean_steps"), "{:.1f}")),
        ("steps to first sighting (median / mean; never %)", f"{_num(summary.get('first_sighting_median'), '{:.0f}')} / "
         f"{_num(summary.get('first_sighting_mean'), '{:.1f}')}; {_pct(summary.get('never_sighted'))}"),
        ("path length (m)", _num(summary.get("mean_path_length_m"))),
        ("s / episode", _num(summary.get("s_per_episode"))),
        ("method ms / step", _num(summary.get("ms_per_step"), "{:.1f}")),
        ("gate skip rate (%)", _pct(summary.get("gate_skip_rate"))),
    ]
    if (summary.get("compile_s") or 0.0) >= COMPILE_SHOWN_S:
        rows.append(("compiling kernels (s, first run; not in the figures above)", _num(summary["compile_s"], "{:.1f}")))
    for name, st in (summary.get("stages") or {}).items():
        rows.append((f"  {name} ms (median / p95)", f"{_num(st.get('median_ms'), '{:.1f}')} / {_num(st.get('p95_ms'), '{:.1f}')}"))
    for cause, count in (summary.get("failure_causes") or {}).items():
        rows.append((f"  failed: {cause}", str(count)))
    for metric, value in rows:
        table.add_row(metric, value)
    return table
