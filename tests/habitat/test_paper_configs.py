"""configs/paper/*.yaml: the paper's settings on Habitat, valid on a machine without habitat-sim."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from aecnav_cli.config import load_config
from aecnav_cli.nav.params import NavConfig
from aecnav_plugins.sims.habitat import HabitatSettings

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / "configs" / "paper"
MAIN = {"hm3d_v2": ("hm3d_v2", "val", 0.1), "mp3d": ("mp3d", "val", 0.1), "ovon": ("ovon", "val_unseen", 0.25)}


def test_the_paper_folder_holds_the_three_benchmarks_and_their_baseline_twins():
    assert sorted(p.stem for p in PAPER.glob("*.yaml")) == sorted([*MAIN, *(f"{k}_baseline" for k in MAIN)])


@pytest.mark.parametrize("name", list(MAIN))
def test_main_configs_are_c_radio_sam3_with_every_paper_default(name):
    cfg = load_config(PAPER / f"{name}.yaml")
    dataset, split, success = MAIN[name]
    s = cfg.sim.settings
    assert cfg.sim.type == "habitat" and (s.dataset, s.split, s.resolved_success_distance()) == (dataset, split, success)
    rig = ("width", "height", "hfov_deg", "depth_min", "depth_max", "camera_height", "agent_radius", "agent_height",
           "forward_step_m", "turn_deg", "max_episode_steps")
    assert {k: getattr(s, k) for k in rig} == {k: getattr(HabitatSettings(), k) for k in rig}
    assert (cfg.encoder.type, cfg.encoder.settings.version, cfg.encoder.settings.resolution) == ("c-radio-v4", "c-radio_v4-so400m", 672)
    assert cfg.detector.type == "sam3"
    assert cfg.nav.gate.tau_gate == 0.08 and cfg.nav.control.max_steps == 500
    assert cfg.nav == NavConfig()  # every method parameter at the paper's default


@pytest.mark.parametrize("name", list(MAIN))
def test_baseline_twins_differ_only_in_perception(name):
    main, base = load_config(PAPER / f"{name}.yaml"), load_config(PAPER / f"{name}_baseline.yaml")
    assert (base.encoder.type, base.detector.type) == ("blip2", "yolo-mobilesam")
    assert base.sim.to_data() == main.sim.to_data() and base.nav == main.nav


def test_config_validate_on_all_of_them_imports_no_habitat_sim_nor_torch():
    code = ("import sys\nfrom aecnav_cli.commands.cli import app\nfrom typer.testing import CliRunner\n"
            f"paths = sorted(str(p) for p in __import__('pathlib').Path({str(PAPER)!r}).glob('*.yaml'))\n"
            "res = CliRunner().invoke(app, ['config', 'validate', *paths])\n"
            "print(res.exit_code, res.output.count(': valid'), [m for m in ('habitat_sim', 'torch') if m in sys.modules])\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.stdout.split("\n")[-2] == "0 6 []", proc.stdout + proc.stderr
