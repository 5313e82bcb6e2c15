"""``--view rerun`` and ``--rrd``: a run or a replay streamed to rerun, the robotics viewer.

Each episode is one rerun *recording* (application ``aecnav``), so the viewer lists the episodes
of a run side by side and each has its own ``step`` timeline. What a step shows is in
:mod:`aecnav_cli.viz.rerun_log`.

- ``--view rerun`` connects every episode (worker processes included) over gRPC to the viewer on
  127.0.0.1 (port ``AECNAV_RERUN_PORT``, default 9876); when none listens there it starts one
  (``rerun``, installed with rerun-sdk) once, in the command's process. On a machine without a
  display, run ``rerun --port 9876 --save FILE.rrd`` (or a viewer elsewhere, tunnelled) first.
- ``--rrd PATH`` saves the recordings: a ``PATH`` ending in ``.rrd`` holds one episode (like
  ``--record-frames``' ``.npz``); any other ``PATH`` is a folder with ``<episode>.rrd`` per episode.
  A file is written under a temp name and renamed when its episode ends, so a ``.rrd`` that exists
  is complete. Open one later with ``rerun FILE.rrd``. The stream is written without rerun's
  footer (its chunk index would grow in memory with the episode); when the episode ends, rerun's
  own ``rerun rrd optimize`` rewrites the finished file with its footer, in a separate process, so
  ``rerun rrd verify`` and random-access readers accept it (:func:`add_footer`).

rerun-sdk is imported only here, only when one of the two is asked for; without it they fail with a
one-line error naming the install command. In the loop, the runner calls a :class:`RerunSink`
exactly where it calls the recorder (``add_step`` after every agent step, ``close`` at the end).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import make_user_file

APP_ID = "aecnav"
INSTALL = "pip install 'aecnav[viz]' (or: pip install rerun-sdk)"
DEFAULT_PORT = 9876
FLUSH_EVERY_STEPS = 10
"""rerun's sinks write from a background thread that a busy machine starves, so logged data piles up
in memory; waiting for it every 10 steps keeps a long episode's memory flat."""
FLUSH_TIMEOUT_S = 5.0


class RerunError(AecnavError):
    """rerun-sdk missing, the viewer not starting, or an --rrd path that cannot be used."""


def import_rerun() -> Any:
    """The ``rerun`` module, or a one-line RerunError with the install command."""
    # rerun warns on stderr for every file written without a footer (see RerunTarget.open), once an
    # episode; its log filter is read from RUST_LOG when rerun is first imported. A user's own wins.
    os.environ.setdefault("RUST_LOG", "warn,re_log_encoding::rrd::file_sink=error")
    try:
        import rerun
    except ImportError:
        raise RerunError(f"--view rerun and --rrd need rerun-sdk, which is not installed: {INSTALL}") from None
    return rerun


@dataclass(frozen=True)
class RerunTarget:
    """Where episodes go: the live viewer at ``url`` and/or ``.rrd`` files (picklable, for worker processes).

    rrd: a ``.rrd`` file (one episode) or a folder (``<episode>.rrd`` each); None = no files.
    url: the viewer's gRPC address; None = no live view.
    """

    rrd: Path | None = None
    url: str | None = None

    @property
    def one_file(self) -> bool:
        return self.rrd is not None and Path(self.rrd).suffix == ".rrd"

    def rrd_path(self, episode_id: str) -> Path | None:
        """The final ``.rrd`` of ``episode_id``, or None without ``--rrd``."""
        if self.rrd is None:
            return None
        from aecnav_cli.viz.paths import safe_name

        return Path(self.rrd) if self.one_file else Path(self.rrd) / f"{safe_name(episode_id)}.rrd"

    def open(self, episode_id: str) -> "RerunStream":
        """A new recording for ``episode_id``, connected to the viewer and/or saving to its file."""
        rr = import_rerun()
        from aecnav_cli.viz.rerun_log import blueprint
        from aecnav_cli.viz.paths import safe_name

        stream = rr.RecordingStream(APP_ID, recording_id=f"{safe_name(episode_id)}-{uuid.uuid4().hex[:8]}")
        sinks, final, tmp = [], self.rrd_path(episode_id), None
        if final is not None:
            final.parent.mkdir(parents=True, exist_ok=True)
            tmp = final.with_name(f".{final.name}.{uuid.uuid4().hex[:6]}.tmp")
            # No footer: the footer's chunk index grows in memory with every step (about 0.15 MB a step
            # here), the stream itself stays flat. The viewer reads such files; `rerun rrd optimize`
            # adds the index where random access matters.
            sinks.append(rr.FileSink(str(tmp), write_footer=False))
        if self.url is not None:
            sinks.append(rr.GrpcSink(self.url))
        rr.set_sinks(*sinks, default_blueprint=blueprint(rr.blueprint), recording=stream)
        return RerunStream(rr, stream, final, tmp)


class RerunStream:
    """One episode's recording stream; ``close`` flushes it and moves its ``.rrd`` into place."""

    def __init__(self, rr: Any, stream: Any, final: Path | None, tmp: Path | None):
        self.rr, self.stream, self.final, self._tmp = rr, stream, final, tmp
        self._header_logged = False
        self._steps = 0

    def log(self, record: dict[str, Any], header: dict[str, Any]) -> None:
        """Log one step record (see :func:`aecnav_cli.viz.rerun_log.log_record`)."""
        from aecnav_cli.viz.rerun_log import log_header, log_record

        if not self._header_logged:
            log_header(self.rr, self.stream, header)
            self._header_logged = True
        log_record(self.rr, self.stream, record, header)
        self._steps += 1
        if self._steps % FLUSH_EVERY_STEPS == 0:
            try:
                self.stream.flush(timeout_sec=FLUSH_TIMEOUT_S)
            except Exception:  # a slow viewer: carry on, the next flush waits again
                pass

    def close(self) -> Path | None:
        """Flush and close the sinks; returns the ``.rrd`` written (None without one, or with no step)."""
        stream, self.stream = self.stream, None
        if stream is None:
            return self.final if self._tmp is None else None
        try:
            stream.flush(timeout_sec=2 * FLUSH_TIMEOUT_S)  # bounded: a viewer that stopped reading must not hang the run
        except Exception:
            pass
        stream.disconnect()  # closes the file and the gRPC connection
        if self._tmp is None:
            return None
        if not self._header_logged:  # an episode with no step: leave no empty file behind
            self._tmp.unlink(missing_ok=True)
            return None
        add_footer(self._tmp)
        make_user_file(self._tmp)
        os.replace(self._tmp, self.final)
        self._tmp = None
        return self.final


FOOTER_TIMEOUT_S = 120.0
"""``rerun rrd optimize`` takes about 1 s for a 100-step 640x480 episode (13 MB); past this it is stopped."""


def rerun_cli() -> list[str] | None:
    """The command that runs rerun's CLI (the binary rerun-sdk ships), or None when it is absent."""
    try:
        import rerun_cli as pkg  # the binary's package, installed with rerun-sdk
    except ImportError:
        pkg = None
    if pkg is not None:
        exe = Path(pkg.__file__).parent / "rerun"
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe)]
    found = shutil.which("rerun")
    return [found] if found else None


def add_footer(path: Path) -> bool:
    """Rewrite the finished ``.rrd`` at ``path`` with rerun's footer (``rerun rrd optimize``), in place.

    True when it did. Without rerun's CLI, or when it fails, the file stays as streamed (the viewer
    reads it) and one line on stderr says how to add the footer later.
    """
    cmd = rerun_cli()
    out = path.with_name(path.name + ".opt")
    why = "rerun's command-line tool was not found"
    if cmd is not None:
        try:
            done = subprocess.run([*cmd, "rrd", "optimize", str(path), "-o", str(out)], capture_output=True,
                                  text=True, timeout=FOOTER_TIMEOUT_S, stdin=subprocess.DEVNULL)
            if done.returncode == 0 and out.is_file() and out.stat().st_size > 0:
                os.replace(out, path)
                return True
            why = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
        except (OSError, subprocess.SubprocessError) as exc:
            why = f"{type(exc).__name__}: {exc}"
        finally:
            out.unlink(missing_ok=True)
    print(f"warning: {path.name} is saved without rerun's footer ({why}); the viewer reads it as it is, "
          f"`rerun rrd optimize FILE -o OUT` adds the footer", file=sys.stderr)
    return False


class RerunSink:
    """The runner's per-step hook for the rerun view: ``add_step`` / ``close`` like the recorder's.

    inner: the episode's :class:`~aecnav_cli.viz.recorder.EpisodeRecorder` when the run also
    records (its record of the step is reused); else a recorder that writes nothing is made here.
    """

    def __init__(self, target: RerunTarget, episode_id: str, inner: Any = None):
        from aecnav_cli.viz.recorder import EpisodeRecorder

        self.inner = inner
        self._rec = inner if inner is not None else EpisodeRecorder(None, episode_id, video=False, log=False)
        self._stream = target.open(episode_id)
        self.rrd: Path | None = None

    def add_step(self, step: int, obs: Any, agent: Any, action: Any, stage_ms: dict[str, float] | None,
                 goal_positions_xy: Any = None) -> None:
        """Record the step (through the recorder) and log its record to rerun."""
        self._rec.add_step(step, obs, agent, action, stage_ms, goal_positions_xy)
        self._stream.log(self._rec.last_record, self._rec.header)

    def close(self) -> dict[str, Path]:
        """Close the recorder (when this sink made it, or the run's) and the stream; returns the paths."""
        try:
            paths = dict(self._rec.close() or {})
        finally:
            self.rrd = self._stream.close()
        if self.rrd is not None:
            paths["rrd"] = self.rrd
        return paths


@dataclass(frozen=True)
class RerunSinkFactory:
    """``factory(spec, recorder_or_None) -> RerunSink``: what the runner's ``step_sink`` hook calls."""

    target: RerunTarget

    def __call__(self, spec: Any, inner: Any = None) -> RerunSink:
        return RerunSink(self.target, spec.episode_id, inner)


def make_target(view: str | None, rrd: Path | None, *, n_episodes: int | None = None) -> RerunTarget | None:
    """Check the ``--view``/``--rrd`` options, start the viewer when asked, and return the target (None: neither).

    n_episodes: how many episodes will be streamed (a ``.rrd`` file holds one).
    """
    if view is None and rrd is None:
        return None
    if view is not None and view != "rerun":
        raise RerunError(f"--view {view}: unknown viewer; the one supported is --view rerun")
    rr = import_rerun()
    if rrd is not None:
        rrd = Path(rrd)
        if rrd.suffix == ".rrd":
            if n_episodes is not None and n_episodes != 1:
                has = "" if n_episodes is None else f", this run has {n_episodes}"
                raise RerunError(f"--rrd {rrd}: a .rrd file holds one episode{has}; "
                                 "pass --episodes 1, or a folder (one <episode>.rrd each)")
            if rrd.is_dir():
                raise RerunError(f"--rrd {rrd}: is a folder; name a file ending in .rrd or a folder without the suffix")
        elif rrd.exists() and not rrd.is_dir():
            raise RerunError(f"--rrd {rrd}: exists and is not a folder; name a .rrd file or a folder")
    url = None
    if view == "rerun":
        port = viewer_port()
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        if not _listening(port):  # a viewer already there (one the user started, or `rerun --save`) is reused
            if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                raise RerunError(f"--view rerun: no display here to open the viewer in (DISPLAY is not set); start `rerun "
                                 f"--port {port}` where there is one (or `rerun --port {port} --save FILE.rrd`), or save with --rrd FILE")
            try:  # once, here: worker processes only connect; spawn() wants an enabled recording to act
                rr.spawn(port=port, connect=False, recording=rr.RecordingStream(APP_ID))
            except Exception as exc:  # no `rerun` executable on PATH, ...
                raise RerunError(f"could not start the rerun viewer ({type(exc).__name__}: {exc}); "
                                 "save with --rrd FILE instead and open it with `rerun FILE`") from None
    return RerunTarget(rrd=rrd, url=url)


def viewer_port() -> int:
    """The viewer's port on 127.0.0.1: ``AECNAV_RERUN_PORT``, else rerun's default 9876."""
    text = os.environ.get("AECNAV_RERUN_PORT", str(DEFAULT_PORT))
    try:
        port = int(text)
    except ValueError:
        port = -1
    if not 0 < port < 65536:
        raise RerunError(f"AECNAV_RERUN_PORT={text!r}: not a port number (1-65535)")
    return port


def _listening(port: int) -> bool:
    """True when something accepts TCP connections on 127.0.0.1:``port`` (one short try)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def replay_to_rerun(log_path: Path, target: RerunTarget) -> Path | None:
    """Stream a recorded episode's step log to ``target``; returns the ``.rrd`` written, if any."""
    from aecnav_cli.viz import steplog as S

    try:
        log_dir = S.resolve_log_dir(Path(log_path))
        header = S.read_header(log_dir)
    except S.StepLogError as exc:
        raise AecnavError(str(exc)) from None
    if not S.read_lines(log_dir):
        raise AecnavError(f"{log_dir}: the log has no complete step")
    stream = target.open(str(header.get("episode_id", log_dir.name)))
    try:
        for rec in S.iter_records(log_dir):
            stream.log(rec, header)
    finally:
        out = stream.close()
    return out


def recordings_note(out_dir: Path, rrd: Path | None = None) -> str:
    """``", recordings: ..."`` naming a run's recordings (step logs and videos, rerun files), or ``""``."""
    from aecnav_cli.viz.paths import RECORDINGS_DIR

    parts = []
    rec = Path(out_dir) / RECORDINGS_DIR
    if rec.is_dir() and any(rec.iterdir()):
        parts.append(f"{rec}/ (videos and step logs; replay with: aecnav replay {rec}/<episode>)")
    if rrd is not None:
        rrd = Path(rrd)
        if rrd.suffix == ".rrd" and rrd.is_file():
            parts.append(f"{rrd} (open with: rerun {rrd})")
        elif rrd.is_dir() and any(rrd.glob("*.rrd")):
            parts.append(f"{rrd}/<episode>.rrd (open with: rerun FILE)")
    return (", recordings: " + ", ".join(parts)) if parts else ""
