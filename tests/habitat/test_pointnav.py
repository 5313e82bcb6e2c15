"""VLFM's PointNav policy without habitat-baselines: the layer names and shapes of the published code,
a checkpoint saved with those names (and habitat-lab config objects) loads back, and the controller acts."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from aecnav_cli.errors import ConfigError  # noqa: E402
from aecnav_cli.kinds import Action  # noqa: E402
from aecnav_cli.nav.pointnav_policy import (  # noqa: E402
    PointNavController, PointNavPolicy, convert_to_state_dict, load_pointnav, read_checkpoint,
)

# (name, shape) from habitat-baselines v0.2.4 PointNavResNetPolicy with VLFM's config (resnet18, 32 planes,
# LSTM 512 x 2, Discrete(4), depth 224 x 224 x 1, pointgoal_with_gps_compass (2,))
EXPECTED = {
    "net.prev_action_embedding.weight": (5, 32),
    "net.tgt_embeding.weight": (32, 3), "net.tgt_embeding.bias": (32,),
    "net.visual_encoder.backbone.conv1.0.weight": (32, 1, 7, 7), "net.visual_encoder.backbone.conv1.1.weight": (32,),
    "net.visual_encoder.backbone.layer1.0.convs.0.weight": (32, 32, 3, 3),
    "net.visual_encoder.backbone.layer1.1.convs.4.bias": (32,),
    "net.visual_encoder.backbone.layer2.0.downsample.0.weight": (64, 32, 1, 1),
    "net.visual_encoder.backbone.layer2.0.downsample.1.weight": (64,),
    "net.visual_encoder.backbone.layer4.1.convs.3.weight": (256, 256, 3, 3),
    "net.visual_encoder.compression.0.weight": (128, 256, 3, 3), "net.visual_encoder.compression.1.bias": (128,),
    "net.visual_fc.1.weight": (512, 2048), "net.visual_fc.1.bias": (512,),
    "net.state_encoder.rnn.weight_ih_l0": (2048, 576), "net.state_encoder.rnn.weight_hh_l1": (2048, 512),
    "net.state_encoder.rnn.bias_ih_l1": (2048,),
    "action_distribution.linear.weight": (4, 512), "action_distribution.linear.bias": (4,),
    "critic.fc.weight": (1, 512), "critic.fc.bias": (1,),
}


def random_state_dict(seed=0):
    g = torch.Generator().manual_seed(seed)
    return {k: torch.randn(v.shape, generator=g) for k, v in PointNavPolicy().state_dict().items()}


def test_layer_names_and_shapes_are_habitat_baselines():
    sd = PointNavPolicy().state_dict()
    for k, shape in EXPECTED.items():
        assert k in sd, k
        assert tuple(sd[k].shape) == shape, (k, tuple(sd[k].shape))
    assert not any("running_mean_and_var" in k for k in sd)  # depth-only: no input normalisation
    assert not any("layer1.0.downsample" in k for k in sd)  # same planes, stride 1: no downsample
    # stem 3 + 8 blocks x 6 + 3 downsamples x 3 + compression 3 + visual_fc 2 + tgt 2 + prev 1 + LSTM 8 + heads 4
    assert len(sd) == 3 + 48 + 9 + 3 + 2 + 2 + 1 + 8 + 4 == 80


def test_a_habitat_style_checkpoint_loads_back_without_habitat(tmp_path, monkeypatch):
    # a config object of a module that is gone at load time, as habitat-lab's DictConfig is without habitat
    fake = types.ModuleType("fake_habitat_config")

    class Config:
        def __init__(self, d):
            self.d = d

        def __reduce__(self):
            return (Config, (self.d,))

    Config.__module__, Config.__qualname__ = "fake_habitat_config", "Config"
    fake.Config = Config
    monkeypatch.setitem(sys.modules, "fake_habitat_config", fake)
    sd = random_state_dict(1)
    path = tmp_path / "pointnav_weights.pth"
    torch.save({"state_dict": {f"actor_critic.{k}": v for k, v in sd.items()} | {"net.extra_unused.weight": torch.zeros(2)},
                "config": Config({"trainer": "ver"})}, path)
    monkeypatch.delitem(sys.modules, "fake_habitat_config")
    policy, unused = load_pointnav(path)
    assert unused == ["net.extra_unused.weight"]
    for k, v in policy.state_dict().items():
        assert torch.equal(v, sd[k]), k
    out = convert_to_state_dict(path, tmp_path / "plain.pt")
    again = torch.load(out, weights_only=True)  # the converted file needs no allow-list
    assert set(again) >= set(sd)


def test_a_wrong_checkpoint_is_one_line(tmp_path):
    sd = random_state_dict()
    del sd["critic.fc.bias"]
    torch.save(sd, tmp_path / "a.pth")
    with pytest.raises(ConfigError, match="lacks 1 of the policy's"):
        load_pointnav(tmp_path / "a.pth")
    sd = random_state_dict()
    sd["net.visual_fc.1.weight"] = torch.zeros(512, 1024)
    torch.save(sd, tmp_path / "b.pth")
    with pytest.raises(ConfigError, match="has shape"):
        load_pointnav(tmp_path / "b.pth")
    (tmp_path / "c.pth").write_bytes(b"garbage")
    with pytest.raises(ConfigError, match="not a readable torch checkpoint"):
        read_checkpoint(tmp_path / "c.pth")
    with pytest.raises(ConfigError, match="no such PointNav checkpoint"):
        read_checkpoint(tmp_path / "none.pth")


def test_the_controller_acts_and_keeps_its_recurrent_state(tmp_path):
    torch.save(random_state_dict(2), tmp_path / "w.pth")
    policy, _ = load_pointnav(tmp_path / "w.pth")
    ctl = PointNavController(policy)
    depth = np.linspace(0.0, 6.0, 120 * 160, dtype=np.float32).reshape(120, 160)
    d = ctl._depth(depth)
    assert d.shape == (1, 224, 224, 1) and float(d.min()) >= 0.0 and float(d.max()) <= 1.0
    actions = [ctl.act(depth, 2.0, 0.3) for _ in range(3)]
    assert all(isinstance(a, Action) for a in actions)
    assert ctl.state.shape == (1, 4, 512) and bool(ctl.masks.all()) and float(ctl.state.abs().sum()) > 0
    first = ctl.state.clone()
    ctl.reset()
    assert float(ctl.state.abs().sum()) == 0 and not bool(ctl.masks.any())
    ctl.act(depth, 2.0, 0.3)
    again = PointNavController(policy)
    again.act(depth, 2.0, 0.3)
    assert torch.allclose(ctl.state, again.state)  # reset really starts over
    assert not torch.allclose(first, again.state)


class _Evil:
    def __init__(self, target):
        self.target = target

    def __reduce__(self):
        import os

        return (os.system, (f"touch {self.target}",))


def test_reading_a_checkpoint_runs_no_code_from_it(tmp_path):
    marker = tmp_path / "ran"
    sd = random_state_dict()
    torch.save({"state_dict": sd, "config": _Evil(marker)}, tmp_path / "evil.pth")
    policy, _ = load_pointnav(tmp_path / "evil.pth")
    assert not marker.exists()


def _drive(world, nav, steps):
    from aecnav_cli.nav.agent import Agent
    from aecnav_plugins.detectors.oracle.detector import OracleDetector
    from aecnav_plugins.encoders.oracle.encoder import OracleEncoder

    agent = Agent(nav, OracleEncoder(), OracleDetector())
    ep = world.episodes()[0]
    obs = world.reset(ep, 0)
    agent.reset(ep.object_category, 0)
    actions, waypoints_on_path = [], []
    for _ in range(steps):
        action = agent.step(obs)
        actions.append(action)
        ctl = agent.controller
        if getattr(ctl, "last_waypoint", None) is not None and ctl.path_cells is not None:
            path_xy = agent.maps.cell_to_world(ctl.path_cells)
            waypoints_on_path.append(bool(np.min(np.hypot(*(path_xy - ctl.last_waypoint).T)) < 1e-6))
        if action == Action.STOP:
            break
        obs = world.act(action)
    return agent, actions, waypoints_on_path, world.metrics()


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_an_episode_driven_by_pointnav_runs_on_the_real_habitat_sim(request, tmp_path):
    from tests.habitat.conftest import HAVE_HABITAT

    if not HAVE_HABITAT:
        pytest.skip("habitat-sim is not importable here")
    from aecnav_cli.nav.params import ControlConfig, NavConfig

    world = request.getfixturevalue("real_world")
    torch.save(random_state_dict(3), tmp_path / "w.pth")
    pointnav = NavConfig(control=ControlConfig(type="pointnav", pointnav_weights=str(tmp_path / "w.pth")))
    agent, actions, on_path, m = _drive(world, pointnav, 40)
    assert type(agent.controller).__name__ == "PointNavFollower"
    assert agent.controller.policy_steps > 0  # past the spin, the policy chose the moves
    assert all(isinstance(a, Action) for a in actions) and m["steps"] == len(actions) - (actions[-1] == Action.STOP)
    assert on_path and all(on_path)  # its goal is always a waypoint of the grid follower's plan
    _, reference, _, _ = _drive(world, NavConfig(), 40)  # the grid follower, the reference
    spin = agent.controller.spin_steps
    assert actions[:spin] == reference[:spin] == [Action.TURN_LEFT] * spin  # the controllers share the spin
    assert actions[spin:] != reference[spin:]  # and differ past it: random weights drive differently


def test_pointnav_control_without_weights_is_refused_in_one_line():
    from aecnav_cli.config import build_config
    from aecnav_cli.errors import ConfigError

    with pytest.raises(ConfigError, match="pointnav_weights") as info:
        build_config({"sim": {"type": "procedural"}, "encoder": {"type": "oracle"}, "detector": {"type": "oracle"},
                      "nav": {"control": {"type": "pointnav"}}})
    assert "\n" not in str(info.value)
