"""The failure report as a section of ``report.html``: verdicts by cause, the near-goal check, and
for a recorded episode its last frame and the frame of its first sighting (docs/failures.md)."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

from aecnav_cli.bench.failures import analyse

MAX_EPISODES_WITH_FRAMES = 30
"""Frames are embedded for at most this many failed episodes (the page stays a few MB)."""
FRAME_WIDTH_PX = 640  # frames are shrunk to this width and embedded as JPEG


def _e(x: Any) -> str:
    return html.escape("" if x is None else str(x))


def _frame_jpeg(log: Path, step: int) -> bytes | None:
    """One recorded step's frame as a small JPEG, or None when it cannot be rendered (no cv2, step not logged)."""
    try:
        import cv2

        from aecnav_cli.viz.replay import render_step

        frame = render_step(log, int(step))
    except Exception:  # a frame is a picture beside the verdict: without it the verdict still stands
        return None
    h, w = frame.shape[:2]
    if w > FRAME_WIDTH_PX:
        frame = cv2.resize(frame, (FRAME_WIDTH_PX, int(round(h * FRAME_WIDTH_PX / w))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(frame, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 80])
    return buf.tobytes() if ok else None


def episode_frames(result_dir: Path, rec: dict[str, Any], entry: dict[str, Any]) -> list[tuple[str, bytes]]:
    """``[(caption, jpeg)]``: the first sighting's frame and the last frame of a recorded episode."""
    from aecnav_cli.viz.paths import episode_recordings

    log = episode_recordings(result_dir, str(rec.get("episode_id"))).get("log")
    if log is None:
        return []
    d = rec.get("diagnostics") or {}
    first = (d.get("goal_in_view") or {}).get("first_step")
    first = first if first is not None else rec.get("first_sighting_step", rec.get("first_seen_step"))
    last = (d.get("final") or {}).get("step")
    last = last if last is not None else (int(rec["steps"]) - 1 if rec.get("steps") else None)
    out = []
    for caption, step in (("first sighting", first), ("last frame", last)):
        if step is None:
            continue
        jpeg = _frame_jpeg(log.parent, int(step))
        if jpeg is not None:
            out.append((f"{caption}, step {step}", jpeg))
    return out


def failure_section(result_dir: Path, episodes: list[dict[str, Any]]) -> str:
    """The HTML of the failure report of a run folder (``episodes``: its records, as the report read them)."""
    report = analyse(result_dir)
    by_id = {e.get("episode_id"): e for e in episodes}
    parts = ["<h2>Why each failure failed</h2>",
             f"<p>{report['n_failed']} of {report['n_episodes']} episodes failed; success is a STOP within "
             f"{report['success_distance_m']:.2f} m of a goal view point. Verdicts are explained in docs/failures.md "
             "(<code>aecnav failures DIR</code> prints the same).</p>"]
    if report["missing_diagnostics"]:
        parts.append(f'<p class="note">{report["missing_diagnostics"]} failed episodes carry no diagnostics (run '
                     "before the failure report): their verdicts use the result fields only.</p>")
    if report["kinds"]:
        parts.append("<table><thead><tr><th>verdict</th><th>episodes</th></tr></thead><tbody>"
                     + "".join(f"<tr><td>{_e(k)}</td><td>{n}</td></tr>" for k, n in report["kinds"].items())
                     + "</tbody></table>")
    near = report["near_goal"]
    parts.append(f"<h3>Failed within {report['near_goal_m']} m of a goal view point: {len(near)}</h3>")
    if near:
        parts.append("<table><thead><tr><th>episode</th><th>DTG (m)</th><th>verdict</th><th>failing it is right?</th>"
                     "<th>why</th></tr></thead><tbody>" + "".join(
                         f"<tr><td>{_e(n['episode_id'])}</td><td>{_e(_fmt(n['distance_to_goal']))}</td><td>{_e(n['kind'])}</td>"
                         f"<td>{_e({True: 'yes', False: 'no', None: '?'}[n['right']])}</td><td>{_e(n['why'])}</td></tr>"
                         for n in near) + "</tbody></table>")
    framed = 0
    for cause, items in report["by_cause"].items():
        parts.append(f"<h3>{_e(cause)} ({len(items)})</h3>")
        for f in items:
            parts.append(f"<p><strong>{_e(f['episode_id'])}</strong> [{_e(f['scene_id'])}, {_e(f['goal'])}]: "
                         f"{_e(f['verdict'])}</p>")
            if f["evidence"]:
                parts.append("<ul class=\"note\">" + "".join(f"<li>{_e(x)}</li>" for x in f["evidence"]) + "</ul>")
            if framed < MAX_EPISODES_WITH_FRAMES and f["episode_id"] in by_id:
                frames = episode_frames(Path(result_dir), by_id[f["episode_id"]], f)
                framed += bool(frames)
                for caption, jpeg in frames:
                    parts.append(f'<figure style="display:inline-block;margin:0 .6em 0 0"><img alt="{_e(caption)}" '
                                 f'src="data:image/jpeg;base64,{base64.b64encode(jpeg).decode("ascii")}">'
                                 f"<figcaption class=\"note\">{_e(caption)}</figcaption></figure>")
    return "".join(parts)


def _fmt(x: Any) -> str:
    return "-" if x is None else f"{float(x):.2f}"
