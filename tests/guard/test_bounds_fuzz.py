"""Fuzz: huge, tiny and boundary values in every numeric setting, and extreme coordinates in episode
files, give 0 tracebacks and 0 accepted values outside the documented ranges.

"Documented" is what a user reads: the range ``aecnav config show --explain`` prints beside each
field (parsed back from that text here), and the coordinate limit docs/security.md states. On top of
that the issue's own examples are checked literally (a step under 5 m, depth under 500 m, workers
under 512, |x| of any setting under 1e7, coordinates within 5 km). The default suite runs 600
configs and 300 episode files; ``pytest -m slow`` runs 6,000 and 3,000.
"""

from __future__ import annotations

import copy
import math
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from aecnav_cli.config import RunSection, _validate, build_config
from aecnav_cli.datasets import read_objectnav
from aecnav_cli.errors import AecnavError
from aecnav_cli.commands.explain import allowed_values
from aecnav_cli.nav.params import NavConfig
from aecnav_cli.registry import get_registry
from tests.datasets import official
from tests.datasets.test_episode_files import flat

COORD_LIMIT_M = 5000.0  # docs/security.md: "coordinates ... within 5 km"
ISSUE_LIMITS = {"forward_step_m": 5.0, "forward_m": 5.0, "depth_max": 500.0, "workers": 512}
COMMON = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _numeric(field) -> bool:
    import typing

    args = typing.get_args(field.annotation) or (field.annotation,)
    return bool({int, float} & set(args)) and bool not in args


def _fields(model: type[BaseModel], prefix: str) -> list[tuple[str, type[BaseModel], str]]:
    """(dotted path, model, field name) of every numeric field, nested models included."""
    out = []
    for name, field in model.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += _fields(ann, f"{prefix}.{name}")
        elif _numeric(field):
            out.append((f"{prefix}.{name}", model, name))
    return out


BASE = {"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}}
CONFIG_FIELDS = (_fields(NavConfig, "nav") + _fields(RunSection, "run")
                 + [(f"{s}.{n}", m, n) for s in ("sim", "encoder", "detector")
                    for _, m, n in _fields(get_registry().get(s, BASE[s]["type"]).settings, s)])
OTHER_BACKENDS = sorted({(spec.kind, spec.name): spec.settings for spec in get_registry().backends()
                         if spec.distribution == "aecnav"}.items())


def documented_range(model: type[BaseModel], name: str) -> tuple[float, bool, float, bool]:
    """(lo, lo_open, hi, hi_open) parsed from the text --explain shows for the field."""
    text = allowed_values(model.model_fields[name], name)
    lo, hi, lo_open, hi_open = -math.inf, math.inf, False, False
    for sign, num in re.findall(r"(>=|<=|>|<) (-?[0-9.e+]+)", text):
        v = float(num)
        if sign in (">", ">="):
            if v >= lo:
                lo, lo_open = v, sign == ">"
        elif v <= hi:
            hi, hi_open = v, sign == "<"
    return lo, lo_open, hi, hi_open


def in_documented_range(model: type[BaseModel], name: str, value) -> bool:
    lo, lo_open, hi, hi_open = documented_range(model, name)
    v = float(value)
    return math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi) and \
        (int(value) <= 2**63 - 1 if isinstance(value, int) else True)


def test_every_numeric_field_documents_a_finite_range():
    for path, model, name in CONFIG_FIELDS + [(f"{k}.{n}", m, n) for (k, _), m in OTHER_BACKENDS for _, _, n in
                                                [(None, None, n) for n in m.model_fields if _numeric(m.model_fields[n])]]:
        lo, _, hi, _ = documented_range(model, name)
        assert math.isfinite(lo) and math.isfinite(hi), f"{path}: range {allowed_values(model.model_fields[name], name)!r}"
        assert max(abs(lo), abs(hi)) <= 2**63, path


def _edge_values(model: type[BaseModel], name: str) -> list:
    lo, _, hi, _ = documented_range(model, name)
    out = [lo, hi, np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf), lo - 1, hi + 1]
    return [float(v) for v in out] + [int(lo), int(hi), int(hi) + 1, int(lo) - 1]


WILD = [1e308, -1e308, 1.7976931348623157e308, 1e20, -1e20, 2**63, 2**63 - 1, 2**64, -(2**63) - 1, 10**30,
        5e-324, -5e-324, 1e-308, 0.0, -0.0, 0, -1, 1, True, False, math.nan, math.inf, -math.inf, "1e308", None]


@st.composite
def wild_configs(draw):
    data = copy.deepcopy(BASE)
    chosen = []
    for _ in range(draw(st.integers(1, 4))):
        path, model, name = draw(st.sampled_from(CONFIG_FIELDS))
        value = draw(st.sampled_from(WILD) | st.sampled_from(_edge_values(model, name))
                     | st.floats(allow_nan=False, width=64) | st.integers(-(2**70), 2**70))
        node = data
        for part in path.split(".")[:-1]:
            node = node.setdefault(part, {})
        node[name] = value
        chosen.append(path)
    return data, chosen


def _walk(model: BaseModel, prefix: str):
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            yield from _walk(value, f"{prefix}.{name}")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield f"{prefix}.{name}", type(model), name, value


def check_config(data: dict) -> None:
    try:
        cfg = build_config(copy.deepcopy(data))
    except AecnavError as exc:
        msg = str(exc)
        assert "\n" not in msg and 0 < len(msg) <= 600, msg
        return
    sections = [(s, getattr(cfg, s).settings) for s in ("sim", "encoder", "detector")] + [("nav", cfg.nav), ("run", cfg.run)]
    for section, model in sections:
        for path, cls, name, value in _walk(model, section):
            assert in_documented_range(cls, name, value), f"{path}={value!r} accepted outside {allowed_values(cls.model_fields[name], name)!r}"
            assert abs(value) <= 1e7 or name.endswith("seed"), f"{path}={value!r}: not a value a user would call sane"
            if name in ISSUE_LIMITS:
                assert value <= ISSUE_LIMITS[name], f"{path}={value!r}"


def check_backend_settings(model: type[BaseModel], kind: str, name: str, value) -> None:
    try:
        settings_ = _validate(model, {name: value}, kind)
    except AecnavError as exc:
        assert "\n" not in str(exc) and name in str(exc)
        return
    got = getattr(settings_, name)
    if got is not None:
        assert in_documented_range(model, name, got), f"{kind}.{name}={got!r}"


@settings(max_examples=600, **COMMON)
@given(case=wild_configs())
def test_wild_values_in_a_config_are_refused_in_one_line_or_lie_in_their_documented_range(case):
    check_config(case[0])


@pytest.mark.slow
@settings(max_examples=6000, **COMMON)
@given(case=wild_configs())
def test_wild_values_in_a_config_thousands(case):
    check_config(case[0])


@pytest.mark.parametrize("kind_name, model", OTHER_BACKENDS, ids=lambda x: f"{x[0]}-{x[1]}" if isinstance(x, tuple) else "")
def test_every_built_in_backends_settings_refuse_wild_values(kind_name, model):
    """Backends a fuzzed config cannot build here (habitat, sam3, go2...): their settings models directly."""
    kind, _ = kind_name
    for name, field in model.model_fields.items():
        if _numeric(field):
            for value in WILD + _edge_values(model, name):
                check_backend_settings(model, kind, name, value)


def test_the_issues_examples_are_refused_naming_the_field_and_its_range():
    cases = {"sim.forward_step_m": 1e308, "sim.depth_max": 1e308, "detector.min_pixels_frac": 1e308,
             "sim.agent_radius": 1e308, "encoder.truth_stride": 2**63, "run.workers": 100_000}
    for path, value in cases.items():
        section, name = path.split(".")
        data = copy.deepcopy(BASE)
        data.setdefault(section, {})[name] = value
        with pytest.raises(AecnavError) as info:
            build_config(data)
        msg = str(info.value)
        assert msg.startswith(f"{path}: ") and "out of range (expected" in msg and "<=" in msg, msg


# -- episode files ------------------------------------------------------------------------------

EXTREME = [1e308, -1e308, 1e20, -1e20, 5001.0, -5001.0, 5000.0, -5000.0, 4999.9, True, False, 1e-308, 2**63, math.nan,
           math.inf, "1.0", None, 0]


def _coordinate_slots(data: dict) -> list[tuple[list, int]]:
    """Every (list, index) holding a coordinate, rotation component or radius of a file."""
    slots = []
    for ep in data["episodes"]:
        slots += [(ep["start_position"], i) for i in range(3)] + [(ep["start_rotation"], i) for i in range(4)]
    for goals in data["goals_by_category"].values():
        for g in goals:
            slots += [(g["position"], i) for i in range(3)]
            for vp in g.get("view_points") or []:
                st_ = vp["agent_state"]
                slots += [(st_["position"], i) for i in range(3)] + [(st_["rotation"], i) for i in range(4)]
    return slots


def _radius_slots(data: dict) -> list[tuple[dict, str]]:
    out = []
    for goals in data["goals_by_category"].values():
        for g in goals:
            out.append((g, "radius"))
            out += [(vp, "radius") for vp in g.get("view_points") or []]
    return out


def check_episode_file(data: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = official.dump(Path(tmp) / "e.json.gz", data)
        try:
            result = read_objectnav(path)
        except AecnavError as exc:
            assert "\n" not in str(exc) and len(str(exc)) <= 500
            return
    for e in result.episodes:
        assert all(abs(c) <= COORD_LIMIT_M for c in e.start_position), e.start_position
    for goals in result.goals_by_category.values():
        for g in goals:
            assert np.abs(np.asarray(g.position)).max() <= COORD_LIMIT_M
            if len(g.view_points):
                assert np.abs(g.view_points).max() <= COORD_LIMIT_M
            if g.radius is not None:
                assert 0 <= g.radius <= COORD_LIMIT_M
            if g.view_point_radius is not None:
                assert ((g.view_point_radius >= 0) & (g.view_point_radius <= COORD_LIMIT_M)).all()


@st.composite
def extreme_files(draw):
    data = flat()
    slots = _coordinate_slots(data)
    radii = _radius_slots(data)
    for _ in range(draw(st.integers(1, 4))):
        value = draw(st.sampled_from(EXTREME) | st.floats(-1e6, 1e6))
        if draw(st.integers(0, 4)) == 0:
            holder, key = radii[draw(st.integers(0, len(radii) - 1))]
        else:
            holder, key = slots[draw(st.integers(0, len(slots) - 1))]
        holder[key] = value
    return data


@settings(max_examples=300, **COMMON)
@given(data=extreme_files())
def test_extreme_coordinates_in_an_episode_file_are_refused_in_one_line_or_lie_within_5_km(data):
    check_episode_file(data)


@pytest.mark.slow
@settings(max_examples=3000, **COMMON)
@given(data=extreme_files())
def test_extreme_coordinates_thousands(data):
    check_episode_file(data)


@pytest.mark.parametrize("value", [1e20, 1e308, -5000.5, True, False])
def test_the_issues_coordinates_are_refused(tmp_path, value):
    data = flat()
    data["episodes"][0]["start_position"][0] = value
    with pytest.raises(AecnavError, match="start_position"):
        read_objectnav(official.dump(tmp_path / "e.json.gz", data))
    data = flat()
    data["goals_by_category"]["TEEsavR23oF.basis.glb_chair"][0]["view_points"][0]["agent_state"]["position"][2] = value
    with pytest.raises(AecnavError, match=r"view_points\[0\]"):
        read_objectnav(official.dump(tmp_path / "v.json.gz", data))


def test_config_show_explain_and_plugins_options_show_the_ranges(monkeypatch, capsys):
    import json
    import sys

    from aecnav_cli.commands import cli

    root = Path(__file__).resolve().parents[2]
    monkeypatch.setattr(sys, "argv", ["aecnav", "config", "show", str(root / "configs" / "default.yaml"), "--explain"])
    with pytest.raises(SystemExit) as info:
        cli.main()
    assert not info.value.code
    lines = {ln.split(":")[0].strip(): ln for ln in capsys.readouterr().out.splitlines()}
    for key, shown in {"forward_step_m": "> 0.0; <= 5", "depth_max": "<= 500", "workers": ">= 1; <= 512",
                       "min_pixels_frac": "<= 1", "truth_stride": "<= 4096", "seed": "<= 9223372036854775807"}.items():
        assert shown in lines[key], lines[key]
    monkeypatch.setattr(sys, "argv", ["aecnav", "plugins", "--json", "--options"])
    with pytest.raises(SystemExit) as info:
        cli.main()
    rows = json.loads(capsys.readouterr().out)
    proc = next(r for r in rows if r["kind"] == "sim" and r["name"] == "procedural")
    assert proc["options"]["depth_max"]["type"] == "float, > 0, <= 500"
