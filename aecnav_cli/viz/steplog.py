"""The step log of a recorded episode: what a frame shows, stored compactly, readable after a crash.

A log is a folder (documented in docs/recordings.md)::

    <episode>/header.json        written once, before the first step (format version, grid, thresholds)
    <episode>/steps.jsonl        one JSON line per step: the vector data (poses, frontiers, clusters, ...)
    <episode>/arrays/<step>.npz  the step's arrays: RGB as JPEG bytes, map crops bit-packed, masks, patch grid

Per step, the arrays file is written first (temp file + ``os.replace``), then the JSON line is
appended in one ``write`` and flushed. A reader takes a step only when its line parses and its arrays
file exists, so a run killed mid-step leaves a log that reads up to the last complete step.

In memory a *record* is a dict: the JSON fields plus the decoded arrays (see :data:`ARRAY_KEYS`) and
``trajectory_xy`` (every pose up to this step, which the reader rebuilds from the earlier lines).
Encoding is lossless for the decoded form (RGB is JPEG-decoded and patch scores rounded to float16
before a live frame is drawn), so a replayed frame is pixel-identical to the live one.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any, Iterator

import cv2
import numpy as np

from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import atomic_write_bytes

FORMAT = "aecnav-steplog"
VERSION = 1
HEADER_NAME = "header.json"
STEPS_NAME = "steps.jsonl"
ARRAYS_DIR = "arrays"
JPEG_QUALITY = 80

ARRAY_KEYS = ("rgb", "patch_scores", "masks", "map_obstacles", "map_explored", "map_valued", "map_value", "depth_mm")
"""Decoded array fields of a record:

- ``rgb``: (h, w, 3) uint8 at the left panel's size (stored as JPEG);
- ``patch_scores``: (ph, pw) float32 (float16 precision) or None;
- ``masks``: (D, h, w) bool, one per detection of the step, at the RGB's size (bit-packed);
- ``map_obstacles``, ``map_explored``, ``map_valued``: (mh, mw) bool crops of the maps over
  ``record["map"]["crop"]`` (bit-packed); ``map_valued`` = confidence > 0;
- ``map_value``: (mh, mw) uint8, the value map quantised over ``record["map"]["value_range"]``;
- ``depth_mm``: (dh, dw) uint16 millimetres, 0 = invalid: every ``header["depth_stride"]``-th pixel
  of the depth image (for the 3-D view's point cloud); None in logs written before it existed.
"""


class StepLogError(AecnavError, ValueError):
    """A step log that is missing, empty or not a step log (a one-line user error)."""


def _pack(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mask = np.asarray(mask, bool)
    return np.packbits(mask.reshape(-1)), np.asarray(mask.shape, np.int64)


def _unpack(bits: np.ndarray, shape: np.ndarray) -> np.ndarray:
    shape = tuple(int(s) for s in shape)
    n = int(np.prod(shape)) if shape else 0
    return np.unpackbits(bits, count=n).astype(bool).reshape(shape)


def jpeg_roundtrip(rgb: np.ndarray) -> tuple[np.ndarray, bytes]:
    """rgb: (h, w, 3) uint8 -> (the decoded JPEG (h, w, 3) uint8, the JPEG bytes)."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:
        raise RuntimeError("cv2 could not encode the RGB frame as JPEG")
    data = buf.tobytes()
    return decode_jpeg(data), data


def decode_jpeg(data: bytes) -> np.ndarray:
    """JPEG bytes -> (h, w, 3) uint8 RGB."""
    bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise StepLogError("a step's RGB is not a readable JPEG")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def encode_arrays(record: dict[str, Any], jpeg: bytes) -> bytes:
    """The npz bytes of a record's arrays (see :data:`ARRAY_KEYS`); ``jpeg`` holds the encoded RGB."""
    out: dict[str, np.ndarray] = {"rgb_jpeg": np.frombuffer(jpeg, np.uint8)}
    ps = record.get("patch_scores")
    if ps is not None:
        out["patch_scores"] = np.asarray(ps, np.float16)
    masks = record.get("masks")
    if masks is not None and len(masks):
        out["masks_bits"], out["masks_shape"] = _pack(masks)
    for key in ("map_obstacles", "map_explored", "map_valued"):
        if record.get(key) is not None:
            out[key + "_bits"], out[key + "_shape"] = _pack(record[key])
    if record.get("map_value") is not None:
        out["map_value"] = np.asarray(record["map_value"], np.uint8)
    if record.get("depth_mm") is not None:
        out["depth_mm"] = np.asarray(record["depth_mm"], np.uint16)
    buf = io.BytesIO()
    np.savez_compressed(buf, **out)
    return buf.getvalue()


def decode_arrays(path: Path) -> dict[str, Any]:
    """The decoded arrays of one step's npz file."""
    with np.load(path, allow_pickle=False) as z:
        out: dict[str, Any] = {"rgb": decode_jpeg(z["rgb_jpeg"].tobytes())}
        out["patch_scores"] = z["patch_scores"].astype(np.float32) if "patch_scores" in z else None
        out["masks"] = _unpack(z["masks_bits"], z["masks_shape"]) if "masks_bits" in z else None
        for key in ("map_obstacles", "map_explored", "map_valued"):
            out[key] = _unpack(z[key + "_bits"], z[key + "_shape"]) if key + "_bits" in z else None
        out["map_value"] = z["map_value"] if "map_value" in z else None
        out["depth_mm"] = z["depth_mm"] if "depth_mm" in z else None
    return out


def arrays_path(log_dir: Path, step: int) -> Path:
    """The arrays file of ``step``."""
    return Path(log_dir) / ARRAYS_DIR / f"{int(step):06d}.npz"


def _finite(v: Any) -> Any:
    """JSON-safe plain data: numpy scalars to Python, NaN/inf to None (strict JSON has neither)."""
    if isinstance(v, dict):
        return {str(k): _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        if v and type(v[0]) is list and v[0] and type(v[0][0]) is int:
            return v  # an int matrix from ndarray.tolist() (cells, paths): homogeneous, nothing to clean
        return [_finite(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else None
    return v


def json_part(record: dict[str, Any]) -> dict[str, Any]:
    """The record without its arrays and without the rebuilt trajectory: what goes into steps.jsonl."""
    return _finite({k: v for k, v in record.items() if k not in ARRAY_KEYS and k != "trajectory_xy"})


# -------------------------------------------------------------------------------------------------
# Writing
# -------------------------------------------------------------------------------------------------


class StepLogWriter:
    """Appends records to a log folder, one atomic record at a time."""

    def __init__(self, log_dir: Path, header: dict[str, Any]):
        self.log_dir = Path(log_dir)
        arrays = self.log_dir / ARRAYS_DIR
        arrays.mkdir(parents=True, exist_ok=True)
        # A re-recorded episode starts a fresh log: stale steps would otherwise follow the new header.
        (self.log_dir / STEPS_NAME).unlink(missing_ok=True)
        for old in arrays.glob("*.npz"):
            old.unlink()
        header = {"format": FORMAT, "version": VERSION, **header}
        atomic_write_bytes(self.log_dir / HEADER_NAME, json.dumps(header, indent=1).encode("utf-8"), fsync=False)
        self._steps = open(self.log_dir / STEPS_NAME, "w", encoding="utf-8")

    def append(self, record: dict[str, Any], jpeg: bytes) -> None:
        """Write the arrays file, then the JSON line (so a line never points at a missing file)."""
        atomic_write_bytes(arrays_path(self.log_dir, record["step"]), encode_arrays(record, jpeg), fsync=False)
        line = json.dumps(json_part(record), separators=(",", ":"), allow_nan=False) + "\n"
        self._steps.write(line)
        self._steps.flush()

    def close(self) -> None:
        """Close the steps file (idempotent)."""
        if not self._steps.closed:
            self._steps.close()


# -------------------------------------------------------------------------------------------------
# Reading
# -------------------------------------------------------------------------------------------------


def resolve_log_dir(log_path: Path) -> Path:
    """Accept the log folder, its header.json or its steps.jsonl; raise StepLogError otherwise."""
    p = Path(log_path)
    if p.is_file() and p.name in (HEADER_NAME, STEPS_NAME):
        p = p.parent
    if not (p / HEADER_NAME).is_file():
        raise StepLogError(f"{log_path}: not a step log (expected a folder with {HEADER_NAME} and {STEPS_NAME})")
    return p


def read_header(log_dir: Path) -> dict[str, Any]:
    """The log's header; StepLogError when it is not an aecnav step log of a known version."""
    log_dir = resolve_log_dir(log_dir)
    try:
        header = json.loads((log_dir / HEADER_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise StepLogError(f"{log_dir / HEADER_NAME}: unreadable header ({exc})") from None
    if header.get("format") != FORMAT or int(header.get("version", -1)) > VERSION:
        raise StepLogError(f"{log_dir}: not an {FORMAT} v{VERSION} log (format={header.get('format')!r}, version={header.get('version')!r})")
    return header


def read_lines(log_dir: Path) -> list[dict[str, Any]]:
    """The complete JSON lines of a log, in order; a torn last line or a step without arrays ends it."""
    log_dir = resolve_log_dir(log_dir)
    out: list[dict[str, Any]] = []
    path = log_dir / STEPS_NAME
    if not path.exists():
        return out
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.endswith("\n"):
                break  # torn write of a killed run
            try:
                rec = json.loads(line)
            except ValueError:
                break
            if not arrays_path(log_dir, rec["step"]).is_file():
                break
            out.append(rec)
    return out


def with_trajectory(lines: list[dict[str, Any]]) -> Iterator[tuple[dict[str, Any], np.ndarray]]:
    """(line, trajectory_xy (t + 1, 2) float64 up to and including that line's pose) for each line."""
    xy = np.asarray([ln["pose"]["xy"] for ln in lines], np.float64).reshape(-1, 2)
    for i, ln in enumerate(lines):
        yield ln, xy[: i + 1]


def load_record(log_dir: Path, line: dict[str, Any], trajectory_xy: np.ndarray) -> dict[str, Any]:
    """A full record (JSON fields, decoded arrays, trajectory) from one line of the log."""
    rec = dict(line)
    rec.update(decode_arrays(arrays_path(log_dir, line["step"])))
    rec["trajectory_xy"] = trajectory_xy
    return rec


def iter_records(log_path: Path) -> Iterator[dict[str, Any]]:
    """Every complete record of a log, in step order."""
    log_dir = resolve_log_dir(log_path)
    for line, traj in with_trajectory(read_lines(log_dir)):
        yield load_record(log_dir, line, traj)
