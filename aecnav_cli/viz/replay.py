"""Re-rendering a recorded episode from its step log, without rerunning it (``aecnav replay LOG``)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from aecnav_cli.errors import AecnavError
from aecnav_cli.viz import steplog as S
from aecnav_cli.viz.frame import render_frame
from aecnav_cli.viz.video import Mp4Writer, have_ffmpeg, write_gif


def iter_frames(log_path: Path) -> Iterator[np.ndarray]:
    """Every frame (H, W, 3) uint8 RGB of a log, in step order (complete steps only)."""
    header = S.read_header(log_path)
    for rec in S.iter_records(log_path):
        yield render_frame(rec, header)


def render_step(log_path: Path, step: int) -> np.ndarray:
    """The frame of one step; a clear error naming the recorded range when ``step`` is not in the log."""
    log_dir = S.resolve_log_dir(log_path)
    header = S.read_header(log_dir)
    lines = S.read_lines(log_dir)
    if not lines:
        raise AecnavError(f"{log_dir}: the log has no complete step")
    for line, traj in S.with_trajectory(lines):
        if int(line["step"]) == int(step):
            return render_frame(S.load_record(log_dir, line, traj), header)
    raise AecnavError(f"{log_dir}: no step {step}; the log holds steps {lines[0]['step']}..{lines[-1]['step']}")


def write_png(frame: np.ndarray, path: Path) -> Path:
    """Save an RGB frame as PNG (atomically)."""
    ok, buf = cv2.imencode(".png", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise AecnavError(f"{path}: cv2 could not encode the frame as PNG")
    S.atomic_write_bytes(Path(path), buf.tobytes())
    return Path(path)


def replay(log_path: Path, *, out: Path | None = None, frame: int | None = None) -> Path:
    """Re-render a recorded episode: the whole video, or with ``frame`` one step as PNG.

    log_path: the log folder (or its header.json / steps.jsonl). out: the file to write; defaults to
    ``<log>/frame_<step>.png`` for a frame and ``<log>/replay.mp4`` (``.gif`` without imageio-ffmpeg)
    for the video; an ``out`` ending in ``.gif`` writes a GIF. Returns the path written.
    """
    try:
        log_dir = S.resolve_log_dir(Path(log_path))
        header = S.read_header(log_dir)
    except S.StepLogError as exc:
        raise AecnavError(str(exc)) from None
    if frame is not None:
        target = Path(out) if out is not None else log_dir / f"frame_{int(frame):06d}.png"
        if target.suffix.lower() != ".png":
            raise AecnavError(f"{target}: a single frame is written as .png")
        return write_png(render_step(log_dir, int(frame)), target)
    target = Path(out) if out is not None else log_dir / ("replay.mp4" if have_ffmpeg() else "replay.gif")
    suffix = target.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise AecnavError(f"{target}: the video must end in .mp4 or .gif")
    if not S.read_lines(log_dir):
        raise AecnavError(f"{log_dir}: the log has no complete step")
    fps = int(header.get("fps", 4))
    if suffix == ".gif":
        return write_gif(iter_frames(log_dir), target, fps)
    writer = Mp4Writer(target, fps)
    try:
        for f in iter_frames(log_dir):
            writer.append(f)
    except BaseException:
        writer.abort()
        raise
    return writer.close()
