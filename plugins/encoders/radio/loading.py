"""Loading C-RADIOv4 through torch.hub or Hugging Face, with one-line errors (imports torch)."""

from __future__ import annotations

import os
from typing import Any

import torch

from aecnav_cli.errors import BackendUnavailable
from aecnav_cli.trust import require_trust
from aecnav_plugins._perception_common import hf_offline, load_pretrained, one_line
from aecnav_plugins.encoders.radio import RadioSettings

BACKEND = "encoder c-radio-v4"


def _how(s: RadioSettings) -> str:
    return (
        f"run once online (torch.hub caches the NVlabs/RADIO code under {torch.hub.get_dir()} and the checkpoint "
        f"c-radio_v4-so400m_half.pth.tar from https://huggingface.co/nvidia/C-RADIOv4-SO400M; the siglip2-g adaptor "
        f"also fetches {s.text_model_id}), or clone https://github.com/NVlabs/RADIO and set "
        f"encoder.hub_repo=<clone> and encoder.version=<local .pth.tar>"
    )


def _hub_cached(repo: str) -> bool:
    """Whether torch.hub has ``owner/name`` in its cache (any branch)."""
    owner_name = repo.split(":")[0].replace("/", "_")
    hub_dir = torch.hub.get_dir()
    return os.path.isdir(hub_dir) and any(d.startswith(owner_name + "_") for d in os.listdir(hub_dir))


def load_radio(s: RadioSettings) -> Any:
    """The RADIO model with the language (and SAM3) adaptors, on CPU, eval mode.

    Raises:
        BackendUnavailable: code, checkpoint or a package is missing; the message says how to get it.
    """
    adaptors = [s.language_adaptor] + ([s.sam3_adaptor] if s.sam3_adaptor else [])
    weights = f"C-RADIOv4 '{s.version}' (code {s.hub_repo})"
    if s.source == "huggingface":
        require_trust(s, BACKEND, s.remote_code())
        from transformers import AutoConfig, AutoModel

        pin = {"revision": s.revision} if s.revision else {}
        cfg = load_pretrained(AutoConfig.from_pretrained, s.hf_repo, backend=BACKEND, weights=f"C-RADIOv4 ({s.hf_repo})",
                              how=f"run once online or `hf download {s.hf_repo}`", trust_remote_code=True, **pin)
        cfg.adaptor_names = adaptors
        model = load_pretrained(AutoModel.from_pretrained, s.hf_repo, backend=BACKEND, weights=f"C-RADIOv4 ({s.hf_repo})",
                                how=f"run once online or `hf download {s.hf_repo}`", trust_remote_code=True, config=cfg, **pin)
        return model.eval()
    local = os.path.isdir(s.hub_repo)
    if not local and hf_offline() and not _hub_cached(s.hub_repo):
        raise BackendUnavailable(
            f"{BACKEND}: weights {weights} not available (HF_HUB_OFFLINE is set and torch.hub has no cached copy). To get them: {_how(s)}"
        )
    if os.path.sep in s.version and not os.path.isfile(s.version):
        raise BackendUnavailable(f"{BACKEND}: checkpoint file {s.version} does not exist. To get it: {_how(s)}")
    repo = s.hub_repo if local or not s.revision or ":" in s.hub_repo else f"{s.hub_repo}:{s.revision}"
    require_trust(s, BACKEND, s.remote_code())
    try:
        model = torch.hub.load(
            repo, "radio_model", source="local" if local else "github", version=s.version,
            progress=True, adaptor_names=adaptors,
            # the repo is the one the config names; 'check' (torch's default) would prompt on stdin
            **({} if local else {"skip_validation": True, "trust_repo": True}),
        )
    except ImportError as exc:  # hubconf imports timm and einops (and transformers for siglip2-g)
        raise BackendUnavailable(
            f"{BACKEND} needs the package '{getattr(exc, 'name', None) or exc}' for the RADIO code: pip install 'aecnav[radio]'"
        ) from exc
    except Exception as exc:  # torch.hub raises RuntimeError/URLError/HTTPError/ValueError for missing code or weights
        raise BackendUnavailable(f"{BACKEND}: weights {weights} not available ({one_line(exc, 160)}). To get them: {_how(s)}") from exc
    return model.eval()


def load_text_tower(s: RadioSettings, device: torch.device) -> tuple[Any, Any]:
    """(text_fn, tokenizer) of ``s.text_model_id`` for checkpoints whose adaptor has no text tower."""
    from transformers import AutoModel, AutoTokenizer

    how = f"run once online or `hf download {s.text_model_id}`"
    model = load_pretrained(AutoModel.from_pretrained, s.text_model_id, backend=BACKEND, weights=f"SigLIP2 text tower ({s.text_model_id})", how=how)
    tokenizer = load_pretrained(AutoTokenizer.from_pretrained, s.text_model_id, backend=BACKEND, weights=f"SigLIP2 tokenizer ({s.text_model_id})", how=how)
    text_model = model.text_model.to(device).eval()  # the vision tower is dropped, as RADIO's adaptor does
    del model
    return text_model, tokenizer
