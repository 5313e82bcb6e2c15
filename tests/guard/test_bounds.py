"""Every numeric setting has its real range: finite, signed as it must be, cross-field consistent."""

from __future__ import annotations

import math

import pytest
from pydantic import BaseModel, ValidationError

from aecnav_cli.config import RunSection, build_config
from aecnav_cli.errors import ConfigError
from aecnav_cli.nav.params import ControlConfig, EvidenceConfig, GateConfig, MapConfig
from aecnav_cli.registry import get_registry

BUILTIN_DIST = "aecnav"


def _models() -> list[type[BaseModel]]:
    """The method's bounded sections, the run section and every built-in backend's settings."""
    specs = [s for s in get_registry().backends() if s.distribution == BUILTIN_DIST]
    assert len(specs) >= 8, "the built-in backends are not all registered"
    return [GateConfig, EvidenceConfig, MapConfig, ControlConfig, RunSection, *{s.settings for s in specs}]


MODELS = _models()


def _numeric_fields(model: type[BaseModel], kind: type) -> list[str]:
    return [n for n, f in model.model_fields.items() if f.annotation is kind]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_defaults_validate_and_every_field_is_described(model):
    model()  # every default lies in its own range
    assert all(f.description for f in model.model_fields.values())


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_no_float_field_accepts_nan_or_inf(model, bad):
    for name in _numeric_fields(model, float):
        with pytest.raises(ValidationError):
            model(**{name: bad})


def _lower_bound(model: type[BaseModel], name: str) -> float | None:
    for m in model.model_fields[name].metadata:
        for attr in ("gt", "ge"):
            if getattr(m, attr, None) is not None:
                return getattr(m, attr)
    return None


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_every_numeric_field_without_a_lower_bound_is_listed_here(model):
    """A new numeric field must decide its range; these are the ones that may be any finite value."""
    unbounded_ok = {
        ("RunSection", "seed"), ("ProceduralSettings", "seed"),  # any integer is a seed
        ("EvidenceConfig", "tau_stop"),  # bounded by l_min and l_max in a cross-field check
    }
    for kind in (int, float):
        for name in _numeric_fields(model, kind):
            if (model.__name__, name) not in unbounded_ok:
                assert _lower_bound(model, name) is not None, f"{model.__name__}.{name} has no lower bound"


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_values_below_the_lower_bound_are_refused(model):
    for kind in (int, float):
        for name in _numeric_fields(model, kind):
            low = _lower_bound(model, name)
            if low is None:
                continue
            below = low - 1 if kind is int else low - 1e-3
            with pytest.raises(ValidationError):
                model(**{name: kind(below)})


@pytest.mark.parametrize("section, fields", [
    ("gate", {"tau_gate": 1.5}),
    ("evidence", {"tau_det": 1.2}),
    ("evidence", {"s_miss": 1.0}),
    ("evidence", {"s_miss": 0.0}),
    ("evidence", {"stop_hits": 6, "stop_window": 5}),
    ("evidence", {"tau_stop": 4.0}),
    ("evidence", {"tau_stop": -5.0}),
    ("evidence", {"l_min": 1.0}),
    ("evidence", {"l_max": 0.0}),
    ("evidence", {"stop_window": 0}),
    ("map", {"cell_size": 0.0}),
    ("map", {"size_cells": 0}),
    ("map", {"obstacle_min_height": 1.5, "obstacle_max_height": 1.0}),
    ("control", {"max_steps": -1}),
    ("control", {"turn_deg": 360.0}),
])
def test_method_cross_checks_and_ranges(section, fields):
    model = {"gate": GateConfig, "evidence": EvidenceConfig, "map": MapConfig, "control": ControlConfig}[section]
    with pytest.raises(ValidationError):
        model(**fields)


def test_the_issues_examples_are_one_line_errors_naming_the_field():
    base = {"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}}
    cases = {
        ("gate", "tau_gate", math.nan): "nav.gate.tau_gate",
        ("control", "max_steps", -1): "nav.control.max_steps",
        ("map", "cell_size", 0): "nav.map.cell_size",
        ("evidence", "stop_hits", 9): "nav.evidence",
    }
    for (section, field, value), where in cases.items():
        with pytest.raises(ConfigError) as info:
            build_config({**base, "nav": {section: {field: value}}})
        msg = str(info.value)
        assert msg.startswith(where) and "\n" not in msg, msg
    with pytest.raises(ConfigError, match="stop_hits .* stop_window"):
        build_config({**base, "nav": {"evidence": {"stop_hits": 9}}})


@pytest.mark.parametrize("section, fields, needle", [
    ("sim", {"type": "procedural", "min_rooms": 8, "max_rooms": 4}, "min_rooms"),
    ("sim", {"type": "procedural", "depth_min": 5.0, "depth_max": 1.0}, "depth_min"),
    ("sim", {"type": "procedural", "width": 100_000}, "sim.width"),
    ("detector", {"type": "oracle", "falloff_start_m": 6.0}, "falloff_start_m"),
    ("detector", {"type": "oracle", "fp_goal_score_low": 0.9}, "fp_goal_score_low"),
    ("detector", {"type": "oracle", "p_miss": 1.5}, "detector.p_miss"),
    ("encoder", {"type": "oracle", "spurious_min": 0.5}, "spurious_min"),
    ("encoder", {"type": "oracle", "goal_peak_mean": math.inf}, "encoder.goal_peak_mean"),
])
def test_backend_cross_checks(section, fields, needle):
    data = {"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}, section: fields}
    with pytest.raises(ConfigError, match=needle):
        build_config(data)
