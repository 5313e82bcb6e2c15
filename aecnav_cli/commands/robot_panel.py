"""The live panel of ``aecnav robot go2``: what the agent believes, where it goes and why, the link.

:class:`PanelAgent` wraps the AECNav agent without changing it (the runner drives it like any
agent; every attribute is the inner agent's) and, after each decision, redraws a rich panel:
the best clusters' beliefs, the chosen frontier and the reason, link health, and the decision's
latency split as in the paper's Table VII. Sensing is the wait for the next frame after the robot
finished the previous action (the world's ``act_ms`` split, when it has one; else the whole time
between decisions); the motion itself is shown beside it, not counted as decision latency.
"""

from __future__ import annotations

import time
from typing import Any

from rich.console import Group
from rich.table import Table
from rich.text import Text

TABLE_VII = ("sensing", "mapping", "perception", "planning", "scheduling")


class PanelAgent:
    """The inner agent, plus a panel redraw after every ``step`` (``live``: a rich ``Live``; else ``printer``
    gets one line per decision)."""

    def __init__(self, inner: Any, live: Any = None, link: Any = None, target: str = "", printer: Any = None,
                 world: Any = None):
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_world", world)
        object.__setattr__(self, "_printer", printer)
        object.__setattr__(self, "_live", live)
        object.__setattr__(self, "_link", link)
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "_last_end", None)
        object.__setattr__(self, "decision_ms", [])

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._inner, name, value)

    def reset(self, goal: str, seed: int) -> None:
        self._inner.reset(goal, seed)
        object.__setattr__(self, "_last_end", None)

    def step(self, obs: Any) -> Any:
        t0 = time.perf_counter()
        sensing = None if self._last_end is None else (t0 - self._last_end) * 1e3
        motion = None
        acts = getattr(self._world, "act_ms", None)
        if sensing is not None and acts:  # the world split its act: the robot moving, then the next frame
            motion, sensing = acts[-1]
        action = self._inner.step(obs)
        end = time.perf_counter()
        object.__setattr__(self, "_last_end", end)
        stages = split_ms(getattr(self._inner.timer, "last", {}) or {}, sensing)
        self.decision_ms.append(stages)
        if self._live is not None:
            self._live.update(render(self._inner, action, stages, self._link, self._target, motion))
        elif self._printer is not None:
            snap = self._inner.snapshot()
            self._printer(f"step {snap.get('step', 0):4d} {getattr(action, 'name', action):13s} "
                          f"{sum(stages.values()):7.0f} ms  {snap.get('reason', '')}  | {link_line(self._link)}")
        return action


def split_ms(last: dict[str, float], sensing_ms: float | None) -> dict[str, float]:
    """The agent's stage times folded into Table VII's five (evidence counts as perception)."""
    out = {k: 0.0 for k in TABLE_VII}
    out["sensing"] = float(sensing_ms or 0.0)
    for k, v in last.items():
        out["perception" if k == "evidence" else k] = out.get("perception" if k == "evidence" else k, 0.0) + float(v)
    return out


def _fmt_xy(xy: Any) -> str:
    return "-" if xy is None else f"({xy[0]:+.2f}, {xy[1]:+.2f})"


def render(agent: Any, action: Any, stages: dict[str, float], link: Any, target: str, motion_ms: float | None = None) -> Group:
    """One frame of the panel (pure: tests call it directly)."""
    snap = agent.snapshot() if hasattr(agent, "snapshot") else {}
    head = Text.assemble(("AECNav on the robot", "bold"), f"  target {target!r}  step {snap.get('step', 0)}  ",
                         (getattr(action, "name", str(action)), "bold cyan"), f"  ({snap.get('reason', '')})")
    clusters = Table(title="best clusters", expand=False)
    for col in ("id", "label", "belief", "score", "seen", ""):
        clusters.add_column(col)
    for c in sorted(snap.get("clusters", []), key=lambda c: -c["belief"])[:4]:
        clusters.add_row(str(c["id"]), str(c.get("label") or "-"), f"{c['belief']:+.2f}", f"{c['score']:+.2f}",
                         str(c["n_obs"]), Text("committed", style="green") if c.get("committed") else "")
    goal = Text(f"goal {_fmt_xy(snap.get('goal_xy'))}   frontier {_fmt_xy(snap.get('frontier_target_xy'))}   "
                f"gate {'open' if snap.get('gate_open') else 'shut'}  detections {snap.get('detections', 0)}")
    lat = Table(title="decision latency (ms)")
    for k in (*TABLE_VII, "total"):
        lat.add_column(k, justify="right")
    lat.add_row(*[f"{stages[k]:.0f}" for k in TABLE_VII], f"{sum(stages.values()):.0f}")
    moved = [] if motion_ms is None else [Text(f"the robot's last move took {motion_ms:.0f} ms (not counted above)")]
    return Group(head, clusters, goal, lat, *moved, Text(link_line(link)))


def link_line(link: Any) -> str:
    """Link health in one line (``link``: a LinkClient or None)."""
    if link is None:
        return "link: -"
    h, st = link.health, link.status
    rtt = f"{h.rtt_ms:.1f} ms" if h.rtt_ms is not None else "-"
    age = f"{h.last_frame_age_ms:.0f} ms" if h.last_frame_age_ms is not None else "-"
    bridge = f"{st.state.name}/{st.reason.name}" if st is not None else "-"
    return (f"link: {'up' if h.connected else 'DOWN'}  rtt {rtt}  frames {h.frames_per_s:.1f}/s  age {age}  "
            f"stale dropped {h.stale_dropped}  reconnects {h.reconnects}  bridge {bridge}")
