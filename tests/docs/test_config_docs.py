"""Every config field is described, and `aecnav config show --explain` prints each description."""

from __future__ import annotations

import yaml

from aecnav_cli.config import RunSection, load_config
from aecnav_cli.commands.explain import allowed_values, config_fields, explain_yaml, model_fields
from aecnav_cli.nav.params import NavConfig
from aecnav_cli.registry import get_registry

from tests.foundation.test_cli import REPO, run_cli


def _leaves(data, prefix=""):
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from _leaves(value, path)
        else:
            yield path


def test_every_field_of_config_show_has_a_description():
    cfg = load_config(REPO / "configs/default.yaml")
    described = {row.path: row.description for row in config_fields(cfg) if not row.section}
    leaves = list(_leaves(cfg.to_data()))
    assert len(leaves) > 50
    missing = [p for p in leaves if not described.get(p)]
    assert not missing, f"fields without a description: {missing}"


def test_every_nav_and_run_field_and_every_backend_setting_is_described():
    rows = [(r.path, r.description) for r in [*model_fields(NavConfig(), "nav"), *model_fields(RunSection(), "run")]]
    for spec in get_registry().backends():
        rows += [(f"{spec.kind} {spec.name}: {n}", f.description) for n, f in spec.settings.model_fields.items()]
    assert len(rows) > 80
    assert not [path for path, description in rows if not (description or "").strip()]


def test_explain_is_the_same_yaml_as_show_with_a_comment_on_every_line():
    proc = run_cli("config", "show", "configs/default.yaml", "--explain", "--set", "nav.gate.tau_gate=0.12")
    assert proc.returncode == 0, proc.stderr
    plain = run_cli("config", "show", "configs/default.yaml", "--set", "nav.gate.tau_gate=0.12").stdout
    assert yaml.safe_load(proc.stdout) == yaml.safe_load(plain)
    for line in proc.stdout.splitlines():
        _, sep, comment = line.partition(" # ")
        assert sep and comment.strip(), f"no description on: {line!r}"
    tau = next(line for line in proc.stdout.splitlines() if line.strip().startswith("tau_gate:"))
    assert "tau_gate: 0.12" in tau and "default 0.08" in tau and "Sec. III-A" in tau


def test_ranges_and_choices_are_shown():
    fields = RunSection.model_fields
    assert allowed_values(fields["workers"]) == ">= 1"
    assert allowed_values(fields["executor"]) == "one of: local, ray"
    text = explain_yaml(load_config(REPO / "configs/default.yaml"))
    assert "one of: logodds, average, none" in text
