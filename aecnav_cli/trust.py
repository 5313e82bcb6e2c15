"""Code that a config names runs only when the user says so (``--trust-remote-code``).

Some backends can only be built by running code that is not part of aecnav: a torch.hub
``hubconf.py`` fetched from GitHub, a Hugging Face repository's modelling code
(``trust_remote_code=True``), a pickled checkpoint that unpickles whole modules, a checkout put on
``sys.path``. A config that names such a source is a program; loading a stranger's config must not
run it. So a backend that needs it asks :func:`require_trust` first, which passes when

- its settings have ``trust_remote_code: true`` (a field the backend declares; the user set it), or
- the command ran with ``--trust-remote-code`` (which sets :data:`TRUST_ENV` for this process and
  its workers, and the field of every section that has one, so that the choice is saved with the
  results).

Imports nothing heavy; plugins call it before importing the code they are about to trust.
"""

from __future__ import annotations

import os
from typing import Any

from aecnav_cli.errors import AecnavError

TRUST_ENV = "AECNAV_TRUST_REMOTE_CODE"
"""Set to 1 by ``--trust-remote-code``; inherited by worker processes."""
FIELD = "trust_remote_code"
"""The settings field by which a backend declares that it may run code its config names."""
_TRUE = {"1", "true", "yes", "on"}


class RemoteCodeRefused(AecnavError):
    """A backend would run code that its config names, and the user has not allowed it."""


def trust_granted(settings: Any = None) -> bool:
    """Whether code named by ``settings`` may run: its own field, or ``--trust-remote-code``."""
    if bool(getattr(settings, FIELD, False)):
        return True
    return os.environ.get(TRUST_ENV, "").strip().lower() in _TRUE


def require_trust(settings: Any, backend: str, what: str) -> None:
    """Raise :class:`RemoteCodeRefused` unless trust is granted.

    Args:
        settings: the backend's settings (read for ``trust_remote_code``).
        backend: how the user selected it, e.g. ``"encoder c-radio-v4"``.
        what: the code that would run, e.g. ``"torch.hub runs hubconf.py of NVlabs/RADIO"``.
    """
    if not trust_granted(settings):
        raise RemoteCodeRefused(
            f"{backend}: {what}, code that is not part of aecnav; if you trust it, rerun with --trust-remote-code "
            f"(or set trust_remote_code: true in that config section); see docs/security.md"
        )


def remote_code(settings: Any) -> str | None:
    """The code a backend's settings would run, as its ``remote_code()`` method describes it (None:
    none, or the backend does not say before it loads; it then asks :func:`require_trust` itself)."""
    describe = getattr(settings, "remote_code", None)
    return describe() if callable(describe) else None


def preflight(cfg: Any) -> None:
    """Raise :class:`RemoteCodeRefused` now, before a link opens or a model loads, when a backend
    section of the RunConfig ``cfg`` would run code that is not trusted (``aecnav robot go2``)."""
    for section in (cfg.world_kind, "encoder", "detector"):
        sec = getattr(cfg, section)
        what = remote_code(sec.settings)
        if what:
            require_trust(sec.settings, f"{section} {sec.type}", what)


def grant(cfg: Any = None, registry: Any = None) -> Any:
    """Apply ``--trust-remote-code``: set :data:`TRUST_ENV` here (and so in the workers) and return
    ``cfg`` with ``trust_remote_code: true`` in every backend section whose settings have the field
    (so the saved config.yaml records the choice). ``cfg`` None only sets the environment."""
    os.environ[TRUST_ENV] = "1"
    if cfg is None:
        return None
    from aecnav_cli.config import apply_overrides

    sets = [f"{section}.{FIELD}=true" for section in (cfg.world_kind, "encoder", "detector")
            if FIELD in type(getattr(cfg, section).settings).model_fields]
    return apply_overrides(cfg, sets, registry) if sets else cfg


def trusted_sections(cfg: Any) -> list[str]:
    """The backend sections of a RunConfig whose ``trust_remote_code`` is true."""
    return [section for section in (cfg.world_kind, "encoder", "detector")
            if getattr(getattr(cfg, section).settings, FIELD, False)]
