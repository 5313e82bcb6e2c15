"""The GPU parts of benchmarks/perception.py: the --smoke run, real weights from --weights DIR, and
the whole per-step split of the paper's Table VII (sensing, perception, mapping, planning, scheduling).

``--weights DIR`` is a folder of the libraries' own caches, filled once online (docs/perception.md):

    DIR/hf/       an HF_HOME: facebook/sam3, google/siglip2-giant-opt-patch16-384, google/siglip2-base-patch16-224,
                  Salesforce/blip2-itm-vit-g, IDEA-Research/grounding-dino-tiny
    DIR/torch/    a TORCH_HOME: torch.hub's NVlabs_RADIO_main/ and checkpoints/c-radio_v4-so400m_half.pth.tar
    DIR/mobile_sam.pt   MobileSAM weights (the baseline pair)

It is read offline (HF_HUB_OFFLINE=1): nothing is downloaded.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from aecnav_cli.errors import BackendUnavailable

PAPER_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "paper" / "hm3d_v2.yaml"


def use_weights_dir(weights: Path) -> str | None:
    """Point the Hugging Face and torch.hub caches at ``weights`` (offline); None, or the one line
    that says why there is nothing to load there."""
    hf, hub = weights / "hf", weights / "torch"
    if not weights.is_dir():
        return f"no weights: {weights} is not a folder (expected {weights}/hf, an HF_HOME, and {weights}/torch, a TORCH_HOME; docs/perception.md)"
    if not hf.is_dir() and not hub.is_dir():
        return f"no weights under {weights}: neither {hf} (an HF_HOME) nor {hub} (a TORCH_HOME) exists; docs/perception.md says how to fill them"
    os.environ["HF_HOME"] = str(hf)
    os.environ["HF_HUB_OFFLINE"] = "1"
    os.environ["TORCH_HOME"] = str(hub)
    if (weights / "mobile_sam.pt").is_file():
        os.environ.setdefault("MOBILE_SAM_CHECKPOINT", str(weights / "mobile_sam.pt"))
    return None


def paper_settings(device: str) -> tuple[Any, Any, Any]:
    """(encoder settings, detector settings, nav) of configs/paper/hm3d_v2.yaml, on ``device``."""
    from aecnav_cli.config import load_config

    cfg = load_config(PAPER_CONFIG)
    return (cfg.encoder.settings.model_copy(update={"device": device}),
            cfg.detector.settings.model_copy(update={"device": device}), cfg.nav)


def real_paper_pair(device: str) -> tuple[Any, Any]:
    """C-RADIOv4 + SAM3 with the paper's settings on real weights (BackendUnavailable when absent)."""
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    enc_s, det_s, _ = paper_settings(device)
    return RadioEncoder(enc_s), Sam3Detector(det_s)


def tiny_paper_pair(device: str) -> tuple[Any, Any]:
    """The paper's settings (672 px, the SAM3 trunk grid 72 x 72) on tiny random models: a 2-layer,
    64-wide RADIO proxy and a 32-wide SAM3 whose trunk is 1008 px / 14 (so the neck gets 72 x 72)."""
    from transformers import Sam3Config, Sam3Model, Sam3ViTConfig

    from aecnav_plugins.detectors.sam3.detector import Sam3Detector
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    from benchmarks.perception import RadioCostProxy, _clip_tokenizer_standin

    enc_s, det_s, _ = paper_settings(device)
    torch.manual_seed(0)
    radio = RadioCostProxy(2, enc_s.resolution, width=64, heads=4, mlp=128, text_dim=32, sam3_dim=32)
    vit = Sam3ViTConfig(hidden_size=32, intermediate_size=64, num_hidden_layers=2, num_attention_heads=4, image_size=1008,
                        patch_size=14, window_size=8, global_attn_indexes=[1])
    cfg = Sam3Config(
        vision_config=dict(backbone_config=vit, fpn_hidden_size=32, scale_factors=[4.0, 2.0, 1.0, 0.5]),
        text_config=dict(vocab_size=64, hidden_size=32, intermediate_size=64, projection_dim=32, num_hidden_layers=1,
                         num_attention_heads=4, max_position_embeddings=32, bos_token_id=2, eos_token_id=3, pad_token_id=0),
        geometry_encoder_config=dict(hidden_size=32, num_layers=1, num_attention_heads=4, intermediate_size=64),
        detr_encoder_config=dict(hidden_size=32, num_layers=1, num_attention_heads=4, intermediate_size=64),
        detr_decoder_config=dict(hidden_size=32, num_layers=1, num_queries=5, num_attention_heads=4, intermediate_size=64),
        mask_decoder_config=dict(hidden_size=32, num_upsampling_stages=3, num_attention_heads=4),
    )
    det = Sam3Detector(det_s.model_copy(update={"min_score": 0.0}), model=Sam3Model(cfg).eval(), tokenizer=_clip_tokenizer_standin())
    return RadioEncoder(enc_s, model=radio), det


def smoke(device: str, frames: int = 3) -> dict[str, Any]:
    """Run the paper's pair (tiny random weights) on ``frames`` frames on ``device`` and check what a
    first GPU must show: finite scores on the 42 x 42 grid, SAM3's neck fed 72 x 72 on the device,
    masks at the frame's size, and one short episode through the runner (the Table VII split).

    Returns ``{"ok": bool, "checks": {name: bool}, "table_vii_ms": {...}}``.
    """
    from aecnav_cli.nav.params import GateConfig
    from aecnav_cli.nav.perception import Gate

    from benchmarks.perception import frame

    enc, det = tiny_paper_pair(device)
    seen: list[tuple] = []
    det.model.vision_encoder.neck.register_forward_pre_hook(lambda m, a: seen.append((tuple(a[0].shape), a[0].device.type)))
    enc.reset("chair", ["sofa", "bench", "stool"], seed=0)
    det.reset("chair", ["sofa", "bench", "stool"], seed=0)
    gate, rng = Gate(GateConfig()), np.random.default_rng(0)
    checks = {"patch grid 42 x 42": True, "scores finite": True, "masks at frame size": True}
    for _ in range(frames):
        obs = frame(rng)
        f = enc.encode(obs)
        gate.is_open(f)
        dets = det.detect(obs, f)  # on every frame: the gate of a random model means nothing
        checks["patch grid 42 x 42"] &= f.patch_scores.shape == (42, 42)
        checks["scores finite"] &= bool(np.isfinite(f.patch_scores).all() and np.isfinite(f.scene_score))
        checks["masks at frame size"] &= all(d.mask.shape == obs.rgb.shape[:2] for d in dets)
    want = torch.device(device).type
    checks["sam3 neck fed 72 x 72 on the device"] = bool(seen) and all(s == (1, 32, 72, 72) and d == want for s, d in seen)
    split = table_vii(enc, det, steps=frames)
    checks["episode ran (Table VII split)"] = split.get("steps", 0) > 0
    return {"ok": all(checks.values()), "checks": checks, "table_vii_ms": split}


def table_vii(enc: Any, det: Any, steps: int = 30, width: int = 640, height: int = 480) -> dict[str, Any]:
    """The whole per-step split (paper Table VII) of one procedural-world episode of at most ``steps``
    steps, the agent using ``enc`` and ``det``: median ms of each stage, and the number of steps."""
    from aecnav_cli.episode.runner import STAGES, EpisodeRunner
    from aecnav_cli.config import build_config

    _, _, nav = paper_settings("cpu")
    data = {"sim": {"type": "procedural", "num_scenes": 1, "episodes_per_scene": 1, "width": width, "height": height},
            "encoder": {"type": "oracle"}, "detector": {"type": "oracle"},
            "nav": {**nav.model_dump(mode="json"), "control": {**nav.control.model_dump(mode="json"), "max_steps": steps}},
            "run": {"seed": 0}}
    cfg = build_config(data)
    with EpisodeRunner(cfg, shared={"encoder": enc, "detector": det}) as runner:
        result = runner.run(runner.episodes()[0])
    stage = result.get("stage_ms") or {}
    out = {name: round(float(stage[name]["median"]), 2) for name in STAGES if name in stage}
    out["total"] = round(sum(out.values()), 2)
    out["steps"] = int(stage.get("steps", 0))
    if result.get("error"):
        out["error"] = str(result["error"])[:200]
    return out


def real_pairs_or_line(device: str) -> tuple[list[tuple[str, Any, Any]], list[str]]:
    """The pairs whose real weights load (name, encoder, detector), and one line per pair that did not."""
    pairs, missing = [], []
    try:
        enc, det = real_paper_pair(device)
        pairs.append(("radio-sam3", enc, det))
    except BackendUnavailable as exc:
        missing.append(f"radio-sam3: {str(exc).splitlines()[0][:200]}")
    return pairs, missing
