"""Tiny random-initialised models, built in memory (no downloads), for the perception tests.

Each builder uses the real transformers architecture at a toy width; only the sizes are ours.
"""

from __future__ import annotations

import numpy as np
import pytest

from aecnav_cli.kinds import CameraIntrinsics, Observation

WORDS = (
    "[PAD] [UNK] [BOS] [EOS] this is a photo of seems like there ahead chair sofa bench stool bed table "
    "tv monitor plant toilet sink a an the coffee machine printer trash can"
).split()


def word_tokenizer(pad_side: str = "right"):
    """A PreTrainedTokenizerFast over a fixed word list, built in memory (id = position in WORDS)."""
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    tok = Tokenizer(models.WordLevel({w: i for i, w in enumerate(WORDS)}, unk_token="[UNK]"))
    tok.pre_tokenizer = pre_tokenizers.Whitespace()
    fast = PreTrainedTokenizerFast(
        tokenizer_object=tok, pad_token="[PAD]", unk_token="[UNK]", bos_token="[BOS]", eos_token="[EOS]"
    )
    fast.padding_side = pad_side
    return fast


def observation(h: int = 48, w: int = 64, seed: int = 0) -> Observation:
    """A random RGB-D frame at (h, w); the image has a bright square so masks have structure."""
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 255, size=(h, w, 3), dtype=np.uint8)
    rgb[h // 4 : h // 2, w // 4 : w // 2] = 250
    depth = np.full((h, w), 2.0, np.float32)
    return Observation(rgb=rgb, depth_m=depth, camera=CameraIntrinsics.from_hfov(w, h, 79.0), pose_world_from_cam=np.eye(4))


def tiny_sam3(seed: int = 0, image_size: int = 56):
    """transformers Sam3Model at width 32, one layer per stage, 5 queries (random weights)."""
    torch = pytest.importorskip("torch")
    transformers = pytest.importorskip("transformers")
    if not hasattr(transformers, "Sam3Model"):
        pytest.skip(f"transformers {transformers.__version__} has no Sam3Model (the sam3 extra needs >= 5.4)")
    from transformers import Sam3Config, Sam3Model, Sam3ViTConfig

    cfg = Sam3Config(
        vision_config=dict(
            backbone_config=Sam3ViTConfig(
                hidden_size=32, intermediate_size=64, num_hidden_layers=2, num_attention_heads=4,
                image_size=image_size, patch_size=14, window_size=2, global_attn_indexes=[1],
            ),
            fpn_hidden_size=32,
            scale_factors=[4.0, 2.0, 1.0, 0.5],
        ),
        text_config=dict(
            vocab_size=len(WORDS), hidden_size=32, intermediate_size=64, projection_dim=32, num_hidden_layers=1,
            num_attention_heads=4, max_position_embeddings=32, bos_token_id=2, eos_token_id=3, pad_token_id=0,
        ),
        geometry_encoder_config=dict(hidden_size=32, num_layers=1, num_attention_heads=4, intermediate_size=64),
        detr_encoder_config=dict(hidden_size=32, num_layers=1, num_attention_heads=4, intermediate_size=64),
        detr_decoder_config=dict(hidden_size=32, num_layers=1, num_queries=5, num_attention_heads=4, intermediate_size=64),
        mask_decoder_config=dict(hidden_size=32, num_upsampling_stages=3, num_attention_heads=4),
    )
    torch.manual_seed(seed)
    return Sam3Model(cfg).eval()


def tiny_siglip(seed: int = 0, image_size: int = 32, patch_size: int = 8):
    """transformers SiglipModel (the class SigLIP2 FixRes checkpoints load as), width 32."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("transformers")
    from transformers import SiglipConfig, SiglipModel

    cfg = SiglipConfig(
        text_config=dict(vocab_size=len(WORDS), hidden_size=32, num_hidden_layers=2, num_attention_heads=4,
                         intermediate_size=37, max_position_embeddings=64, projection_size=32),
        vision_config=dict(image_size=image_size, patch_size=patch_size, hidden_size=32, num_hidden_layers=2,
                           num_attention_heads=4, intermediate_size=37),
    )
    torch.manual_seed(seed)
    return SiglipModel(cfg).eval()


def tiny_blip2_retrieval(seed: int = 0):
    """transformers Blip2ForImageTextRetrieval: 30 px images, width 32, 4 query tokens, 16-d ITC space."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("transformers")
    from transformers import Blip2Config, Blip2ForImageTextRetrieval

    cfg = Blip2Config(
        vision_config=dict(image_size=30, patch_size=2, hidden_size=32, num_hidden_layers=2, num_attention_heads=4,
                           intermediate_size=37),
        qformer_config=dict(vocab_size=len(WORDS), hidden_size=32, num_hidden_layers=2, num_attention_heads=4,
                            intermediate_size=37, encoder_hidden_size=32, max_position_embeddings=64,
                            use_qformer_text_input=True),  # as in Salesforce/blip2-itm-vit-g
        num_query_tokens=4,
        image_text_hidden_size=16,
    )
    torch.manual_seed(seed)
    model = Blip2ForImageTextRetrieval(cfg).eval()
    with torch.no_grad():
        # post_init zeroes the query tokens and makes the toy ViT's output almost image-independent;
        # wider random weights give image-dependent embeddings, which the tests need.
        model.query_tokens.normal_()
        for name, p in model.vision_model.named_parameters():
            if p.ndim > 1 or "embedding" in name:
                p.normal_(0.0, 0.3)
    return model


def tiny_grounding_dino(tmp_dir: str, seed: int = 0):
    """(GroundingDinoForObjectDetection, GroundingDinoProcessor): Swin of width 8, d_model 32, 10 queries,
    a BERT word-piece tokenizer over a small vocabulary written to ``tmp_dir``; 128 px images."""
    torch = pytest.importorskip("torch")
    pytest.importorskip("transformers")
    import os

    from transformers import (BertConfig, BertTokenizerFast, GroundingDinoConfig, GroundingDinoForObjectDetection,
                              GroundingDinoImageProcessor, GroundingDinoProcessor, SwinConfig)

    vocab = "[PAD] [UNK] [CLS] [SEP] [MASK] . chair sofa bench ottoman coffee machine kettle".split()
    path = os.path.join(tmp_dir, "vocab.txt")
    with open(path, "w") as f:
        f.write("\n".join(vocab))
    try:
        image_processor = GroundingDinoImageProcessor(size={"shortest_edge": 128, "longest_edge": 128})
    except ImportError as exc:  # older transformers (5.4) build it on torchvision, which the baselines extra installs
        pytest.skip(f"transformers {__import__('transformers').__version__}'s GroundingDinoImageProcessor needs torchvision: {exc}")
    processor = GroundingDinoProcessor(image_processor=image_processor, tokenizer=BertTokenizerFast(path))
    cfg = GroundingDinoConfig(
        backbone_config=SwinConfig(image_size=128, patch_size=4, embed_dim=8, depths=[1, 1, 1, 1], num_heads=[1, 1, 1, 1],
                                   window_size=2, out_features=["stage2", "stage3", "stage4"]),
        text_config=BertConfig(vocab_size=len(vocab), hidden_size=32, num_hidden_layers=1, num_attention_heads=2,
                               intermediate_size=37, max_position_embeddings=64),
        d_model=32, num_queries=10, encoder_layers=1, decoder_layers=2, encoder_ffn_dim=32, decoder_ffn_dim=32,
        encoder_attention_heads=2, decoder_attention_heads=2, encoder_n_points=2, decoder_n_points=2, max_text_len=32,
    )
    torch.manual_seed(seed)
    return GroundingDinoForObjectDetection(cfg).eval(), processor
