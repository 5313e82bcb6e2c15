"""Episode videos: MP4 through imageio-ffmpeg, streamed frame by frame; GIF (Pillow) when it is missing.

Both write to a temp file beside the target and ``os.replace`` it into place, so a video either is
complete or is not there.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path
from typing import Iterable

import cv2
import numpy as np

from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import make_user_file

GIF_SCALE = 0.5
"""GIF frames are downscaled by this factor: GIFs are 8-bit palette images, large ones are huge."""


def have_ffmpeg() -> bool:
    """True when imageio and imageio-ffmpeg are importable (MP4 output)."""
    return importlib.util.find_spec("imageio") is not None and importlib.util.find_spec("imageio_ffmpeg") is not None


def video_suffix() -> str:
    """'.mp4' when MP4 can be written here, else '.gif'."""
    return ".mp4" if have_ffmpeg() else ".gif"


def _temp_beside(path: Path) -> Path:
    fd, tmp = tempfile.mkstemp(prefix="." + path.stem + ".", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    make_user_file(tmp)
    return Path(tmp)


class Mp4Writer:
    """Streams (H, W, 3) uint8 RGB frames into an H.264 MP4; ``close`` moves it to ``path``."""

    def __init__(self, path: Path, fps: int):
        if not have_ffmpeg():
            raise AecnavError("MP4 output needs imageio and imageio-ffmpeg: pip install 'aecnav[viz]' (or write a .gif)")
        import imageio.v2 as iio

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = _temp_beside(self.path)
        # yuv420p plays everywhere; frames are multiples of 16 so the plugin never resizes them.
        self._writer = iio.get_writer(
            str(self._tmp), format="FFMPEG", fps=int(fps), codec="libx264", quality=7,
            pixelformat="yuv420p", macro_block_size=16, ffmpeg_log_level="error",
        )
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        """Add one (H, W, 3) uint8 RGB frame; every frame must have the first one's size."""
        self._writer.append_data(np.ascontiguousarray(frame))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file and move it into place; returns ``path``."""
        self._writer.close()
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the partial file."""
        try:
            self._writer.close()
        finally:
            self._tmp.unlink(missing_ok=True)


def write_gif(frames: Iterable[np.ndarray], path: Path, fps: int) -> Path:
    """Write RGB frames (downscaled by GIF_SCALE) as a looping GIF through Pillow; returns ``path``."""
    try:
        from PIL import Image
    except ImportError:
        raise AecnavError("GIF output needs Pillow: pip install 'aecnav[viz]'") from None
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def pil_frames():
        for f in frames:
            h, w = f.shape[:2]
            small = cv2.resize(f, (max(1, int(w * GIF_SCALE)), max(1, int(h * GIF_SCALE))), interpolation=cv2.INTER_AREA)
            yield Image.fromarray(small).quantize(colors=256, method=Image.Quantize.MEDIANCUT)

    it = pil_frames()
    first = next(it, None)
    if first is None:
        raise AecnavError(f"{path}: no frames to write")
    tmp = _temp_beside(path)
    try:
        first.save(tmp, format="GIF", save_all=True, append_images=it, duration=int(round(1000 / max(fps, 1))), loop=0)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
