"""Confuser categories per goal (paper Sec. III-B): the visually similar classes the detector is
prompted with alongside the goal, so each detection carries a confuser score ``s_conf``.

The table lives in ``configs/confusers.json`` (format: ``docs/confusers.md``)::

    {"format": 1,
     "targets": {"chair": {"confusers": ["bench", "stool", "sofa"], "source": "hand"}}}

``source`` is ``"hand"`` or ``"llm:<model>"``. Lookups normalise names (case, spaces, hyphens and
underscores, simple plurals), so ``"TV Monitors"`` finds ``"tv_monitor"``. A goal missing from the
table gets no confusers and a warning: the belief then runs on goal evidence (and misses) only.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

FORMAT_VERSION = 1
MAX_CONFUSERS = 3
"""The paper prompts with up to three confuser categories per goal."""

_FILE_NAME = "confusers.json"


def normalise_name(name: str) -> str:
    """Lower case, runs of spaces/hyphens/underscores -> one underscore: ``"TV-Monitor" -> "tv_monitor"``."""
    return re.sub(r"[\s_\-]+", "_", name.strip().lower()).strip("_")


def _singular(word: str) -> str:
    """A crude English singular of the last word of a normalised name (enough for category names)."""
    head, _, last = word.rpartition("_")
    if last.endswith("ies") and len(last) > 4:
        last = last[:-3] + "y"
    elif re.search(r"(ches|shes|xes|sses|zes)$", last):
        last = last[:-2]
    elif last.endswith("s") and not last.endswith(("ss", "us", "is")) and len(last) > 3:
        last = last[:-1]
    return f"{head}_{last}" if head else last


@dataclass(frozen=True)
class ConfuserEntry:
    """The confusers of one target and where they came from (``"hand"`` or ``"llm:<model>"``)."""

    confusers: tuple[str, ...]
    source: str = "hand"


def _clean_confusers(target: str, confusers: Iterable[str]) -> tuple[str, ...]:
    """Normalise, drop the target itself and duplicates, keep the first MAX_CONFUSERS."""
    key = _singular(normalise_name(target))
    out: list[str] = []
    for c in confusers:
        if not isinstance(c, str) or not c.strip():
            raise ValueError(f"confusers of {target!r}: every confuser must be a non-empty string, got {c!r}")
        n = normalise_name(c)
        if _singular(n) != key and n not in out:
            out.append(n)
    return tuple(out[:MAX_CONFUSERS])


class ConfuserTable:
    """Target category -> up to three confuser categories."""

    def __init__(self, entries: Mapping[str, ConfuserEntry] | None = None, path: Path | None = None):
        self.path = path
        """The file this table was read from, if any."""
        self._entries: dict[str, ConfuserEntry] = {}
        self._by_singular: dict[str, str] = {}
        for target, entry in (entries or {}).items():
            self._put(target, entry)

    def _put(self, target: str, entry: ConfuserEntry) -> None:
        key = normalise_name(target)
        if not key:
            raise ValueError("confuser table: empty target name")
        self._entries[key] = ConfuserEntry(_clean_confusers(key, entry.confusers), entry.source)
        self._by_singular.setdefault(_singular(key), key)

    def _key(self, target: str) -> str | None:
        key = normalise_name(target)
        if key in self._entries:
            return key
        return self._by_singular.get(_singular(key))

    def __contains__(self, target: str) -> bool:
        return self._key(target) is not None

    def __len__(self) -> int:
        return len(self._entries)

    def targets(self) -> list[str]:
        """The (normalised) target names, sorted."""
        return sorted(self._entries)

    def entry(self, target: str) -> ConfuserEntry | None:
        """The entry of ``target`` (normalised lookup), or None."""
        key = self._key(target)
        return None if key is None else self._entries[key]

    def lookup(self, target: str) -> list[str]:
        """Up to three confusers of ``target``; an empty list and a warning when it is not in the table."""
        key = self._key(target)
        if key is None:
            where = f" ({self.path})" if self.path else ""
            warnings.warn(
                f"no confusers for goal {target!r} in the confuser table{where}; running with goal evidence "
                "only (add it to configs/confusers.json, see docs/confusers.md)",
                stacklevel=2,
            )
            return []
        return list(self._entries[key].confusers)

    def merge(
        self,
        other: "ConfuserTable | Mapping[str, Iterable[str]]",
        source: str | None = None,
        overwrite: bool = False,
    ) -> list[str]:
        """Add entries from ``other`` (a table, or target -> confuser names with ``source``).

        Existing targets are kept unless ``overwrite``. Returns the normalised targets that changed.
        """
        if isinstance(other, ConfuserTable):
            items = [(t, other._entries[t]) for t in other.targets()]
        else:
            if source is None:
                raise ValueError("ConfuserTable.merge: pass source='hand' or 'llm:<model>' with a plain mapping")
            items = []
            for t, cs in other.items():
                if isinstance(cs, str):
                    raise ValueError(f"confusers of {t!r} must be a list of names, got the string {cs!r}")
                items.append((t, ConfuserEntry(tuple(cs), source)))
        changed = []
        for target, entry in items:
            key = self._key(target)
            if key is not None and not overwrite:
                continue
            key = key or normalise_name(target)  # a plural of a known target replaces it under its spelling
            self._put(key, entry)
            changed.append(key)
        return changed

    def to_json(self) -> dict:
        """The file format of docs/confusers.md."""
        return {
            "format": FORMAT_VERSION,
            "targets": {
                t: {"confusers": list(e.confusers), "source": e.source} for t, e in sorted(self._entries.items())
            },
        }

    def save(self, path: Path | str | None = None) -> Path:
        """Write the table as JSON, atomically (temp file in the same folder, then os.replace)."""
        path = Path(path) if path is not None else self.path
        if path is None:
            raise ValueError("ConfuserTable.save: no path given and the table was not read from a file")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(self.to_json(), f, indent=1)
                f.write("\n")
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def from_json(cls, data: object, path: Path | None = None) -> "ConfuserTable":
        """Parse the file format; a clear ValueError naming the file and the bad entry otherwise."""
        where = str(path) if path else "confuser table"
        if not isinstance(data, dict) or data.get("format") != FORMAT_VERSION or not isinstance(data.get("targets"), dict):
            raise ValueError(
                f"{where}: expected {{\"format\": {FORMAT_VERSION}, \"targets\": {{...}}}} (see docs/confusers.md)"
            )
        entries = {}
        for target, raw in data["targets"].items():
            if not isinstance(raw, dict) or not isinstance(raw.get("confusers"), list):
                raise ValueError(f"{where}: target {target!r} needs {{\"confusers\": [...], \"source\": ...}}")
            source = raw.get("source", "hand")
            if not isinstance(source, str):
                raise ValueError(f"{where}: target {target!r}: source must be a string like 'hand' or 'llm:<model>'")
            try:
                entries[target] = ConfuserEntry(_clean_confusers(target, raw["confusers"]), source)
            except ValueError as e:
                raise ValueError(f"{where}: {e}") from None
        return cls(entries, path=path)


def default_confuser_paths() -> list[Path]:
    """Where ``load_confusers()`` looks, in order: $AECNAV_CONFUSERS, the source checkout's
    ``configs/confusers.json``, and a copy shipped inside the package (``aecnav_cli/configs/``)."""
    here = Path(__file__).resolve()
    paths = []
    if os.environ.get("AECNAV_CONFUSERS"):
        paths.append(Path(os.environ["AECNAV_CONFUSERS"]))
    paths += [here.parents[2] / "configs" / _FILE_NAME, here.parents[1] / "configs" / _FILE_NAME]
    return paths


def load_confusers(path: Path | str | None = None) -> ConfuserTable:
    """Read the confuser table from ``path``, or from the first of ``default_confuser_paths()`` that exists.

    An explicit path that does not exist is an error; when no default file exists the table is empty
    (with a warning), so every goal runs with goal evidence only.
    """
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"confuser table {path} does not exist (see docs/confusers.md for the format)")
        candidates = [path]
    else:
        candidates = [p for p in default_confuser_paths() if p.is_file()]
        if not candidates:
            warnings.warn(
                "no configs/confusers.json found (looked in: "
                + ", ".join(map(str, default_confuser_paths()))
                + "); every goal runs without confusers",
                stacklevel=2,
            )
            return ConfuserTable()
    p = candidates[0]
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{p}: not valid JSON ({e}); see docs/confusers.md") from None
    return ConfuserTable.from_json(data, path=p)
