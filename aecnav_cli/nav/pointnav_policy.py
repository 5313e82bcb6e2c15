"""VLFM's PointNav policy (``data/pointnav_weights.pth``) in plain torch, without habitat-baselines (``nav.control.type: pointnav``).

The paper follows VLFM in using a pretrained PointNav policy for low-level waypoint navigation. VLFM's
checkpoint was trained with habitat-baselines' VER trainer (config ``ver_pointnav.yaml``): a
``PointNavResNetPolicy`` with a ResNet-18 depth encoder (base planes 32, 16 groups), a 2-layer LSTM
of 512 and 4 discrete actions. This module rebuilds that network with the **same module names**, so
the checkpoint's state dict loads as it is. The names follow habitat-baselines v0.2.4
(``rl/ddppo/policy/resnet_policy.py``, ``resnet.py``, ``rl/models/rnn_state_encoder.py``,
``rl/ppo/policy.py``, ``utils/common.py``) and VLFM's own loader (``vlfm/policy/utils/pointnav_policy.py``,
which loads ``ckpt["state_dict"]`` strictly into that class)::

    net.visual_encoder.backbone.conv1.{0,1}.*              Conv 7x7/2 (1 -> 32), GroupNorm(16)
    net.visual_encoder.backbone.layer{1..4}.{0,1}.convs.{0,1,3,4}.*   BasicBlocks (conv, GN, -, conv, GN)
    net.visual_encoder.backbone.layer{2..4}.0.downsample.{0,1}.*      conv 1x1/2, GN
    net.visual_encoder.compression.{0,1}.*                 Conv 3x3 256 -> 128, GroupNorm(1)
    net.visual_fc.1.*                                      Linear 2048 -> 512
    net.tgt_embeding.*                                     Linear 3 -> 32 on [rho, cos(-theta), sin(-theta)]
    net.prev_action_embedding.weight                       Embedding 5 x 32 (0 = start token)
    net.state_encoder.rnn.{weight,bias}_{ih,hh}_l{0,1}     LSTM 576 -> 512, 2 layers
    action_distribution.linear.*                           Linear 512 -> 4 (STOP, FORWARD, LEFT, RIGHT)
    critic.fc.*                                            Linear 512 -> 1 (unused when acting)

Inputs, as in VLFM: depth normalised to [0, 1] over 0.5-5 m and resized to 224 x 224 (area), the
goal as (rho metres, theta radians, positive to the left) in the robot frame. The hidden state is
(1, 4, 512): h and c of both layers stacked, as habitat-baselines packs an LSTM state.

The checkpoint is a pickle that also carries habitat-lab's config objects: :func:`read_checkpoint`
unpickles it with an allow-list (torch tensors and plain containers), replacing every other class by
an inert placeholder, so neither habitat nor omegaconf is needed and no code from the file runs.
Imports torch (only import this module when the controller is used).
"""

from __future__ import annotations

import io
import math
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from aecnav_cli.errors import ConfigError
from aecnav_cli.kinds import Action

DEPTH_SIZE = 224
HIDDEN = 512
NUM_ACTIONS = 4
RECURRENT_LAYERS = 2


# ------------------------------------------------------------------------------------ the network


def _gn_conv(cin: int, cout: int, k: int, stride: int, groups: int) -> list[nn.Module]:
    return [nn.Conv2d(cin, cout, kernel_size=k, stride=stride, padding=k // 2, bias=False), nn.GroupNorm(groups, cout)]


class BasicBlock(nn.Module):
    """ResNet basic block; ``convs`` = (conv3x3, GN, ReLU, conv3x3, GN), ``downsample`` = (conv1x1, GN) or None."""

    def __init__(self, cin: int, cout: int, groups: int, stride: int = 1):
        super().__init__()
        a, b = _gn_conv(cin, cout, 3, stride, groups)
        c, d = _gn_conv(cout, cout, 3, 1, groups)
        self.convs = nn.Sequential(a, b, nn.ReLU(True), c, d)
        self.downsample = nn.Sequential(*_gn_conv(cin, cout, 1, stride, groups)) if stride != 1 or cin != cout else None
        self.relu = nn.ReLU(True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skip = x if self.downsample is None else self.downsample(x)
        return self.relu(self.convs(x) + skip)


class ResNet18(nn.Module):
    """(B, 1, 112, 112) -> (B, 256, 4, 4). ``base`` planes, GroupNorm with ``groups`` groups."""

    def __init__(self, in_channels: int = 1, base: int = 32, groups: int = 16):
        super().__init__()
        self.conv1 = nn.Sequential(*_gn_conv(in_channels, base, 7, 2, groups), nn.ReLU(True))
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        planes = [base, base * 2, base * 4, base * 8]
        cin = base
        for i, p in enumerate(planes):
            stride = 1 if i == 0 else 2
            setattr(self, f"layer{i + 1}", nn.Sequential(BasicBlock(cin, p, groups, stride), BasicBlock(p, p, groups)))
            cin = p
        self.final_channels = cin

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.conv1(x))
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))


class ResNetEncoder(nn.Module):
    """Depth (B, 224, 224, 1) in [0, 1] -> (B, 128, 4, 4): avg-pool 2, ResNet-18, compression."""

    def __init__(self):
        super().__init__()
        self.running_mean_and_var = nn.Sequential()  # depth-only input: habitat-baselines does not normalise it
        self.backbone = ResNet18()
        spatial = math.ceil(DEPTH_SIZE // 2 / 32)
        channels = round(2048 / (spatial * spatial))
        self.compression = nn.Sequential(nn.Conv2d(self.backbone.final_channels, channels, 3, padding=1, bias=False),
                                         nn.GroupNorm(1, channels), nn.ReLU(True))

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        x = F.avg_pool2d(depth.permute(0, 3, 1, 2), 2)
        return self.compression(self.backbone(self.running_mean_and_var(x)))


class LSTMStateEncoder(nn.Module):
    """LSTM whose state travels as one (B, 2 * layers, H) tensor: h of every layer, then c."""

    def __init__(self, input_size: int, hidden: int, layers: int):
        super().__init__()
        self.rnn = nn.LSTM(input_size=input_size, hidden_size=hidden, num_layers=layers)
        self.num_recurrent_layers = 2 * layers

    def forward(self, x: torch.Tensor, state: torch.Tensor, masks: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        state = torch.where(masks.view(-1, 1, 1), state, state.new_zeros(()))  # a new episode starts from zeros
        h, c = torch.chunk(state.permute(1, 0, 2).contiguous(), 2, 0)
        out, (h, c) = self.rnn(x.unsqueeze(0), (h, c))
        return out.squeeze(0), torch.cat([h, c], 0).permute(1, 0, 2)


class PointNavNet(nn.Module):
    def __init__(self):
        super().__init__()
        self.prev_action_embedding = nn.Embedding(NUM_ACTIONS + 1, 32)
        self.tgt_embeding = nn.Linear(3, 32)  # habitat-baselines' spelling
        self.visual_encoder = ResNetEncoder()
        self.visual_fc = nn.Sequential(nn.Flatten(), nn.Linear(2048, HIDDEN), nn.ReLU(True))
        self.state_encoder = LSTMStateEncoder(HIDDEN + 32 + 32, HIDDEN, RECURRENT_LAYERS)

    def forward(self, depth, goal, state, prev_action, masks):
        rho, theta = goal[:, 0], goal[:, 1]
        tgt = self.tgt_embeding(torch.stack([rho, torch.cos(-theta), torch.sin(-theta)], -1))
        prev = self.prev_action_embedding(torch.where(masks.view(-1), prev_action.view(-1) + 1, torch.zeros_like(prev_action.view(-1))))
        x = torch.cat([self.visual_fc(self.visual_encoder(depth)), tgt, prev], 1)
        return self.state_encoder(x, state, masks)


class _Head(nn.Module):
    def __init__(self, name: str, n_out: int):
        super().__init__()
        setattr(self, name, nn.Linear(HIDDEN, n_out))


class PointNavPolicy(nn.Module):
    """``net`` + ``action_distribution.linear`` (4 logits) + ``critic.fc``, habitat-baselines' names."""

    def __init__(self):
        super().__init__()
        self.net = PointNavNet()
        self.action_distribution = _Head("linear", NUM_ACTIONS)
        self.critic = _Head("fc", 1)

    def forward(self, depth, goal, state, prev_action, masks) -> tuple[torch.Tensor, torch.Tensor]:
        """-> (B, 4) action logits, the new (B, 4, 512) state."""
        feats, state = self.net(depth, goal, state, prev_action, masks)
        return self.action_distribution.linear(feats), state


# ------------------------------------------------------------------------------------ the checkpoint


class _Opaque:
    """Placeholder for any class a checkpoint names outside the allow-list (habitat's config, ...)."""

    def __init__(self, *args, **kwargs):
        self.args = args

    def __setstate__(self, state):
        self.state = state

    def __call__(self, *args, **kwargs):
        return _Opaque(*args)


_ALLOWED = {
    ("collections", "OrderedDict"), ("builtins", "set"), ("builtins", "frozenset"), ("builtins", "slice"),
    ("builtins", "complex"), ("builtins", "object"), ("copyreg", "_reconstructor"),
    ("torch._utils", "_rebuild_tensor_v2"), ("torch._utils", "_rebuild_parameter"), ("torch", "Size"), ("torch", "device"),
}


class _AllowListUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in _ALLOWED or (module == "torch" and name.endswith("Storage")) or (module == "torch" and name in
                                                                                                 ("float32", "float16", "bfloat16", "int64")):
            return super().find_class(module, name)
        return _Opaque


class _SafePickle:
    """A pickle module for ``torch.load`` whose Unpickler only builds tensors and plain containers."""

    Unpickler = _AllowListUnpickler
    load = staticmethod(lambda f, **kw: _AllowListUnpickler(f, **kw).load())


def read_checkpoint(path: str | Path) -> dict[str, torch.Tensor]:
    """The policy state dict in a checkpoint: ``{"state_dict": ..., "config": ...}`` as habitat-baselines saves it,
    or a plain state dict; a leading ``actor_critic.`` (older trainers) is removed."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such PointNav checkpoint; VLFM ships it as data/pointnav_weights.pth")
    try:
        raw = torch.load(path, map_location="cpu", pickle_module=_SafePickle, weights_only=False)
    except (pickle.UnpicklingError, zipfile.BadZipFile, EOFError, RuntimeError, ValueError, TypeError) as exc:
        raise ConfigError(f"{path}: not a readable torch checkpoint ({str(exc)[:120]})") from None
    sd = raw.get("state_dict", raw) if isinstance(raw, dict) else None
    if not isinstance(sd, dict) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
        raise ConfigError(f"{path}: holds no state dict of tensors (expected a dict with 'state_dict', or a state dict)")
    return {k[len("actor_critic."):] if k.startswith("actor_critic.") else k: v for k, v in sd.items()}


def load_pointnav(path: str | Path, device: str = "cpu") -> tuple[PointNavPolicy, list[str]]:
    """Build the policy and load the checkpoint at ``path``; returns (policy in eval mode, unused checkpoint keys).

    Every parameter of the policy must be in the checkpoint with its shape (one-line ConfigError
    naming the first that is not); keys the policy does not use are returned, not an error.
    """
    sd = read_checkpoint(path)
    policy = PointNavPolicy()
    own = policy.state_dict()
    missing = [k for k in own if k not in sd]
    if missing:
        raise ConfigError(f"{path}: lacks {len(missing)} of the policy's {len(own)} tensors, e.g. {missing[0]!r}; "
                          "is it VLFM's discrete PointNav checkpoint (pointnav_weights.pth)?")
    wrong = [k for k in own if tuple(sd[k].shape) != tuple(own[k].shape)]
    if wrong:
        k = wrong[0]
        raise ConfigError(f"{path}: tensor {k!r} has shape {tuple(sd[k].shape)}, the policy's is {tuple(own[k].shape)}")
    policy.load_state_dict({k: sd[k] for k in own}, strict=True)
    return policy.to(device).eval(), sorted(k for k in sd if k not in own)


# ------------------------------------------------------------------------------------ the controller


class PointNavController:
    """Steps a loaded policy toward a goal point: ``act(depth_m, rho, theta) -> Action``.

    ``depth_m``: (H, W) metres (0 = invalid), normalised over [depth_min, depth_max] and resized to
    224 x 224 as VLFM feeds it; ``rho`` metres and ``theta`` radians (left positive) of the goal in the
    robot frame. ``reset()`` at every new goal or episode. Deterministic (argmax of the logits).
    """

    def __init__(self, policy: PointNavPolicy, depth_min: float = 0.5, depth_max: float = 5.0, device: str = "cpu"):
        if not depth_max > depth_min >= 0:
            raise ConfigError(f"PointNav depth range [{depth_min}, {depth_max}] is empty; depth_min must be below depth_max")
        self.policy, self.depth_min, self.depth_max, self.device = policy, depth_min, depth_max, device
        self.reset()

    def reset(self) -> None:
        self.state = torch.zeros(1, 2 * RECURRENT_LAYERS, HIDDEN, device=self.device)
        self.prev_action = torch.zeros(1, 1, dtype=torch.long, device=self.device)
        self.masks = torch.zeros(1, 1, dtype=torch.bool, device=self.device)

    def _depth(self, depth_m: Any) -> torch.Tensor:
        d = torch.as_tensor(depth_m, dtype=torch.float32, device=self.device)
        if d.ndim != 2:
            raise ValueError(f"depth must be (H, W) metres, got shape {tuple(d.shape)}")
        d = torch.nan_to_num(d, nan=0.0, posinf=self.depth_max, neginf=0.0)
        d = ((d.clamp(self.depth_min, self.depth_max) - self.depth_min) / (self.depth_max - self.depth_min))
        d = torch.where(torch.as_tensor(depth_m, device=self.device) > 0, d, torch.zeros_like(d))  # invalid reads as 0, as Habitat's
        d = F.interpolate(d[None, None], size=(DEPTH_SIZE, DEPTH_SIZE), mode="area")
        return d.permute(0, 2, 3, 1)

    @torch.no_grad()
    def act(self, depth_m: Any, rho: float, theta: float) -> Action:
        goal = torch.tensor([[float(rho), float(theta)]], dtype=torch.float32, device=self.device)
        logits, self.state = self.policy(self._depth(depth_m), goal, self.state, self.prev_action, self.masks)
        action = int(torch.argmax(logits, -1).item())
        self.prev_action = torch.tensor([[action]], dtype=torch.long, device=self.device)
        self.masks = torch.ones(1, 1, dtype=torch.bool, device=self.device)
        return Action(action)


def convert_to_state_dict(path: str | Path, out: str | Path) -> Path:
    """Write the policy tensors of a checkpoint as a plain state dict (loadable with ``weights_only=True``)."""
    sd = read_checkpoint(path)
    buf = io.BytesIO()
    torch.save(sd, buf)
    out = Path(out)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_bytes(buf.getvalue())
    tmp.replace(out)
    return out


__all__ = ["PointNavController", "PointNavPolicy", "convert_to_state_dict", "load_pointnav", "read_checkpoint"]
