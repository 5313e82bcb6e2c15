"""Per-step perception latency of each real backend pair: encode, gate, detect (paper Table III).

    python benchmarks/perception.py                    # CPU: reduced random-weight architectures
    python benchmarks/perception.py --device cuda      # GPU: real weights when present, else full-size random
    python benchmarks/perception.py --pairs radio-sam3,siglip2-sam3 --frames 20     # pairs: radio-sam3, siglip2-sam3, blip2-yolo-mobilesam
    python benchmarks/perception.py --device cuda --weights DIR --trust-remote-code  # real weights only, + Table VII split
    python benchmarks/perception.py --device cuda --smoke      # the paper's config, tiny random weights: do the GPU paths run?

``--device cuda`` where there is no GPU prints one line and exits 0; so does ``--weights DIR`` when
nothing loads from DIR (layout in benchmarks/_perception_gpu.py and docs/perception.md).

Each pair is built with real weights when they load (``BackendUnavailable`` otherwise); without
them it uses the real architecture with random weights, at full size on CUDA and reduced on CPU
(the "model" column says which). C-RADIOv4's code is not on PyPI, so without the hub cache its
backbone is a stand-in of the same cost: a SigLIP ViT with SO400M's dims (width 1152, 27 layers,
16 heads, patch 16) plus RADIO's adaptor heads and output structure. Random weights make the gate's
decisions meaningless, so detect is timed on every frame and the per-step figure applies a skip
rate: the paper's 62.5 % (tau_gate 0.08) for the gated C-RADIO row, 0 for the others.

Prints a table of medians (ms) and ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from torch import nn

from aecnav_cli.errors import BackendUnavailable
from aecnav_cli.kinds import CameraIntrinsics, Observation
from aecnav_cli.nav.params import GateConfig
from aecnav_cli.nav.perception import Gate

PAPER_S_PER_STEP = {"BLIP-2 + YOLOv7 + MobileSAM": 0.402, "C-RADIO (no gate)": 0.248, "C-RADIO + gate 0.08": 0.178}
PAPER_SKIP = 0.625


# ----------------------------------------------------------------------------- random architectures


class _Out(tuple):
    """RADIO's RadioOutput: (summary, features) with attribute access and ``.to()``."""

    summary = property(lambda self: self[0])
    features = property(lambda self: self[1])

    def to(self, *a, **k):
        return _Out((self[0].to(*a, **k), self[1].to(*a, **k)))


class _Adaptor(nn.Module):
    def __init__(self, d_in: int, d_out: int, head_idx: int, vocab: int = 0):
        super().__init__()
        self.head_idx = head_idx
        self.head_mlp = nn.Sequential(nn.Linear(d_in, d_in), nn.GELU(), nn.Linear(d_in, d_out))
        self.feat_mlp = nn.Sequential(nn.Linear(d_in, d_in), nn.GELU(), nn.Linear(d_in, d_out))
        self.words = nn.EmbeddingBag(vocab, d_out) if vocab else None

    def tokenizer(self, texts: list[str]):
        from transformers import BatchEncoding

        return BatchEncoding({"input_ids": torch.tensor([[hash(w) % 1000 for w in t.split()][:8] + [0] * (8 - min(8, len(t.split()))) for t in texts])})

    def encode_text(self, tokens, normalize: bool = False):
        return self.words(tokens["input_ids"].to(self.words.weight.device))

    def forward(self, inp):
        return _Out((self.head_mlp(inp.summary), self.feat_mlp(inp.features)))


class RadioCostProxy(nn.Module):
    """RADIO's interface over a SigLIP ViT with SO400M dims (random weights); see the module docstring."""

    patch_size = 16
    min_resolution_step = 16

    def __init__(self, layers: int, image_size: int, width: int = 1152, heads: int = 16, mlp: int = 4304,
                 text_dim: int = 1536, sam3_dim: int = 1024):
        super().__init__()
        from transformers import SiglipVisionConfig, SiglipVisionModel

        cfg = SiglipVisionConfig(hidden_size=width, intermediate_size=mlp, num_hidden_layers=layers, num_attention_heads=heads,
                                 patch_size=16, image_size=image_size, vision_use_head=False)
        self.vit = SiglipVisionModel(cfg)  # (transformers 5 flattened the vision_model wrapper)
        self.adaptors = nn.ModuleDict({"siglip2-g": _Adaptor(width, text_dim, 0, vocab=1000), "sam3": _Adaptor(width, sam3_dim, 1)})
        self.feature_normalizer = nn.Identity()  # RADIO's PHI-S normaliser; the encoder hooks its input

    def forward(self, x):
        from collections import namedtuple

        tokens = self.vit(pixel_values=x * 2 - 1).last_hidden_state
        all_summary = tokens.mean(1, keepdim=True).expand(-1, 2, -1)
        tokens = self.feature_normalizer(tokens)
        out = {"backbone": _Out((all_summary.flatten(1), tokens)).to(torch.float32)}
        inp_t = namedtuple("AdaptorInput", "images summary features")
        for name, a in self.adaptors.items():
            out[name] = a(inp_t(x, all_summary[:, a.head_idx].float(), tokens)).to(torch.float32)
        return out


def _sam3_random(full: bool, vit_layers: int | None = None, image_size: int = 1008):
    from transformers import Sam3Config, Sam3Model

    cfg = Sam3Config()
    cfg.vision_config.backbone_config.image_size = image_size  # the ViT's RoPE tables are sized for it
    if not full:  # the ViT never runs on the RADIO path; a 1-layer ViT saves 3 GB of memory
        cfg.vision_config.backbone_config.num_hidden_layers = vit_layers or 1
        cfg.vision_config.backbone_config.global_attn_indexes = [0]
    return Sam3Model(cfg).eval()


def _clip_tokenizer_standin():
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    words = {w: i for i, w in enumerate("[PAD] [UNK] chair sofa bench stool bed table this is a photo of".split())}
    tok = Tokenizer(models.WordLevel(words, unk_token="[UNK]"))
    tok.pre_tokenizer = pre_tokenizers.Whitespace()
    return PreTrainedTokenizerFast(tokenizer_object=tok, pad_token="[PAD]", unk_token="[UNK]")


# ----------------------------------------------------------------------------- pairs


def _try_real(build: Callable[[], Any]) -> Any | None:
    try:
        return build()
    except BackendUnavailable as exc:
        print(f"  real weights unavailable: {str(exc)[:110]}...", file=sys.stderr)
        return None


def build_pair(name: str, device: str, full: bool, real_only: bool = False) -> tuple[Any, Any, str]:
    """(encoder, detector, model description) for one pair; ``real_only``: real weights or
    BackendUnavailable (``--weights``), never random ones."""
    if real_only:
        return _real_pair(name, device)
    from aecnav_plugins.detectors.sam3 import Sam3Settings
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector

    if name == "radio-sam3":
        from aecnav_plugins.encoders.radio import RadioSettings
        from aecnav_plugins.encoders.radio.encoder import RadioEncoder

        enc = _try_real(lambda: RadioEncoder(RadioSettings(device=device)))
        det = _try_real(lambda: Sam3Detector(Sam3Settings(device=device)))
        what = "real C-RADIOv4 + SAM3" if enc and det else ""
        if enc is None:
            layers, res = (27, 672) if full else (4, 336)
            enc = RadioEncoder(RadioSettings(device=device, resolution=res), model=RadioCostProxy(layers, res))
            what = f"RADIO cost proxy ViT-1152x{layers} @{res}px"
        if det is None:
            det = Sam3Detector(Sam3Settings(device=device), model=_sam3_random(full), tokenizer=_clip_tokenizer_standin())
            what += " + SAM3 random (full neck/DETR/mask decoder" + (", full ViT)" if full else ", ViT unused)")
        return enc, det, what
    if name == "siglip2-sam3":
        from transformers import SiglipConfig, SiglipModel

        from aecnav_plugins.encoders.siglip2 import Siglip2Settings
        from aecnav_plugins.encoders.siglip2.encoder import Siglip2Encoder

        enc = _try_real(lambda: Siglip2Encoder(Siglip2Settings(device=device)))
        what = "real SigLIP2-base"
        if enc is None:
            cfg = SiglipConfig(text_config=dict(vocab_size=32000, max_position_embeddings=64),
                               vision_config=dict(image_size=224, patch_size=16))
            enc = Siglip2Encoder(Siglip2Settings(device=device), model=SiglipModel(cfg), tokenizer=_clip_tokenizer_standin())
            what = "SigLIP2-base dims, random"
        det = _try_real(lambda: Sam3Detector(Sam3Settings(device=device)))
        if det is None:
            vit_layers = 32 if full else 4
            det = Sam3Detector(Sam3Settings(device=device, resolution=1008 if full else 336),
                               model=_sam3_random(True) if full else _sam3_random(False, vit_layers, 336), tokenizer=_clip_tokenizer_standin())
            what += f" + SAM3 random (ViT {vit_layers} layers @{1008 if full else 336}px)"
        return enc, det, what
    if name == "blip2-yolo-mobilesam":
        from transformers import Blip2Config, Blip2ForImageTextRetrieval

        from aecnav_plugins.detectors.yolo_mobilesam import YoloMobileSamSettings
        from aecnav_plugins.detectors.yolo_mobilesam.boxes import GroundingDinoBoxes
        from aecnav_plugins.detectors.yolo_mobilesam.detector import YoloMobileSamDetector
        from aecnav_plugins.encoders.blip2 import Blip2Settings
        from aecnav_plugins.encoders.blip2.encoder import Blip2Encoder

        enc = _try_real(lambda: Blip2Encoder(Blip2Settings(device=device)))
        what = "real BLIP-2 ITM"
        if enc is None:
            layers = 39 if full else 6
            cfg = Blip2Config(vision_config=dict(hidden_size=1408, intermediate_size=6144, num_hidden_layers=layers, num_attention_heads=16,
                                                 image_size=224, patch_size=14),
                              qformer_config=dict(use_qformer_text_input=True, encoder_hidden_size=1408), num_query_tokens=32,
                              image_text_hidden_size=256)
            enc = Blip2Encoder(Blip2Settings(device=device), model=Blip2ForImageTextRetrieval(cfg), tokenizer=_clip_tokenizer_standin())
            what = f"BLIP-2 random (EVA-g {layers}/39 layers)"
        dev = torch.device("cuda" if device == "auto" and torch.cuda.is_available() else ("cpu" if device == "auto" else device))
        gd = None
        try:
            gd = GroundingDinoBoxes("IDEA-Research/grounding-dino-tiny", dev, 0.35, 0.25)
        except BackendUnavailable:
            from transformers import GroundingDinoConfig, GroundingDinoForObjectDetection, GroundingDinoImageProcessor

            class _Proc:  # the real image processor; a stand-in text side (random model: phrases are meaningless)
                def __init__(self):
                    self.ip = GroundingDinoImageProcessor() if full else GroundingDinoImageProcessor(size={"shortest_edge": 480, "longest_edge": 640})
                    self.tok = _clip_tokenizer_standin()

                def __call__(self, images, text, return_tensors):
                    from transformers import BatchFeature

                    enc = self.tok([text], return_tensors="pt")
                    return BatchFeature({**self.ip(images, return_tensors="pt"), "input_ids": enc["input_ids"],
                                         "attention_mask": enc["attention_mask"], "token_type_ids": torch.zeros_like(enc["input_ids"])})

                def post_process_grounded_object_detection(self, out, ids, threshold, text_threshold, target_sizes):
                    h, w = target_sizes[0]
                    s, k = out.logits.sigmoid().amax(-1)[0].topk(5)
                    return [{"scores": s, "boxes": out.pred_boxes[0, k] * torch.tensor([w, h, w, h], device=s.device), "text_labels": ["chair"] * 5}]

            gd = GroundingDinoBoxes("random", dev, 0.35, 0.25, model=GroundingDinoForObjectDetection(GroundingDinoConfig()), processor=_Proc())
            what += " + GroundingDINO Swin-T random"
        try:
            det = YoloMobileSamDetector(YoloMobileSamSettings(device=device, allow_random_weights=True, non_coco_threshold=0.0), gdino=gd)
            what += " + MobileSAM vit_t (random)"
        except BackendUnavailable as exc:
            print(f"  yolo-mobilesam unavailable: {exc}", file=sys.stderr)
            det = None
        return enc, det, what
    raise ValueError(f"unknown pair {name!r}; choose from radio-sam3, siglip2-sam3, blip2-yolo-mobilesam")


def _real_pair(name: str, device: str) -> tuple[Any, Any, str]:
    from aecnav_cli.trust import RemoteCodeRefused

    try:
        if name == "radio-sam3":
            from benchmarks._perception_gpu import real_paper_pair

            enc, det = real_paper_pair(device)
            return enc, det, "real C-RADIOv4 + SAM3 (configs/paper/hm3d_v2.yaml settings)"
        if name == "siglip2-sam3":
            from aecnav_plugins.detectors.sam3 import Sam3Settings
            from aecnav_plugins.detectors.sam3.detector import Sam3Detector
            from aecnav_plugins.encoders.siglip2 import Siglip2Settings
            from aecnav_plugins.encoders.siglip2.encoder import Siglip2Encoder

            return Siglip2Encoder(Siglip2Settings(device=device)), Sam3Detector(Sam3Settings(device=device)), "real SigLIP2-base + SAM3"
        if name == "blip2-yolo-mobilesam":
            from aecnav_plugins.detectors.yolo_mobilesam import YoloMobileSamSettings
            from aecnav_plugins.detectors.yolo_mobilesam.detector import YoloMobileSamDetector
            from aecnav_plugins.encoders.blip2 import Blip2Settings
            from aecnav_plugins.encoders.blip2.encoder import Blip2Encoder

            return (Blip2Encoder(Blip2Settings(device=device)), YoloMobileSamDetector(YoloMobileSamSettings(device=device)),
                    "real BLIP-2 ITM + GroundingDINO-T + MobileSAM")
    except RemoteCodeRefused as exc:
        raise BackendUnavailable(str(exc)) from exc
    raise ValueError(f"unknown pair {name!r}; choose from radio-sam3, siglip2-sam3, blip2-yolo-mobilesam")


def frame(rng: np.random.Generator, h: int = 480, w: int = 640) -> Observation:
    """A 640 x 480 RGB-D frame (Habitat's rig)."""
    rgb = rng.integers(0, 255, size=(h, w, 3), dtype=np.uint8)
    return Observation(rgb=rgb, depth_m=np.full((h, w), 2.0, np.float32), camera=CameraIntrinsics.from_hfov(w, h, 79.0),
                       pose_world_from_cam=np.eye(4))


def _sync(device: str) -> None:
    if torch.cuda.is_available() and device != "cpu":
        torch.cuda.synchronize()


def time_pair(enc: Any, det: Any, frames: int, device: str) -> dict[str, float]:
    """Median ms of encode, gate and detect over ``frames`` frames (after one warm-up)."""
    gate = Gate(GateConfig())
    rng = np.random.default_rng(0)
    enc.reset("chair", ["sofa", "bench", "stool"], seed=0)
    if det is not None:
        det.reset("chair", ["sofa", "bench", "stool"], seed=0)
    ms: dict[str, list[float]] = {"encode": [], "gate": [], "detect": []}
    for i in range(frames + 1):
        obs = frame(rng)
        _sync(device)
        t0 = time.perf_counter()
        feats = enc.encode(obs)
        _sync(device)
        t1 = time.perf_counter()
        gate.is_open(feats)
        t2 = time.perf_counter()
        if det is not None:
            det.detect(obs, feats)  # timed on every frame: random weights make the gate meaningless
        _sync(device)
        t3 = time.perf_counter()
        if i:  # frame 0 warms up
            ms["encode"].append((t1 - t0) * 1e3), ms["gate"].append((t2 - t1) * 1e3), ms["detect"].append((t3 - t2) * 1e3)
    return {k: statistics.median(v) for k, v in ms.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--device", default="auto", help="auto, cpu or cuda (cuda on a machine without one: one line, exit 0)")
    ap.add_argument("--frames", type=int, default=0, help="timed frames per pair (default 20 on CUDA, 3 on CPU)")
    ap.add_argument("--pairs", default="radio-sam3,siglip2-sam3,blip2-yolo-mobilesam")
    ap.add_argument("--full", action="store_true", help="full-size random architectures on CPU too (slow)")
    ap.add_argument("--weights", type=Path, default=None, metavar="DIR",
                    help="real weights only, from DIR/hf (an HF_HOME) and DIR/torch (a TORCH_HOME), offline; "
                         "adds the whole per-step split of Table VII (benchmarks/_perception_gpu.py)")
    ap.add_argument("--trust-remote-code", action="store_true", help="allow C-RADIOv4's torch.hub code (docs/security.md)")
    ap.add_argument("--smoke", action="store_true", help="the paper's config on tiny random weights for a few frames: "
                                                         "do the device code paths run at all (exit 1 if a check fails)")
    ap.add_argument("--table-vii-steps", type=int, default=30, help="with --weights: steps of the Table VII episode")
    args = ap.parse_args(argv)
    if str(Path(__file__).resolve().parents[1]) not in sys.path:  # run as a script: `benchmarks.` must import
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        print(f"perception benchmark: no CUDA GPU here (torch {torch.__version__}, cuda available: False); "
              f"nothing measured (run it on a machine with an NVIDIA GPU, or pass --device cpu)")
        return 0
    if args.trust_remote_code:
        from aecnav_cli.trust import grant

        grant()
    cuda = torch.cuda.is_available() and args.device != "cpu"
    device = "cuda" if cuda else "cpu"
    if args.smoke:
        from benchmarks._perception_gpu import smoke

        with torch.inference_mode():
            result = smoke(device, frames=args.frames or 3)
        failed = [k for k, ok in result["checks"].items() if not ok]
        print(f"perception smoke on {device}: " + ("ok" if result["ok"] else "FAILED " + ", ".join(failed)) +
              f" ({', '.join(result['checks'])}); Table VII split ms {result['table_vii_ms']}")
        print(json.dumps({"benchmark": "perception-smoke", "device": device, **result}))
        return 0 if result["ok"] else 1
    if args.weights is not None:
        from benchmarks._perception_gpu import use_weights_dir

        why = use_weights_dir(args.weights)
        if why:
            print(f"perception benchmark: {why}")
            return 0
    frames = args.frames or (20 if cuda else 3)
    full = cuda or args.full
    torch.manual_seed(0)
    rows, missing, splits = [], [], {}
    for name in args.pairs.split(","):
        print(f"building {name} ...", file=sys.stderr)
        with torch.inference_mode():
            try:
                enc, det, what = build_pair(name, device, full, real_only=args.weights is not None)
            except BackendUnavailable as exc:
                missing.append(f"{name}: {' '.join(str(exc).split())[:200]}")
                continue
            t = time_pair(enc, det, frames, device)
            if args.weights is not None:
                from benchmarks._perception_gpu import table_vii

                splits[name] = table_vii(enc, det, steps=args.table_vii_steps)
        # the C-RADIO pair gives two Table III rows from one measurement: gated (the paper's skip rate) and no gate
        for row_name, skip in ([("radio-sam3 gate 0.08", PAPER_SKIP), ("radio-sam3 no gate", 0.0)] if name == "radio-sam3" else [(name, 0.0)]):
            rows.append({"pair": row_name, "model": what, **{f"{k}_ms": round(v, 2) for k, v in t.items()},
                         "skip_rate": skip, "step_ms": round(t["encode"] + t["gate"] + (1 - skip) * t["detect"], 2)})
        del enc, det
        if cuda:
            torch.cuda.empty_cache()
    if args.weights is not None and not rows:
        print(f"perception benchmark: no real weights load from {args.weights} ({'; '.join(missing)})")
        return 0
    for line in missing:
        print(f"  skipped {line}", file=sys.stderr)
    paper = {"radio-sam3 gate 0.08": "C-RADIO + gate 0.08", "radio-sam3 no gate": "C-RADIO (no gate)", "blip2-yolo-mobilesam": "BLIP-2 + YOLOv7 + MobileSAM"}
    print(f"\ndevice: {torch.cuda.get_device_name() if cuda else 'cpu'} ({torch.get_num_threads()} threads); {frames} frames, medians in ms")
    print(f"{'pair':22} {'encode':>9} {'gate':>7} {'detect':>9} {'skip':>5} {'step':>9} {'paper s/step':>12}  model")
    for r in rows:
        p = PAPER_S_PER_STEP.get(paper.get(r["pair"], ""), None)
        r["paper_step_ms"] = p * 1e3 if p else None
        print(f"{r['pair']:22} {r['encode_ms']:9.1f} {r['gate_ms']:7.3f} {r['detect_ms']:9.1f} {r['skip_rate']:5.3f} "
              f"{r['step_ms']:9.1f} {('%.3f' % p) if p else '-':>12}  {r['model']}")
    if cuda:
        print("paper latencies (Table III) are the whole method per step on the authors' GPU; these rows are perception only")
    for name, split in splits.items():  # the paper's Table VII: 33.9 / 19.2 / 56.3 / 72.2 / 15.8 ms, 197.4 in all (Go2 deployment)
        print(f"Table VII split, {name} (median ms per step, {split.get('steps')} steps): " +
              ", ".join(f"{k} {v}" for k, v in split.items() if k != "steps"))
    print(json.dumps({"benchmark": "perception", "device": device, "frames": frames, "full_size": full, "rows": rows,
                      "real_weights": args.weights is not None, "table_vii_ms": splits, "skipped": missing}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
