"""RunConfig: validation, one-line errors with suggestions, --set overrides, round trips."""

from __future__ import annotations

import pytest
import yaml

from aecnav_cli.config import RunConfig, apply_overrides, build_config, load_config, parse_override
from aecnav_cli.errors import ConfigError, PluginError

BASE = {"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"}}


def test_defaults_carry_the_papers_values(registry):
    cfg = build_config(BASE, registry)
    assert cfg.nav.gate.tau_gate == 0.08
    ev = cfg.nav.evidence
    assert (ev.tau_det, ev.r_assoc, ev.l_min, ev.l_max, ev.delta) == (0.4, 0.75, -4.0, 4.0, 0.10)
    assert (ev.alpha_sem, ev.alpha_miss, ev.s_miss, ev.tau_stop) == (0.7, 0.3, 0.2083, 1.0)
    assert (ev.stop_window, ev.stop_hits, ev.stop_distance, ev.fusion) == (5, 2, 0.5, "logodds")
    ex = cfg.nav.explore
    assert (ex.lambda_info, ex.lambda_dist, ex.ray_step_deg, ex.ray_range, ex.viewpoint_stride) == (1.0, 1.0, 5.0, 5.0, 0.75)
    assert (cfg.nav.map.size_cells, cfg.nav.map.cell_size) == (1000, 0.05)
    assert cfg.world_kind == "sim" and cfg.world.settings.rooms == 4


def test_config_is_frozen(registry):
    cfg = build_config(BASE, registry)
    with pytest.raises(Exception):
        cfg.nav.gate.tau_gate = 0.5  # type: ignore[misc]


def test_backend_section_validated_by_its_settings_model(registry):
    cfg = build_config({**BASE, "sim": {"type": "procedural", "rooms": 7}}, registry)
    assert cfg.sim.settings.rooms == 7
    with pytest.raises(ConfigError, match=r"^sim\.rooms: .*integer"):
        build_config({**BASE, "sim": {"type": "procedural", "rooms": "many"}}, registry)


def test_misspelled_backend_type_suggests_the_closest(registry):
    with pytest.raises(PluginError) as exc:
        build_config({**BASE, "sim": {"type": "procedurl"}}, registry)
    msg = str(exc.value)
    assert msg.startswith("sim.type: unknown sim type 'procedurl'") and "did you mean 'procedural'?" in msg
    assert "\n" not in msg


def test_misspelled_field_names_dotted_path_and_suggestion(registry):
    with pytest.raises(ConfigError) as exc:
        build_config({**BASE, "nav": {"evidence": {"tau_stp": 2.0}}}, registry)
    assert str(exc.value) == "nav.evidence.tau_stp: unknown field; did you mean 'tau_stop'?"
    with pytest.raises(ConfigError) as exc:
        build_config({**BASE, "encoder": {"type": "oracle", "noize": 1}}, registry)
    assert str(exc.value) == "encoder.noize: unknown field; did you mean 'noise'?"


def test_unknown_section_and_world_rules(registry):
    with pytest.raises(ConfigError, match="did you mean 'detector'"):
        build_config({**BASE, "detecter": {}}, registry)
    with pytest.raises(ConfigError, match="exactly one of"):
        build_config({"encoder": {"type": "oracle"}, "detector": {"type": "oracle"}}, registry)
    with pytest.raises(ConfigError, match="exactly one of"):
        build_config({**BASE, "robot": {"type": "procedural"}}, registry)


def test_fusion_choice_is_checked(registry):
    with pytest.raises(ConfigError, match=r"^nav\.evidence\.fusion: "):
        build_config({**BASE, "nav": {"evidence": {"fusion": "bayes"}}}, registry)


def test_set_overrides_are_yaml_typed(registry, tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(BASE))
    cfg = load_config(path, ["nav.gate.tau_gate=0.12", "nav.evidence.use_miss=false", "run.episodes=3", "sim.rooms=9"], registry)
    assert cfg.nav.gate.tau_gate == 0.12 and cfg.nav.evidence.use_miss is False
    assert cfg.run.episodes == 3 and cfg.sim.settings.rooms == 9
    assert parse_override("run.out=results/x") == (["run", "out"], "results/x")
    with pytest.raises(ConfigError, match="dotted.path=value"):
        parse_override("nav.gate.tau_gate")


def test_switching_backend_type_drops_the_old_backends_fields(registry):
    cfg = build_config({**BASE, "encoder": {"type": "oracle", "noise": 0.3}}, registry)
    switched = apply_overrides(cfg, ["encoder.type=siglip2"], registry)
    assert switched.encoder.type == "siglip2" and switched.encoder.settings.device == "cpu"
    again = apply_overrides(cfg, ["encoder.noise=0.5"], registry)
    assert again.encoder.settings.noise == 0.5 and cfg.encoder.settings.noise == 0.3


def test_round_trip_through_plain_data_and_yaml(registry):
    cfg = build_config({**BASE, "nav": {"explore": {"lambda_info": 2.0}}, "run": {"seed": 7, "workers": 2}}, registry)
    data = yaml.safe_load(cfg.to_yaml())
    again = RunConfig.from_data(data, registry)
    assert again.to_data() == cfg.to_data()
    assert again.nav == cfg.nav and again.run == cfg.run
    assert again.encoder.settings == cfg.encoder.settings


def test_missing_file_and_bad_yaml_are_one_line_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim: [\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)
