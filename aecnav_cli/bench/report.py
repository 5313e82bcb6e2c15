"""``aecnav report DIR``: one self-contained ``report.html`` (no network: styles inline, images base64).

For a run folder: the summary table, SR and SPL per goal category, histograms of steps and path
length, the per-stage latency breakdown, failure causes, why each failure failed (the failure report,
:mod:`aecnav_cli.bench.failures_html`) and errored episodes. For an ablation folder
(one with ``ablation.json``): the comparison table, the heatmap, SR per variant, and the base run.
Plots need matplotlib (extra ``viz``); without it the report has the tables and says so.
"""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import Any, Sequence

from aecnav_cli.bench import plots
from aecnav_cli.bench import results as R
from aecnav_cli.bench.summary import summarize_records
from aecnav_cli.errors import AecnavError

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.8em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}.note{color:#666;font-size:.9em}.warning{color:#8a4b00;background:#fff4e0;border:1px solid #e0b060;padding:.4em .6em}
img{max-width:100%;margin:.4em .6em .4em 0}pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.8em}
table.sortable th{cursor:pointer;user-select:none}table.sortable th:after{content:" \\2195";color:#aaa}
tr.fail td:nth-child(4){color:#b22}tr.ok td:nth-child(4){color:#282}
"""

_SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
  t.querySelectorAll('th').forEach(function(th,i){th.addEventListener('click',function(){
    var b=t.tBodies[0],rows=Array.prototype.slice.call(b.rows),asc=th.dataset.asc!=='1';
    t.querySelectorAll('th').forEach(function(h){delete h.dataset.asc});th.dataset.asc=asc?'1':'0';
    function key(r){var c=r.cells[i],v=c.dataset.v!==undefined?c.dataset.v:c.textContent.trim(),n=parseFloat(v);
      return isNaN(n)||!/^-?[0-9.]/.test(v)?[1,v.toLowerCase()]:[0,n];}
    rows.sort(function(x,y){var a=key(x),c=key(y);if(a[0]!==c[0])return a[0]-c[0];
      var d=a[1]<c[1]?-1:a[1]>c[1]?1:0;return asc?d:-d;});
    rows.forEach(function(r){b.appendChild(r)});});});});
"""


def _e(x: Any) -> str:
    return html.escape("" if x is None else str(x))


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_e(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _img(png: bytes | None, alt: str) -> str:
    if png is None:
        return ""
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">'


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}"


def _num(x: float | None, fmt: str = "{:.2f}") -> str:
    return "-" if x is None else fmt.format(x)


def _page(title: str, body: str) -> str:
    note = "" if plots.have_matplotlib() else (
        '<p class="note">matplotlib is not installed, so this report has tables only '
        "(pip install 'aecnav[viz]' for the plots).</p>")
    return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{_e(title)}</title>"
            f"<style>{_CSS}</style></head><body><h1>{_e(title)}</h1>{note}{body}<script>{_SORT_JS}</script></body></html>\n")


def run_sections(result_dir: Path) -> str:
    """The HTML sections of one run folder."""
    result_dir = Path(result_dir)
    episodes = R.read_episodes(result_dir / R.EPISODES_FILE)
    if not episodes:
        return f"<p>{_e(result_dir)} has no finished episodes yet.</p>"
    s = summarize_records(episodes)
    ok = [e for e in episodes if not e.get("error")]
    parts = ["<h2>Summary</h2>", _table(["metric", "value"], [
        ("episodes", s["n_episodes"]), ("errors", s["n_errors"]),
        ("SR (%)", _pct(s["sr"])), ("SPL (%)", _pct(s["spl"])), ("soft SPL (%)", _pct(s["soft_spl"])),
        ("DTG (m)", _num(s["dtg_m"])), ("steps / episode", _num(s["mean_steps"], "{:.1f}")),
        ("path length (m)", _num(s["mean_path_length_m"])), ("s / episode", _num(s["s_per_episode"])),
        ("method ms / step", _num(s["ms_per_step"], "{:.1f}")), ("gate skip rate (%)", _pct(s["gate_skip_rate"])),
        *([("compiling kernels (s, first run; not in s / episode nor ms / step)", _num(s["compile_s"], "{:.1f}"))]
          if (s.get("compile_s") or 0.0) >= 0.05 else []),
    ])]
    cats = s["per_category"]
    parts += ["<h2>Per goal category</h2>",
              _table(["category", "episodes", "SR (%)", "SPL (%)"],
                     [(c, v["n"], _pct(v["sr"]), _pct(v["spl"])) for c, v in cats.items()]),
              _img(plots.bars_png(list(cats), {"SR": [100 * (v["sr"] or 0) for v in cats.values()],
                                               "SPL": [100 * (v["spl"] or 0) for v in cats.values()]},
                                  "SR and SPL per goal category", "%"), "SR and SPL per category")]
    parts += ["<h2>Steps and path length</h2>",
              _img(plots.hist_png([e.get("steps") for e in ok], "steps per episode", "steps", integer_x=True), "steps histogram"),
              _img(plots.hist_png([e.get("path_length") for e in ok], "path length per episode", "metres"), "path length histogram")]
    stages = s["stages"]
    parts += ["<h2>Per-stage latency</h2>",
              _table(["stage", "median ms", "p95 ms", "mean ms", "ms per step"],
                     [(k, _num(v["median_ms"]), _num(v["p95_ms"]), _num(v["mean_ms"]), _num(v["ms_per_step"]))
                      for k, v in stages.items()]),
              '<p class="note">median and p95: medians over episodes of each episode\'s median and 95th percentile; '
              "ms per step: the stage's total time over all steps.</p>",
              _img(plots.bars_png(list(stages), {"median": [v["median_ms"] for v in stages.values()],
                                                 "p95": [v["p95_ms"] for v in stages.values()]},
                                  "per-stage latency", "ms"), "stage latency")]
    causes = s["failure_causes"]
    parts += ["<h2>Failure causes</h2>",
              _table(["cause", "episodes"], list(causes.items())) if causes else "<p>No failed episodes.</p>",
              _img(plots.bars_png(list(causes), {"episodes": list(causes.values())}, "failure causes", "episodes",
                                  integer_y=True) if causes else None, "failure causes")]
    if causes and (result_dir / R.EPISODES_FILE).is_file():
        from aecnav_cli.bench.failures_html import failure_section

        parts.append(failure_section(result_dir, episodes))
    parts += ["<h2>Episodes</h2>", episode_table(result_dir, episodes),
              '<p class="note">Click a column to sort. video / step log: the episode\'s recording (run with '
              "--record); the step log replays with <code>aecnav replay</code>.</p>"]
    errors = [e for e in episodes if e.get("error")]
    if errors:
        parts += ["<h2>Errors</h2>", _table(["episode", "error"], [(e["episode_id"], e["error"]) for e in errors]),
                  f"<pre>{_e(errors[0].get('traceback'))}</pre>"]
    cfg_path = result_dir / R.CONFIG_FILE  # read without following a link: a planted one never leaks into the page
    if cfg_path.exists():
        parts += ["<h2>Configuration</h2>", f"<pre>{_e(R.read_text_nofollow(cfg_path))}</pre>"]
    if (result_dir / R.VERSIONS_FILE).exists():
        parts += [f"<pre>{_e(R.read_text_nofollow(result_dir / R.VERSIONS_FILE))}</pre>"]
    return "".join(parts)


EPISODE_COLUMNS = ("episode", "scene", "goal", "result", "SPL (%)", "steps", "path (m)", "DTG (m)", "failure cause",
                   "wall s", "recording")


def episode_table(result_dir: Path, episodes: list[dict[str, Any]]) -> str:
    """A sortable table with one row per episode, linking each to its recording files when they exist.

    Links are relative to ``result_dir`` (where report.html is written), so the folder can move.
    """
    from aecnav_cli.viz.paths import episode_recordings

    head = "".join(f"<th>{_e(h)}</th>" for h in EPISODE_COLUMNS)
    rows = []
    for e in episodes:
        links = []
        found = episode_recordings(result_dir, e["episode_id"])
        for key, text in (("video", "video"), ("log", "step log"), ("rrd", "rerun")):
            path = found.get(key)
            if path is not None:
                links.append(f'<a href="{_e(path.relative_to(result_dir).as_posix())}">{text}</a>')
        result = "error" if e.get("error") else ("success" if e.get("success") else "failure")
        spl = e.get("spl")
        cells = [
            _e(e["episode_id"]), _e(e.get("scene_id")), _e(e.get("object_category")), _e(result),
            _e(_pct(spl) if spl is not None else "-"), _e(e.get("steps") if e.get("steps") is not None else "-"),
            _e(_num(e.get("path_length"))), _e(_num(e.get("distance_to_goal"))),
            _e(e.get("error") or e.get("failure_cause") or "-"), _e(_num(e.get("wall_s"), "{:.1f}")),
            " ".join(links) or "-",
        ]
        cls = "ok" if result == "success" else "fail"
        rows.append(f'<tr class="{cls}">' + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return f'<table class="sortable episodes"><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}</tbody></table>'


def ablation_sections(out_dir: Path) -> str:
    """The HTML sections of an ablation folder."""
    from aecnav_cli.bench.ablate import _cells, ablation_rows, house_warning, table_columns
    from aecnav_cli.bench.stats import INTERVAL_NOTE

    out_dir = Path(out_dir)
    manifest = json.loads(R.read_text_nofollow(out_dir / "ablation.json"))
    for row in manifest.get("rows") or []:  # each variant's folders are real folders in this one, never links elsewhere
        for name in [row.get("folder"), *(row.get("folders") or [])]:
            folder = out_dir / str(name)
            if os.path.abspath(folder).startswith(os.path.abspath(out_dir) + os.sep):
                R.check_not_link(folder, folder=True)
                R.check_results_folder(folder)
            else:
                raise AecnavError(f"{out_dir / 'ablation.json'}: variant folder {str(name)[:80]!r} is not inside "
                                  f"{out_dir}; a report reads only the folder it is given")
    rows = ablation_rows(out_dir)
    warn = house_warning(rows)
    parts = ["<h2>Variants</h2>", f'<p class="warning"><strong>{_e(warn)}</strong></p>' if warn else "",
             _table(table_columns(rows), [_cells(r) for r in rows]),
             '<p class="note">SR, SPL, never sighted, gate skip, dSR and dSPL in %; first sighting in steps. Differences are '
             'paired over the same episodes; intervals: ' + INTERVAL_NOTE + '.</p>']
    heat = out_dir / "heatmap.png"
    if heat.exists():
        parts += ["<h2>Grid</h2>", _img(R.read_bytes_nofollow(heat), "heatmap")]
    elif manifest.get("grid") and len(manifest["grid"]["axes"]) == 2:
        grid_png = plots.heatmap_png(rows, manifest["grid"])
        parts += ["<h2>Grid</h2>", _img(grid_png, "heatmap")] if grid_png else []
    parts.append(_img(plots.bars_png([r["variant"] for r in rows], {"SR": [100 * (r["sr"] or 0) for r in rows]},
                                     "SR per variant", "%"), "SR per variant"))
    base = rows[0]
    seeds = manifest.get("seeds")
    of_seed = f" (run.seed {seeds[0]}; the other seeds' runs are beside it in runs/)" if seeds else ""
    parts += [f"<h2>Base run: {_e(base['variant'])}{_e(of_seed)}</h2>", run_sections(out_dir / base["folder"])]
    return "".join(parts)


def write_report(result_dir: Path) -> Path:
    """Write ``DIR/report.html`` for a run or ablation folder; returns its path.

    A symbolic link where a results file belongs is refused in one line before anything is read; a
    full, read-only or vanished folder is one line with its own exit code (:mod:`aecnav_cli.errors`).
    """
    from aecnav_cli.errors import results_io_error

    result_dir = Path(result_dir)
    R.check_results_folder(result_dir)
    try:
        return _write_report(result_dir)
    except OSError as exc:
        raise results_io_error(exc, result_dir, "writing the report", "run aecnav report again") from None


def _write_report(result_dir: Path) -> Path:
    if os.path.lexists(result_dir / "ablation.json"):
        body, title = ablation_sections(result_dir), f"AECNav ablation - {result_dir.name}"
    elif (result_dir / R.EPISODES_FILE).exists() or (result_dir / R.CONFIG_FILE).exists():
        body, title = run_sections(result_dir), f"AECNav run - {result_dir.name}"
    else:
        raise AecnavError(f"{result_dir}: not a results folder (no episodes.jsonl or ablation.json)")
    path = result_dir / "report.html"
    R.atomic_write_text(path, _page(title, body))
    return path
