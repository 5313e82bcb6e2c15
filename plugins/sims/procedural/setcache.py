"""A disk cache of generated episode sets, so a run does not rebuild every house before its first episode.

Generating a set builds every house and places every episode's goals: about 3 s for the default 10
houses and 25 s for the 50 HM3D-sized ones, in each process that lists or runs episodes (the parent
of a run and each of its workers). The first process to generate a set writes it here in the
format ``aecnav`` already reads and writes (``write_episodes``: Habitat ObjectNav json.gz plus one
JSON spec per house under ``scenes/``); later runs read it back, which gives the same houses and
episodes.

A set is filed under a digest of the settings that shape it and of the generator's own source
files, so changing either (or editing this package) files a new set instead of reading a stale one.
The folder appears whole or not at all: it is written under a temporary name and renamed into place.

Location: ``$AECNAV_CACHE_DIR/procedural-sets``, else ``$XDG_CACHE_HOME/aecnav/procedural-sets``, else
``~/.cache/aecnav/procedural-sets``. ``AECNAV_CACHE_DIR=off`` turns the cache off.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

SET_FILE = "episodes.json.gz"
STARTS_FILE = "starts.json"
"""Beside the set: each episode's start pose as generated, {episode_id: [x, y, z, yaw_rad]}. The
ObjectNav file stores the heading as a quaternion, whose round trip can move the yaw by one unit in
the last place; JSON floats round-trip exactly, so a cached set starts every episode where the
generated one does, to the bit."""
CACHE_ENV = "AECNAV_CACHE_DIR"
NOT_IN_KEY = frozenset({
    "width", "height", "hfov_deg", "depth_min", "depth_max", "render_threads", "adaptive_rays", "renderer", "frame_cache_mb",
    "action_duration_s", "sighting_min_fraction", "episodes_file",
})
"""Settings that shape only the frames and the scoring, not the houses or the episodes (so a 160x120 and a
640x480 run share a set). Every other field is in the key."""

_SOURCE_DIGEST: str | None = None


def cache_root() -> Path | None:
    """The folder cached sets live in, or None when ``AECNAV_CACHE_DIR=off``."""
    env = os.environ.get(CACHE_ENV)
    if env is not None and env.strip().lower() in ("off", "0", "none", "false"):
        return None
    if env:
        return Path(env).expanduser() / "procedural-sets"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "aecnav" / "procedural-sets"


def _source_digest() -> str:
    """sha256 of this package's and the dataset codec's Python sources (name and bytes, sorted)."""
    global _SOURCE_DIGEST
    if _SOURCE_DIGEST is None:
        from aecnav_cli import datasets

        h = hashlib.sha256()
        for folder in (Path(__file__).parent, Path(datasets.__file__).parent):
            for path in sorted(folder.glob("*.py")):
                h.update(f"{folder.name}/{path.name}\0".encode())
                h.update(path.read_bytes())
        _SOURCE_DIGEST = h.hexdigest()
    return _SOURCE_DIGEST


def set_key(settings: Any) -> str:
    """The folder name of the set ``settings`` generate: 24 hex digits."""
    shape = {k: v for k, v in settings.model_dump(mode="json").items() if k not in NOT_IN_KEY}
    text = json.dumps({"settings": shape, "source": _source_digest()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def cached_set_file(settings: Any) -> Path | None:
    """The cached set file for ``settings``, or None (cache off, a set from a file, or not cached yet)."""
    root = cache_root()
    if root is None or settings.episodes_file:
        return None
    path = root / set_key(settings) / SET_FILE
    return path if path.is_file() and (path.parent / STARTS_FILE).is_file() else None


def exact_starts(data: Any, set_file: Path) -> Any:
    """``data`` (the ObjectNavSet read from a cached ``set_file``) with each episode's start pose as
    generated (`STARTS_FILE`); raises ValueError when the file does not cover the set."""
    import dataclasses

    starts = json.loads((Path(set_file).parent / STARTS_FILE).read_text())
    episodes = []
    for e in data.episodes:
        x, y, z, yaw = starts[e.episode_id]
        if max(abs(x - e.start_position[0]), abs(y - e.start_position[1]), abs(z - e.start_position[2]), abs(yaw - e.start_yaw_rad)) > 1e-6:
            raise ValueError(f"{set_file}: episode {e.episode_id}'s start does not match {STARTS_FILE}")
        episodes.append(dataclasses.replace(e, start_position=(x, y, z), start_yaw_rad=yaw))
    return dataclasses.replace(data, episodes=episodes)


def store(world: Any) -> Path | None:
    """Write ``world``'s generated set to the cache (unless it is off or the set is there); returns
    its file, or None when nothing could be written (a read-only home, a full disk: the run goes on)."""
    root = cache_root()
    s = world.settings
    if root is None or s.episodes_file:
        return None
    final = root / set_key(s)
    if (final / SET_FILE).is_file():
        return final / SET_FILE
    tmp = None
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}-", dir=root))
        world.write_episodes(tmp / SET_FILE)
        starts = {e.episode_id: [*map(float, e.start_position), float(e.start_yaw_rad)] for e in world.episode_set().episodes}
        (tmp / STARTS_FILE).write_text(json.dumps(starts))
        try:
            os.rename(tmp, final)  # whole or not at all; another process may have put the same set first
        except OSError:
            if not (final / SET_FILE).is_file():
                raise
        return final / SET_FILE
    except (OSError, ValueError, TypeError):  # the cache is a convenience: a failure to file a set never stops a run
        return None
    finally:
        if tmp is not None and tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def discard(set_file: Path) -> None:
    """Remove a cached set that could not be read, so the next generation files a good one."""
    root = cache_root()
    folder = Path(set_file).parent
    if root is not None and folder.parent == root:  # only ever a folder of the cache itself
        shutil.rmtree(folder, ignore_errors=True)
