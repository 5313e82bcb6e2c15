"""The ``--record-frames`` file of one episode, streamed: each frame goes to disk as it arrives.

A 640x480 frame is 2.1 MB (RGB + float32 depth), so holding an episode's frames in memory cost about
1 GB for 500 steps. :class:`FrameFileWriter` appends each frame's arrays to raw temp files beside
the target and, at :meth:`FrameFileWriter.save`, streams them into the ``.npz`` (zip entries written
chunk by chunk), so memory stays flat with episode length. The file is what
``np.savez_compressed`` wrote before (readers ``np.load`` it unchanged):

``depth`` (N, H, W) float32 metres, 0 = invalid; ``pose`` (N, 4, 4) float64 pose_world_from_cam;
``rgb`` (N, H, W, 3) uint8; ``scene_score`` (N,) float32 (NaN where the encoder did not run);
``fx``, ``fy``, ``cx``, ``cy`` (pixels), ``width``, ``height``, ``depth_min_m``, ``depth_max_m``
scalars; ``episode_id``, ``object_category`` strings. Frame i is the observation the agent decided
on at step i.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import weakref
import zipfile
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from aecnav_cli.kinds import EpisodeSpec, Observation
from aecnav_cli.files.userfiles import make_user_file

_STREAMED = (("depth", np.float32, 2), ("pose", np.float64, 2), ("rgb", np.uint8, 3))
"""(name, dtype, ndim of one frame) of the per-frame arrays."""
_EMPTY_SHAPES = {"depth": (0, 0, 0), "pose": (0, 4, 4), "rgb": (0, 0, 0, 3)}


class FrameFileWriter:
    """Streams one episode's frames into ``path`` (an ``.npz``, format in the module docstring).

    Temp files live in a hidden folder beside ``path`` (not in /tmp, often a RAM disk) and are
    removed by :meth:`save` or :meth:`abort`. Nothing exists at ``path`` until :meth:`save` moved
    the finished file there.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.n = 0
        self.camera = None
        self._shapes: dict[str, tuple[int, ...]] = {}
        self._files: dict[str, BinaryIO] = {}
        self._scores: list[float] = []  # 4 bytes a frame: not worth a file
        self._dir: Path | None = None

    def add(self, obs: Observation, scene_score: float) -> None:
        """Append one frame (the observation the agent decided on) and its scene score."""
        arrays = {"depth": obs.depth_m, "pose": obs.pose_world_from_cam, "rgb": obs.rgb}
        if self._dir is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._dir = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.", dir=self.path.parent))
            # An episode that raises never reaches save(): its temp files go when the writer does.
            self._cleanup = weakref.finalize(self, shutil.rmtree, str(self._dir), True)
            for name, _, _ in _STREAMED:
                self._files[name] = open(self._dir / f"{name}.raw", "wb")
        for name, dtype, _ in _STREAMED:
            a = np.ascontiguousarray(arrays[name], dtype=dtype)
            shape = self._shapes.setdefault(name, a.shape)
            if a.shape != shape:
                raise ValueError(f"frame {self.n}: {name} is {a.shape}, earlier frames were {shape}")
            self._files[name].write(a.tobytes())
        self.camera = obs.camera
        self._scores.append(float(scene_score))
        self.n += 1

    def save(self, path: Path | None, spec: EpisodeSpec) -> Path:
        """Write the ``.npz`` (through a temp file and ``os.replace``) and remove the temp files."""
        target = Path(path) if path is not None else self.path
        target.parent.mkdir(parents=True, exist_ok=True)
        for f in self._files.values():
            f.close()
        cam = self.camera
        small: dict[str, Any] = {
            "scene_score": np.asarray(self._scores, dtype=np.float32),
            "fx": cam.fx if cam else 0.0, "fy": cam.fy if cam else 0.0,
            "cx": cam.cx if cam else 0.0, "cy": cam.cy if cam else 0.0,
            "width": cam.width if cam else 0, "height": cam.height if cam else 0,
            "depth_min_m": cam.depth_min_m if cam else 0.0, "depth_max_m": cam.depth_max_m if cam else 0.0,
            "episode_id": spec.episode_id, "object_category": spec.object_category,
        }
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        os.close(fd)
        try:
            with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
                for name, dtype, _ in _STREAMED:
                    shape = (self.n, *self._shapes[name]) if self.n else _EMPTY_SHAPES[name]
                    with zf.open(f"{name}.npy", "w", force_zip64=True) as out:
                        _write_header(out, np.dtype(dtype), shape)
                        if self.n:
                            with open(self._dir / f"{name}.raw", "rb") as src:
                                shutil.copyfileobj(src, out, 1 << 22)
                for name, value in small.items():
                    with zf.open(f"{name}.npy", "w") as out:
                        np.lib.format.write_array(out, np.asanyarray(value), allow_pickle=False)
            make_user_file(tmp)  # mkstemp makes 0600; a results file gets the usual mode
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        finally:
            self.abort()
        return target

    def abort(self) -> None:
        """Remove the temp files (idempotent); ``path`` is not touched."""
        for f in self._files.values():
            f.close()
        self._files = {}
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
            self._dir = None


def _write_header(out: BinaryIO, dtype: np.dtype, shape: tuple[int, ...]) -> None:
    """The .npy header of a C-ordered array of ``dtype`` and ``shape`` (its data follows)."""
    header = {"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False, "shape": tuple(int(s) for s in shape)}
    np.lib.format.write_array_header_1_0(out, header)
