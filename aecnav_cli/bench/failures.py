"""``aecnav failures DIR``: why each failed episode of a run failed, grouped by cause (docs/failures.md).

Each failed episode gets a *kind* (a machine name for the verdict), a one-line *verdict* and a few
lines of evidence, read from its result line: the failure cause and metrics every result has, and
the ``diagnostics`` record (:mod:`aecnav_cli.episode.diagnostics`) results have had since the failure
report exists. A result without diagnostics gets the verdict its plain fields allow, and the report
says in one line how many such results it read.

Issue 31's check: every failed episode that ends within ``NEAR_GOAL_M`` of a view point of its goal
(``distance_to_goal``) carries ``near_goal_why``, whether failing it is right, and why.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from aecnav_cli.bench import results as R
from aecnav_cli.episode.diagnostics import MIXED_SHARE, NEAR_GOAL_M
from aecnav_cli.errors import AecnavError

ERROR_CAUSES = ("error", "timeout", "crashed")
CAUSE_ORDER = ("stopped_at_distractor", "stuck", "no_frontiers", "budget_exhausted", "saw_but_did_not_stop",
               "never_saw_target", *ERROR_CAUSES)
"""Causes in the order the report lists them (any other cause follows, by name)."""
BELIEF_FALL = 0.5
"""A belief that ended this much under its peak "fell" (log-odds; smaller moves are the filter's noise)."""
FLOOR_M = 0.05  # a cluster point lower than this lies on the floor
CLUSTER_POINT_M = 0.2
"""The cluster's nearest point lies on the frame's instance nearest to it when that one is this close (top-down m)."""
DEFAULT_SUCCESS_M = 0.1  # Habitat ObjectNav's success distance, when the folder's config does not say


def _m(x: Any) -> str:
    return "?" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{float(x):.2f} m"


def _b(x: Any) -> str:
    return "?" if x is None else f"{float(x):.2f}"


def describe_cluster(c: dict[str, Any] | None, goal: str) -> str:
    """``cluster 7 (counter 79%, goal 21%)``: a cluster and what it sits on."""
    if not c:
        return "no cluster"
    cat, share, gshare = c.get("category"), c.get("share"), c.get("goal_share")
    if cat is None:
        where = "truth unknown"
    elif c.get("on_goal") and share is not None and share >= 0.5 and (gshare or 0) >= 0.5:
        where = f"{cat}, the goal" if share >= 0.95 else f"{cat} {round(100 * share)}%, the goal"
    else:
        where = f"{cat} {round(100 * (share or 0))}%" + (f", goal {round(100 * gshare)}%" if gshare else "")
    return f"cluster {c.get('id')} ({where})"


def _belief_path(c: dict[str, Any]) -> str:
    peak, final = c.get("belief_max"), c.get("belief_final")
    if peak is None:
        return "no belief history"
    if final is not None and final < peak - BELIEF_FALL:
        return f"belief fell from {_b(peak)} (step {c.get('belief_max_step')}) to {_b(final)}"
    return f"belief {_b(final)} (peak {_b(peak)} at step {c.get('belief_max_step')})"


def _evidence(c: dict[str, Any]) -> str:
    ev = c.get("evidence") or {}
    if not ev:
        return ""
    return (f"{ev.get('n_obs', 0)} detections ({ev.get('n_goal', 0)} goal, {ev.get('n_confuser', 0)} confuser), "
            f"{ev.get('n_miss', 0)} misses")


def _goal_clusters_line(d: dict[str, Any]) -> str:
    gc = d.get("goal_clusters") or []
    seen = d.get("goal_in_view") or {}
    view = (f"goal in view in {seen.get('frames_total', 0)} frames"
            + (f", first at step {seen['first_step']}" if seen.get("first_step") is not None else ""))
    if not gc:
        return f"the goal had no cluster ({view})"
    best = gc[0]
    same = " (the committed one)" if (d.get("committed") or {}).get("id") == best.get("id") else ""
    return (f"the goal had {d.get('goal_clusters_total', len(gc))} cluster(s); best {describe_cluster(best, '')}{same}: "
            f"{_belief_path(best)}, {_evidence(best)} ({view})")


def _within(sr: dict[str, Any]) -> str:
    """The stop rule's distance test in words: ``0.5 m`` or ``0.5 m (0.9 m at the path's end)``."""
    reach = sr.get("reach_stop_m") or 0.0
    return f"{sr.get('stop_distance_m')} m" + (f" ({reach} m at the path's end)" if reach > 0 else "")


def stop_rule_line(d: dict[str, Any], final_run: bool = True) -> str | None:
    """Why the stop rule did not hold: ``stop rule: confident but farther than 0.5 m ... in 363 of 363 committed steps``."""
    sr = d.get("stop_rule")
    if not sr:
        return None
    part = (sr.get("final_run") if final_run else None) or sr.get("episode") or {}
    n = part.get("committed", 0)
    if not n:
        return "stop rule: no cluster committed in those steps"
    bits = []
    if part.get("confident_but_far"):
        bits.append(f"confident but farther than {_within(sr)} from the cluster in {part['confident_but_far']} "
                    f"(nearest {_m(part.get('min_cluster_m'))})")
    if part.get("near_not_confident"):
        bits.append(f"within {_within(sr)} but confident in fewer than {sr['stop_hits']} of the window's frames "
                    f"in {part['near_not_confident']}")
    if part.get("near_and_confident"):
        bits.append(f"both tests held in {part['near_and_confident']}")
    return f"stop rule, over {n} committed steps: " + ("; ".join(bits) if bits else "neither test held")


def _stop_clause(d: dict[str, Any]) -> str:
    """A short clause for a verdict: which test of the stop rule kept the agent from stopping near the goal."""
    sr = d.get("stop_rule") or {}
    part = sr.get("final_run") or {}
    n = part.get("committed", 0)
    if not n:
        return ""
    far, unsure = part.get("confident_but_far", 0), part.get("near_not_confident", 0)
    if far >= unsure and far:
        return (f"; confident in {far} of {n} committed steps but never within {_within(sr)} of the cluster "
                f"(nearest {_m(part.get('min_cluster_m'))})" if not part.get("near_and_confident") and not unsure else
                f"; farther than {_within(sr)} from the cluster in {far} of {n} committed steps")
    if unsure:
        return f"; within {_within(sr)} of the cluster but not confident enough in {unsure} of {n} committed steps"
    return ""


def explain(rec: dict[str, Any], success_m: float = DEFAULT_SUCCESS_M) -> dict[str, Any]:
    """The report's entry for one failed episode: kind, verdict, evidence lines and the near-goal check."""
    cause = rec.get("failure_cause") or ("error" if rec.get("error") else "unknown")
    goal = str(rec.get("object_category"))
    dtg = rec.get("distance_to_goal")
    d = rec.get("diagnostics")
    out: dict[str, Any] = {"episode_id": rec.get("episode_id"), "scene_id": rec.get("scene_id"), "goal": goal,
                           "cause": cause, "distance_to_goal": dtg, "steps": rec.get("steps"),
                           "has_diagnostics": isinstance(d, dict), "evidence": []}
    near = isinstance(dtg, (int, float)) and math.isfinite(dtg) and dtg <= NEAR_GOAL_M and cause not in ERROR_CAUSES
    out["near_goal"] = bool(near)
    if cause in ERROR_CAUSES:
        out.update(kind="error", verdict=f"{cause}: {str(rec.get('error') or '')[:200]}")
        return out
    if not isinstance(d, dict):
        _explain_plain(rec, out, cause, dtg, success_m)
        return out
    c = d.get("committed")
    fin = d.get("final") or {}
    ng = d.get("near_goal") or {}
    seen = d.get("goal_in_view") or {}
    ev = out["evidence"]
    if c:
        span = c.get("committed_steps") or [None, None]
        ev.append(f"committed: {describe_cluster(c, goal)}, label {c.get('label')}, steps {span[0]}-{span[1]}; "
                  f"{_belief_path(c)}; {_evidence(c)}")
    else:
        ev.append(f"committed: never ({d.get('clusters_total', 0)} clusters)")
    ev.append(_goal_clusters_line(d))
    dist = (d.get("distance_m") or {}).get("values") or []
    if dist:
        ev.append(f"distance to the goal: {_m(dist[0])} at start, {_m(min(x for x in dist if x is not None) if any(x is not None for x in dist) else None)} "
                  f"closest (every {(d.get('distance_m') or {}).get('stride')} steps), {_m(dtg)} at the end; "
                  f"within {NEAR_GOAL_M} m for {ng.get('steps', 0)} steps")
    if fin:
        nearest = ", ".join(f"{x.get('category')} {_m(x.get('distance_m'))}" for x in fin.get("nearest_in_view") or []) or "none"
        facing = {True: "inside the field of view", False: "outside the field of view", None: "?"}[fin.get("facing_goal")]
        ev.append(f"end (step {fin.get('step')}{', STOP' if fin.get('stopped') else ''}): facing {fin.get('yaw_deg')} deg, "
                  f"nearest view point {_m(fin.get('view_point_m'))}, goal centre {_m(fin.get('goal_centre_m'))} at "
                  f"{fin.get('goal_bearing_deg')} deg ({facing}), {fin.get('goal_px', 0)} goal pixels; nearest in view: {nearest}"
                  + (f"; the world's nearest instance: {rec.get('stopped_near_category')}" if fin.get("stopped") else ""))
    cdesc = describe_cluster(c, goal) if c else None
    if cause == "stopped_at_distractor":
        if not c:
            out.update(kind="stop_uncommitted", verdict=f"stopped {_m(dtg)} from the goal with no committed cluster")
        elif c.get("on_goal") is None:
            out.update(kind="stop_truth_unknown", verdict=f"stopped {_m(dtg)} from the goal at {cdesc}: "
                       "no detection of it carried ground truth")
        elif c.get("on_goal") and _by_other_part(fin):
            cp = fin["cluster_point"]
            out.update(kind="stop_at_goal_by_other_part", verdict=(
                f"stopped for the goal by a {cp.get('category')} in its cluster: {cdesc}; the cluster's nearest point, "
                f"{_m(cp.get('agent_m'))} away, lies on the {cp.get('category')}; the nearest {c.get('category')} pixel "
                f"{_seen(fin)}; {_m(dtg)} from a view point"))
        elif c.get("on_goal") and _by_stray_point(fin):
            cp = fin["cluster_point"]
            z = cp.get("z_m")
            height = "" if z is None else (" on the floor" if z < FLOOR_M else f" {z:.2f} m up")
            out.update(kind="stop_at_goal_by_stray_point", verdict=(
                f"stopped for the goal at a stray point of its cluster: {cdesc}; the cluster's nearest point, "
                f"{_m(cp.get('agent_m'))} away{height}, lies on no object in view; the nearest {c.get('category')} pixel "
                f"{_seen(fin)}; {_m(dtg)} from a view point"))
        elif c.get("on_goal"):
            kind = "stop_at_goal_off_view_point" if near else "stop_at_goal_far_from_view_point"
            out.update(kind=kind, verdict=f"stopped at the goal, {_m(dtg)} from a view point (success within "
                       f"{success_m:.2f} m): {cdesc}, {_belief_path(c)}")
        elif (c.get("goal_share") or 0.0) >= MIXED_SHARE:
            out.update(kind="stop_at_merged_cluster", verdict=(
                f"stopped at a cluster that merged the goal with a {c.get('category')}: {cdesc} {_belief_path(c)}; "
                f"{_m(dtg)} from a view point, goal centre {_m(fin.get('goal_centre_m'))} away, "
                f"{fin.get('goal_px', 0)} goal pixels in the last frame"))
        else:
            where = "a look-alike beside the goal" if near else "a look-alike"
            out.update(kind="stop_at_lookalike_beside_goal" if near else "stop_at_lookalike",
                       verdict=f"stopped at {where}: {cdesc} {_belief_path(c)}, {_m(dtg)} from the goal; "
                       + _goal_clusters_line(d).split(" (")[0])
    elif cause == "stuck":
        if ng.get("final_run_steps"):
            out.update(kind="stuck_at_goal", verdict=(
                f"stuck at the goal: {_m(ng.get('final_run_min_m'))} from a view point for {ng['final_run_steps']} steps, "
                f"goal in view in {ng.get('final_run_goal_in_view', 0)} of them, "
                + (f"committed {cdesc} {_belief_path(c)}" if c else "never committed") + _stop_clause(d)))
            line = stop_rule_line(d)
            if line:
                ev.insert(0, line)
        else:
            out.update(kind="stuck_away", verdict=(
                f"stuck {_m(dtg)} from the goal (last reason: {rec.get('last_reason')}), goal in view in "
                f"{seen.get('frames_total', 0)} frames, " + (f"committed {cdesc}" if c else "never committed")))
            line = stop_rule_line(d, final_run=False)
            if line and c:
                ev.insert(0, line)
    elif cause == "no_frontiers":
        kind = "explored_goal_seen" if seen.get("frames_total") else "explored_goal_unseen"
        out.update(kind=kind, verdict=f"explored out, {_m(dtg)} from the goal: " + _goal_clusters_line(d))
    elif cause == "never_saw_target":
        out.update(kind="never_saw_goal", verdict=f"never saw the goal; ended {_m(dtg)} from it")
    elif cause == "saw_but_did_not_stop":
        out.update(kind="seen_not_committed", verdict="saw the goal but committed to nothing: " + _goal_clusters_line(d))
    elif cause == "budget_exhausted":
        out.update(kind="budget_while_committed", verdict=f"ran out of steps {_m(dtg)} from the goal, committed {cdesc} "
                   f"{_belief_path(c) if c else ''}".rstrip())
        line = stop_rule_line(d, final_run=bool(ng.get("final_run_steps")))
        if line:
            ev.insert(0, line)
    else:
        out.update(kind=cause, verdict=f"{cause}, {_m(dtg)} from the goal")
    if near:
        out["near_goal_right"], out["near_goal_why"] = _near_goal_why(out["kind"], float(dtg), success_m, c, fin, ng,
                                                                     d.get("stop_rule"))
    return out


def _by_other_part(fin: dict[str, Any]) -> bool:
    """The committed cluster's nearest point (what the stop distance is measured to) lies on a non-goal instance."""
    cp = fin.get("cluster_point") or {}
    return cp.get("on_goal") is False and (cp.get("instance_m") if cp.get("instance_m") is not None else 1.0) <= CLUSTER_POINT_M


def _by_stray_point(fin: dict[str, Any]) -> bool:
    """The committed cluster's nearest point lies on nothing in the last frame and well short of the goal's
    nearest seen pixel (or no goal pixel was in view): the stop distance was met at a stray point."""
    cp = fin.get("cluster_point") or {}
    if cp.get("agent_m") is None or cp.get("on_goal") is True:
        return False
    seen = fin.get("goal_seen_m")
    return seen is None or cp["agent_m"] + CLUSTER_POINT_M < seen


def _seen(fin: dict[str, Any]) -> str:
    return f"{_m(fin.get('goal_seen_m'))} away" if fin.get("goal_seen_m") is not None else "not in the last frame"


def _near_goal_why(kind: str, dtg: float, success_m: float, c: dict | None, fin: dict, ng: dict,
                   sr: dict | None = None) -> tuple[bool | None, str]:
    """Whether failing an episode that ended within NEAR_GOAL_M of a goal view point is right, and why."""
    if kind.startswith("stop_at_lookalike"):
        return True, (f"right: the STOP was for {describe_cluster(c, '')}, a look-alike, not the goal; that the goal's "
                      f"view point is {dtg:.2f} m away is the look-alike standing beside the goal")
    if kind == "stop_at_goal_by_other_part":
        cp = fin.get("cluster_point") or {}
        return True, (f"right, and the method's: the agent committed to the goal, but the stop distance is measured to the "
                      f"cluster's nearest point, which lay on a {cp.get('category')} beside the goal; it stopped there, "
                      f"{dtg:.2f} m from the goal's view points (points of the {cp.get('category')} in the goal's cluster)")
    if kind == "stop_at_goal_by_stray_point":
        cp = fin.get("cluster_point") or {}
        return True, (f"right, and the method's: the agent committed to the goal, but the stop distance was met at a point "
                      f"of the goal's cluster {_m(cp.get('agent_m'))} away that lies on no object in view, while the goal's "
                      f"nearest pixel was {_seen(fin)}; it stopped short, {dtg:.2f} m from the goal's view points")
    if kind == "stop_at_merged_cluster":
        if not fin.get("goal_px"):
            return True, (f"right: the STOP was judged on {describe_cluster(c, '')}, one cluster over the goal and a "
                          f"{(c or {}).get('category')}, and made at its {(c or {}).get('category')} end: the last frame showed "
                          f"no goal pixel, the goal centre was {_m(fin.get('goal_centre_m'))} away")
        return None, (f"ambiguous: the STOP was judged on {describe_cluster(c, '')}, one cluster over the goal and a "
                      f"{(c or {}).get('category')}; the goal was in the last frame ({fin.get('goal_px')} pixels), "
                      f"{dtg:.2f} m from a view point")
    if kind == "stop_at_goal_off_view_point":
        return False, (f"a scoring matter, not the method's: the agent stopped for the goal itself, {dtg:.2f} m from its "
                       f"nearest view point, outside the {success_m:.2f} m success distance (Habitat's rule)")
    if kind in ("stuck_at_goal", "budget_while_committed", "stuck_away", "seen_not_committed"):
        rule = stop_rule_line({"stop_rule": sr}) if sr else None
        return True, (f"right by the rule: the agent was {dtg:.2f} m from a view point but never called STOP (only a STOP "
                      f"is scored); the goal was in view in {ng.get('final_run_goal_in_view', 0)} of its last "
                      f"{ng.get('final_run_steps', 0)} steps near it" + (f"; {rule}" if rule else ""))
    if kind.startswith("explored"):
        return True, (f"right: the STOP came from running out of frontiers, not from a committed goal; it ended {dtg:.2f} m "
                      "from a view point by chance of where exploration ended")
    return None, f"unexplained: {kind} at {dtg:.2f} m from a view point"


def _explain_plain(rec: dict, out: dict, cause: str, dtg: Any, success_m: float) -> None:
    """A verdict from the plain result fields (a result written before diagnostics existed)."""
    near_cat = rec.get("stopped_near_category")
    seen = rec.get("first_sighting_step", rec.get("first_seen_step"))
    sight = f"first sighting at step {seen}" if seen is not None else "goal never sighted"
    out["evidence"].append(f"{sight}; committed: {'yes' if rec.get('committed') else 'no'}; last reason: {rec.get('last_reason')}")
    if cause == "stopped_at_distractor":
        verdict = f"stopped {_m(dtg)} from the goal, nearest instance: {near_cat or 'none within 1 m'}"
    elif cause == "stuck":
        verdict = f"stuck {_m(dtg)} from the goal after {rec.get('steps')} steps ({sight})"
    else:
        verdict = f"{cause.replace('_', ' ')}, {_m(dtg)} from the goal ({sight})"
    out.update(kind=f"{cause}_no_diagnostics", verdict=verdict + " [no diagnostics]")
    if out["near_goal"]:
        out["near_goal_right"], out["near_goal_why"] = None, "unexplained: the result has no diagnostics (rerun the episode)"


def success_distance(result_dir: Path) -> float:
    """The run's ``sim.success_distance`` from its config.yaml (Habitat's 0.1 m when it does not say)."""
    try:
        data = R.read_config_data(result_dir)
    except AecnavError:
        return DEFAULT_SUCCESS_M
    for section in ("sim", "world"):
        value = (data.get(section) or {}).get("success_distance") if isinstance(data.get(section), dict) else None
        if isinstance(value, (int, float)):
            return float(value)
    return DEFAULT_SUCCESS_M


def analyse(result_dir: Path) -> dict[str, Any]:
    """The failure report of a run folder as plain data (what ``--json`` prints)."""
    result_dir = Path(result_dir)
    if not result_dir.is_dir():
        raise AecnavError(f"{result_dir}: no such results folder; name a folder that `aecnav run --out` wrote")
    R.check_results_folder(result_dir)
    if not (result_dir / R.EPISODES_FILE).is_file():
        hint = " (an ablation folder: name one of its variant folders)" if (result_dir / "ablation.json").exists() else ""
        raise AecnavError(f"{result_dir}: not a results folder (no {R.EPISODES_FILE}){hint}")
    episodes = R.read_episodes(result_dir / R.EPISODES_FILE)
    sd = success_distance(result_dir)
    failed = [explain(e, sd) for e in episodes if not e.get("success")]
    by_cause: dict[str, list[dict]] = {}
    for f in failed:
        by_cause.setdefault(f["cause"], []).append(f)
    order = sorted(by_cause, key=lambda k: (CAUSE_ORDER.index(k) if k in CAUSE_ORDER else len(CAUSE_ORDER), k))
    near = [f for f in failed if f["near_goal"]]
    kinds: dict[str, int] = {}
    for f in failed:
        kinds[f["kind"]] = kinds.get(f["kind"], 0) + 1
    return {
        "folder": str(result_dir), "n_episodes": len(episodes), "n_failed": len(failed), "success_distance_m": sd,
        "near_goal_m": NEAR_GOAL_M,
        "missing_diagnostics": sum(1 for f in failed if not f["has_diagnostics"] and f["cause"] not in ERROR_CAUSES),
        "kinds": dict(sorted(kinds.items(), key=lambda kv: (-kv[1], kv[0]))),
        "by_cause": {k: by_cause[k] for k in order},
        "near_goal": [{"episode_id": f["episode_id"], "distance_to_goal": f["distance_to_goal"], "kind": f["kind"],
                       "right": f.get("near_goal_right"), "why": f.get("near_goal_why")} for f in near],
    }


def render_text(report: dict[str, Any]) -> str:
    """The plain-text report ``aecnav failures`` prints."""
    lines = [f"{report['folder']}: {report['n_failed']} of {report['n_episodes']} episodes failed "
             f"(success within {report['success_distance_m']:.2f} m of a goal view point)"]
    if report["missing_diagnostics"]:
        lines.append(f"note: {report['missing_diagnostics']} failed episodes carry no diagnostics (run before the failure "
                     "report): their verdicts use the result fields only")
    for cause, items in report["by_cause"].items():
        lines += ["", f"{cause} ({len(items)})"]
        for f in items:
            lines.append(f"  {f['episode_id']} [{f['scene_id']}, {f['goal']}] {f['verdict']}")
            lines += [f"      {x}" for x in f["evidence"]]
    if report["kinds"]:
        lines += ["", "verdicts: " + ", ".join(f"{k} {n}" for k, n in report["kinds"].items())]
    near = report["near_goal"]
    lines += ["", f"failed within {report['near_goal_m']} m of a goal view point: {len(near)}"]
    for n in near:
        lines.append(f"  {n['episode_id']} {_m(n['distance_to_goal'])} {n['kind']}: {n['why']}")
    return "\n".join(lines)
