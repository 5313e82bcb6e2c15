"""Sane ranges for every numeric setting, applied centrally to every settings model.

A pydantic field's own ``ge``/``gt``/``le``/``lt`` says what the backend can compute with; many
fields have only a lower bound (a size must be positive), so 1e308 passed validation and then made
every episode an ``OverflowError``. :func:`field_range` gives each numeric field the range it is
checked against: the model's own bounds where it has them, else a default from the field's name
(its unit: ``_m`` metres, ``_deg`` degrees, ``_s`` seconds, fractions, pixels...) or, for a few
names the unit rule does not fit, an explicit entry in :data:`NAMED`. :func:`check_model` applies
them after pydantic validated a model; ``aecnav config show --explain`` and ``aecnav plugins
--options`` show the same ranges. Imports the standard library only.
"""

from __future__ import annotations

import math
import types
import typing
from dataclasses import dataclass
from typing import Any

MAX_INT = 10_000_000
"""Default magnitude limit of an integer setting without a rule of its own (counts, steps, cells)."""
MAX_FLOAT = 1_000_000.0
"""Default magnitude limit of a real-valued setting without a rule of its own (weights, gains, scales)."""


@dataclass(frozen=True)
class Range:
    """A closed or open interval; None: no bound on that side."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    why: str = ""
    """Why the default applies (shown in errors), empty for a model's own bounds."""

    def contains(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            return False
        return True

    def text(self) -> str:
        """``>= 0, <= 5``: the range as the docs and errors write it."""
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {_num(self.lo)}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {_num(self.hi)}")
        return ", ".join(parts)


def _num(x: float) -> str:
    if isinstance(x, int) or float(x).is_integer() and abs(x) < 1e15:
        return f"{int(x)}"
    return f"{x:g}"


# Explicit limits where the unit rule below does not fit: name -> (upper bound, why).
NAMED: dict[str, tuple[float, str]] = {
    "forward_step_m": (5.0, "a step is a few metres at most"),
    "forward_m": (5.0, "a step is a few metres at most"),
    "depth_max": (500.0, "a depth camera sees a few hundred metres at most"),
    "depth_min": (500.0, "a depth camera sees a few hundred metres at most"),
    "agent_radius": (2.0, "a robot is a few metres across at most"),
    "agent_height": (10.0, "a robot is a few metres tall at most"),
    "camera_height": (10.0, "a camera a few metres above the floor at most"),
    "obstacle_min_height": (10.0, "metres above the floor"),
    "obstacle_max_height": (10.0, "metres above the floor"),
    "lookahead": (100.0, "metres ahead"),
    "stuck_progress": (100.0, "metres"),
    "voxel_size": (10.0, "metres"),
    "cell_size": (10.0, "metres"),
    "rho_radius": (100.0, "metres"),
    "occlusion_margin": (100.0, "metres"),
    "outlier_std": (1000.0, "standard deviations"),
    "min_geo_to_euclid": (100.0, "a ratio of path lengths"),
    "workers": (512, "some hundreds of worker processes at most"),
    "episodes": (10_000_000, "episodes of one run"),
    "truth_stride": (4096, "pixels"),
    "mask_stride": (4096, "pixels"),
    "depth_stride": (4096, "pixels"),
}
SEED = Range(-(2**63), 2**63 - 1, why="a 64-bit integer")
_SUFFIXES: tuple[tuple[tuple[str, ...], float, str], ...] = (
    (("_m", "_radius", "_distance", "_margin", "_height"), 10_000.0, "metres: within a few kilometres"),
    (("_deg",), 360.0, "degrees"),
    (("_s",), 7 * 86400.0, "seconds: a week at most"),
    (("_frac", "_fraction", "_share", "_rate", "_prob"), 1.0, "a fraction"),
    (("_px",), 8192.0, "pixels"),
    (("_mb",), 1_048_576.0, "MiB"),
    (("_cells",), 1_000_000.0, "grid cells"),
)


def default_range(name: str, kind: type) -> Range:
    """The range a numeric field named ``name`` gets when its model gives it no upper bound."""
    if name == "seed" or name.endswith("_seed"):
        return SEED
    if name in NAMED:
        hi, why = NAMED[name]
        return Range(-hi, hi, why=why)
    for suffixes, hi, why in _SUFFIXES:
        if name.endswith(suffixes) or (name.startswith("p_") and hi == 1.0):
            return Range(-hi, hi, why=why)
    hi = MAX_INT if kind is int else MAX_FLOAT
    return Range(-hi, hi, why="the default limit of a setting")


def _numeric_kind(annotation: Any) -> type | None:
    """int or float for ``int``, ``float``, ``Optional[...]`` of them; None otherwise (bool excluded)."""
    if annotation in (int, float):
        return annotation
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        kinds = {a for a in typing.get_args(annotation) if a is not type(None)}
        if kinds and kinds <= {int, float}:
            return float if float in kinds else int
    return None


def _own_bounds(field: Any) -> dict[str, float]:
    out: dict[str, float] = {}
    for meta in getattr(field, "metadata", ()) or ():
        for attr in ("ge", "gt", "le", "lt"):
            value = getattr(meta, attr, None)
            if value is not None:
                out[attr] = value
    return out


def field_range(name: str, field: Any) -> Range | None:
    """The whole range of a pydantic field (its own bounds, the defaults filling the sides it leaves
    open), or None for a field that is not a number."""
    kind = _numeric_kind(getattr(field, "annotation", None))
    if kind is None:
        return None
    own = _own_bounds(field)
    default = default_range(name, kind)
    lo_open, hi_open = "gt" in own, "lt" in own
    lo = own.get("gt", own.get("ge"))
    hi = own.get("lt", own.get("le"))
    why = ""
    if lo is None:
        lo, why = default.lo, default.why
    if hi is None:
        hi, why = default.hi, default.why
        if lo is not None and hi is not None and lo > hi:
            hi = lo
    return Range(lo, hi, lo_open, hi_open, why)


def added_range(name: str, field: Any) -> str:
    """The part of :func:`field_range` the model itself does not state (shown beside its own bounds)."""
    rng = field_range(name, field)
    if rng is None:
        return ""
    own = _own_bounds(field)
    parts = []
    if "gt" not in own and "ge" not in own and rng.lo is not None:
        parts.append(f">= {_num(rng.lo)}")
    if "lt" not in own and "le" not in own and rng.hi is not None:
        parts.append(f"<= {_num(rng.hi)}")
    return ", ".join(parts)


def out_of_range(model: Any, prefix: str) -> str | None:
    """The one-line problem of the first numeric field of a validated ``model`` (nested models
    included) outside its :func:`field_range`, or None when every value is in range."""
    from pydantic import BaseModel

    for name, field in type(model).model_fields.items():
        value = getattr(model, name, None)
        path = f"{prefix}.{name}" if prefix else name
        if isinstance(value, BaseModel):
            problem = out_of_range(value, path)
            if problem:
                return problem
            continue
        if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        rng = field_range(name, field)
        if rng is not None and not (rng.contains(float(value)) if isinstance(value, float) else _int_in(value, rng)):
            why = f"; {rng.why}" if rng.why else ""
            shown = f"{value:g}" if isinstance(value, float) else (str(value) if abs(value) < 10**20 else f"{float(value):g}")
            return f"{path}: {shown} is out of range (expected {rng.text()}{why})"
    return None


def _int_in(value: int, rng: Range) -> bool:
    """Exact for integers beyond float precision (2**63 is not 2**63 - 1)."""
    if rng.lo is not None and (value < rng.lo or (rng.lo_open and value == rng.lo)):
        return False
    if rng.hi is not None and (value > rng.hi or (rng.hi_open and value == rng.hi)):
        return False
    return True
