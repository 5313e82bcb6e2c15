"""A results folder, and running a benchmark into one so that nothing is lost.

Layout of ``DIR``:

- ``config.yaml``: the resolved RunConfig (``RunConfig.to_data()``), written atomically.
- ``versions.json``: the plugin distribution and version behind each backend, and aecnav's own,
  and the confuser table in use (``confusers``: path and content hash, see :func:`confuser_record`).
- ``episodes.jsonl``: append-only, one complete JSON line per finished episode (an EpisodeResult,
  see :mod:`aecnav_cli.episode.runner`). Each line is appended with a single ``os.write`` on an
  ``O_APPEND`` descriptor and fsync'ed, so a kill -9 loses at most the episodes in flight and
  leaves at worst a torn last line, which readers ignore and ``--resume`` cuts off. An episode
  may appear more than once (``--retry-errors`` appends its new result): the later line wins.
- ``summary.json``: :func:`summarize` of the jsonl, rewritten atomically after every run; always
  recomputable from the jsonl alone.
- ``recordings/<episode_id>/`` and ``recordings/<episode_id>.mp4``: step log and video per episode
  with ``run.record`` (docs/recordings.md). ``--record-frames`` frames go where that option says.
- ``.aecnav.lock``: present while a run writes the folder (:mod:`aecnav_cli.bench.lock`).

Resuming runs the episodes of the config's episode set whose id is not yet in the jsonl; an episode
recorded as an error counts as done unless the resume asks to retry errors (``--retry-errors``).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from aecnav_cli.bench.lock import LOCK_FILE
from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import (  # noqa: F401 -- the results' writers and readers
    atomic_write_bytes, atomic_write_text, check_not_link, open_nofollow, read_bytes_nofollow, read_text_nofollow,
)

CONFIG_FILE, VERSIONS_FILE, EPISODES_FILE, SUMMARY_FILE = "config.yaml", "versions.json", "episodes.jsonl", "summary.json"
EXECUTION_ONLY = ("workers", "executor", "ray_address", "out", "record", "episode_timeout_s", "startup_timeout_s")
"""``run.*`` fields that change how a run executes but not its results; a resume may change them."""
RESULT_FILES = (LOCK_FILE, CONFIG_FILE, VERSIONS_FILE, EPISODES_FILE, SUMMARY_FILE, "report.html",
                "ablation.json", "table.md", "table.csv", "heatmap.png")
"""Every file name a run, a resume, an ablation or a report reads or writes directly in a results folder."""
RECORDINGS = "recordings"


def check_results_folder(result_dir: Path) -> None:
    """Refuse, in one line and before anything is written, a results folder holding a symbolic link
    (or a folder, a pipe...) where one of its files belongs: :data:`RESULT_FILES`, ``recordings/``
    and what lies in it, two levels deep. The readers and writers also open without following links
    (``O_NOFOLLOW``), so a link planted after this check is refused too, never followed."""
    result_dir = Path(result_dir)
    for name in RESULT_FILES:
        check_not_link(result_dir / name)
    rec = result_dir / RECORDINGS
    check_not_link(rec, folder=True)
    if not rec.is_dir():
        return
    for entry in os.scandir(rec):
        check_not_link(Path(entry.path), folder=entry.is_dir(follow_symlinks=False))
        if entry.is_dir(follow_symlinks=False):
            for sub in os.scandir(entry.path):
                check_not_link(Path(sub.path), folder=sub.is_dir(follow_symlinks=False))

# --------------------------------------------------------------------------------------------
# Atomic files
# --------------------------------------------------------------------------------------------


def _json_default(value: Any) -> Any:
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def to_json(obj: Any, indent: int | None = None) -> str:
    """JSON with numpy values converted; NaN and infinities become null."""
    return json.dumps(_finite(obj), default=_json_default, indent=indent, allow_nan=False)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    return obj


# --------------------------------------------------------------------------------------------
# episodes.jsonl
# --------------------------------------------------------------------------------------------


def append_jsonl(path: Path, record: dict) -> None:
    """Append ``record`` as one line: a single write of the whole line with O_APPEND, then fsync."""
    import errno

    line = (to_json(record) + "\n").encode("utf-8")
    fd = open_nofollow(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
    try:
        size = os.fstat(fd).st_size
        try:
            written = os.write(fd, line)
            if written != len(line):  # a full disk
                raise OSError(errno.ENOSPC, f"short write ({written} of {len(line)} bytes)", str(path))
            os.fsync(fd)
        except OSError:
            try:  # no torn line left behind: the file ends where the last whole line ended
                os.ftruncate(fd, size)
            except OSError:
                pass  # the next resume cuts the torn line off (repair_jsonl)
            raise
    finally:
        os.close(fd)


def scan_jsonl(path: Path) -> tuple[list[dict], int, int]:
    """``(records, good_bytes, n_bad)``: the complete, valid lines; the byte length of the leading
    run of good lines; and how many lines were torn or invalid (and ignored)."""
    path = Path(path)
    if not os.path.lexists(path):
        return [], 0, 0
    data = read_bytes_nofollow(path)
    records: list[dict] = []
    good_bytes, n_bad, pos, clean = 0, 0, 0, True
    while pos < len(data):
        end = data.find(b"\n", pos)
        complete = end != -1
        chunk = data[pos:end] if complete else data[pos:]
        pos = end + 1 if complete else len(data)
        record = None
        if complete and chunk.strip():
            try:
                record = json.loads(chunk)
            except (json.JSONDecodeError, UnicodeDecodeError):
                record = None
        if isinstance(record, dict) and "episode_id" in record:
            records.append(record)
            if clean:
                good_bytes = pos
        elif chunk.strip():
            n_bad, clean = n_bad + 1, False
        elif clean:
            good_bytes = pos
    return records, good_bytes, n_bad


def read_episodes(path: Path) -> list[dict]:
    """The finished episodes of a jsonl, one per episode id: the last line of each id (a retried
    episode's new result), in the order each id first appears; torn or invalid lines ignored."""
    records, _, _ = scan_jsonl(path)
    latest: dict[Any, dict] = {}
    for r in records:
        latest[r["episode_id"]] = r  # a dict keeps the first insertion's position
    return list(latest.values())


def repair_jsonl(path: Path) -> int:
    """Make the file hold exactly its valid lines; returns how many lines were dropped.

    The usual case is the torn last line of a killed run: the file is truncated after the last
    complete line. Invalid lines elsewhere (a hand-edited file) make it rewrite atomically.
    """
    path = Path(path)
    if not os.path.lexists(path):
        return 0
    records, good_bytes, n_bad = scan_jsonl(path)
    data = read_bytes_nofollow(path)
    if len(data) == good_bytes:
        return 0
    if _only_tail_bad(data, good_bytes):
        fd = open_nofollow(path, os.O_WRONLY)
        try:
            os.ftruncate(fd, good_bytes)
        finally:
            os.close(fd)
    else:
        atomic_write_text(path, "".join(to_json(r) + "\n" for r in records))
    return max(n_bad, 1)


def _only_tail_bad(data: bytes, good_bytes: int) -> bool:
    """True when everything after ``good_bytes`` is one last (torn) line."""
    rest = data[good_bytes:]
    return rest.count(b"\n") <= 1 and not rest.rstrip(b"\n").count(b"\n")


# --------------------------------------------------------------------------------------------
# Configs of a results folder
# --------------------------------------------------------------------------------------------


def _comparable(data: dict) -> dict:
    data = yaml.safe_load(yaml.safe_dump(data))  # normalise tuples, key order
    run = dict(data.get("run") or {})
    for key in EXECUTION_ONLY:
        run.pop(key, None)
    data["run"] = run
    return data


def _first_difference(a: Any, b: Any, path: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            sub = f"{path}.{key}" if path else str(key)
            if key not in a or key not in b:
                return sub
            diff = _first_difference(a[key], b[key], sub)
            if diff:
                return diff
        return None
    return None if a == b else (path or "<root>")


def _get(data: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(data, dict) or part not in data:
            return "<absent>"
        data = data[part]
    return data


def extends(stored: dict, requested: dict) -> bool:
    """True when ``requested`` asks for more of the same episode set than ``stored`` (a longer run).

    The episodes of a run are the first ``run.episodes`` of the world's fixed list, so the first N of
    a longer run are exactly the N episodes already done: resuming may extend a run.
    """
    old = (stored.get("run") or {}).get("episodes")
    new = (requested.get("run") or {}).get("episodes")
    return old is not None and (new is None or int(new) > int(old))


def check_same_config(stored: dict, requested: dict, result_dir: Path,
                      fix: str = "resume without --config to continue that run, or give a new --out") -> None:
    """One-line error unless two configs agree on everything that affects results (a resume may
    raise ``run.episodes``: see :func:`extends`); ``fix`` is the advice the error ends with."""
    a, b = _comparable(stored), _comparable(requested)
    if extends(stored, requested):
        a["run"]["episodes"] = b["run"].get("episodes")
    diff = _first_difference(a, b)
    if diff:
        raise AecnavError(
            f"{result_dir} was run with {diff}={_get(a, diff)!r} but the requested config has {_get(b, diff)!r}; {fix}"
        )


def read_config_data(result_dir: Path) -> dict:
    path = Path(result_dir) / CONFIG_FILE
    check_not_link(path)
    if not path.is_file():
        raise AecnavError(f"{result_dir}: no {CONFIG_FILE}, so there is no run to resume here")
    from aecnav_cli.files.safeyaml import read_yaml_file

    data = read_yaml_file(path, nofollow=True) or {}
    if not isinstance(data, dict):
        raise AecnavError(f"{path}: not a config mapping")
    return data


# --------------------------------------------------------------------------------------------
# The confuser table a run uses
# --------------------------------------------------------------------------------------------


def confuser_record() -> dict[str, Any]:
    """Which confuser table a run started here would use: ``{"path", "sha256", "from"}``.

    ``sha256`` hashes the table's content (its canonical JSON: reformatting the file does not change
    it, editing an entry does); ``from`` is ``"AECNAV_CONFUSERS"`` when that variable chose the file,
    else ``"default"``. No table: ``path`` and ``sha256`` are None. A table that does not parse is
    recorded with its ``error`` (the run itself then reports it).
    """
    import hashlib

    from aecnav_cli.nav.confusers import ConfuserTable, default_confuser_paths

    found = [p for p in default_confuser_paths() if p.is_file()]
    if not found:
        return {"path": None, "sha256": None, "from": "default"}
    path = found[0]
    env = os.environ.get("AECNAV_CONFUSERS")
    source = "AECNAV_CONFUSERS" if env and Path(env) == path else "default"
    try:
        table = ConfuserTable.from_json(json.loads(path.read_text(encoding="utf-8")), path=path)
    except (OSError, ValueError) as exc:
        return {"path": str(path), "sha256": None, "from": source, "error": f"{type(exc).__name__}: {exc}"[:300]}
    canonical = json.dumps(table.to_json(), sort_keys=True, separators=(",", ":")).encode("utf-8")
    return {"path": str(path), "sha256": hashlib.sha256(canonical).hexdigest(), "from": source}


def read_versions(result_dir: Path) -> dict[str, Any]:
    """``versions.json`` of a results folder ({} when it is missing or unreadable)."""
    try:
        data = json.loads(read_text_nofollow(Path(result_dir) / VERSIONS_FILE))
    except (OSError, ValueError):  # (a link there raises LinkRefused: never read)
        return {}
    return data if isinstance(data, dict) else {}


def check_same_confusers(result_dir: Path, current: dict[str, Any] | None = None) -> None:
    """One-line error unless a resume would use the confuser table the folder's run used.

    Folders written before the table was recorded (no ``confusers`` in versions.json) pass.
    """
    stored = read_versions(result_dir).get("confusers")
    if not isinstance(stored, dict) or "sha256" not in stored:
        return
    current = confuser_record() if current is None else current
    if stored.get("sha256") == current.get("sha256"):
        return

    def show(rec: dict[str, Any]) -> str:
        if rec.get("path") is None:
            return "no confuser table"
        digest = rec.get("sha256")
        via = " (from AECNAV_CONFUSERS)" if rec.get("from") == "AECNAV_CONFUSERS" else ""
        return f"{rec['path']}{via}, sha256 {digest[:12] if digest else 'unreadable'}"

    raise AecnavError(
        f"{result_dir} was run with the confuser table {show(stored)} but this run would use {show(current)}; "
        "restore that table (or point AECNAV_CONFUSERS at it) to continue the run, or give a new --out"
    )
