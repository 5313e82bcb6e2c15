"""The plugin manager: entry-point loading, lazy factories, isolation of broken plugins.

Every plugin, built-in or third-party, is a module named by an entry point of the group ``aecnav``.
Each entry point is loaded on its own: one that fails to import, or whose hook raises, is recorded
as failed and skipped, and everything else keeps working. Factories are ``"module:attr"`` strings
resolved when a backend is first created, so listing plugins imports nothing heavy.
"""

from __future__ import annotations

import difflib
import importlib
import importlib.util
import os
import sys
import traceback
from dataclasses import dataclass, field
from importlib import metadata
from types import ModuleType
from typing import Any

import pluggy
from pydantic import BaseModel

from aecnav_cli import hookspecs
from aecnav_cli.errors import PluginError
from aecnav_cli.kinds import KINDS
from aecnav_cli.files.safeyaml import short_repr

ENTRY_POINT_GROUP = "aecnav"
LOAD_ENV = "AECNAV_LOAD_PLUGINS"
BUILTIN_DISTRIBUTION = "aecnav"
"""A third-party backend with a built-in's name never displaces the built-in (the default config
keeps working); it stays selectable by its qualified name ``plugin:name``."""


@dataclass
class BackendSpec:
    """One registered backend."""

    kind: str
    name: str
    settings: type[BaseModel]
    factory: str
    description: str
    plugin: str
    distribution: str
    version: str
    requires: tuple[str, ...] = ()
    """Top-level modules the factory needs (checked by ``aecnav plugins`` without importing them)."""
    extra: str = ""
    """The distribution's extra that installs them, for the message."""

    @property
    def qualified(self) -> str:
        """``plugin:name``: selects this backend even when another plugin registers the same name."""
        return f"{self.plugin}:{self.name}"

    def _install_hint(self) -> str:
        if self.extra:
            return f"pip install '{self.distribution}[{self.extra}]'"
        return f"install what plugin '{self.plugin}' ({self.distribution}) documents"

    def missing(self) -> str:
        """Why the backend cannot be built here ('' when it can), checked without importing anything heavy.

        Finds the factory's module and every module of ``requires`` with ``importlib.util.find_spec``,
        which locates a module without running it (it does import the parents of a dotted name).
        """
        module_name = self.factory.partition(":")[0]
        try:
            found = module_name in sys.modules or importlib.util.find_spec(module_name) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            return f"factory module '{module_name}' not found (a mistake in plugin '{self.plugin}')"
        absent = []
        for name in self.requires:
            try:
                if importlib.util.find_spec(name) is None:
                    absent.append(name)
            except (ImportError, ValueError):
                absent.append(name)
        return f"missing {', '.join(absent)}: {self._install_hint()}" if absent else ""

    def resolve(self) -> Any:
        """Import and return the factory (imports the backend's heavy modules)."""
        module_name, _, attr = self.factory.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            missing = exc.name or ""
            if missing and (module_name == missing or module_name.startswith(missing + ".")):
                # the factory's own module does not exist: the registration is wrong, not the environment
                raise PluginError(
                    f"{self.kind} '{self.name}': factory '{self.factory}' names module '{module_name}', which does not "
                    f"exist (no module '{missing}'); a mistake in plugin '{self.plugin}' of {self.distribution}: "
                    f"report it to its authors"
                ) from exc
            raise PluginError(
                f"{self.kind} '{self.name}' needs the package '{missing or exc}', which is missing: {self._install_hint()}"
            ) from exc
        except ImportError as exc:
            raise PluginError(
                f"{self.kind} '{self.name}': importing its factory module '{module_name}' failed ({exc}); "
                f"{self._install_hint()}, or report it to the authors of {self.distribution}"
            ) from exc
        try:
            return getattr(module, attr)
        except AttributeError as exc:
            raise PluginError(f"{self.kind} '{self.name}': factory '{self.factory}' does not exist") from exc


@dataclass
class PluginInfo:
    """One entry point, whether it loaded or not."""

    name: str
    module: str
    distribution: str
    version: str
    status: str = "ok"
    """ok | failed | not loaded (excluded by AECNAV_LOAD_PLUGINS)."""
    error: str | None = None
    backends: list[tuple[str, str]] = field(default_factory=list)


def _check_settings_model(kind: str, name: str, settings: Any) -> None:
    if not (isinstance(settings, type) and issubclass(settings, BaseModel)):
        raise PluginError(f"{kind} '{name}': settings must be a pydantic model class, got {settings!r}")
    if settings.model_config.get("extra") != "forbid":
        raise PluginError(f"{kind} '{name}': settings model {settings.__name__} must set extra='forbid'")
    undocumented = [f for f, info in settings.model_fields.items() if not info.description]
    if undocumented:
        raise PluginError(f"{kind} '{name}': settings fields without a description: {', '.join(undocumented)}")


class Registry:
    """All backends of all loaded plugins, keyed by (kind, name)."""

    def __init__(self) -> None:
        self.pm = pluggy.PluginManager("aecnav")
        self.pm.add_hookspecs(hookspecs)
        self.plugins: list[PluginInfo] = []
        self._backends: dict[tuple[str, str], BackendSpec] = {}
        self._conflicts: dict[tuple[str, str], list[BackendSpec]] = {}
        self._all: dict[tuple[str, str], list[BackendSpec]] = {}

    # -- loading ---------------------------------------------------------------------------

    def load_entry_points(self, only: list[str] | None = None) -> None:
        """Load every entry point of the group; ``only`` (entry-point or distribution names) limits it."""
        for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
            dist = ep.dist.name if ep.dist is not None else "unknown"
            version = ep.dist.version if ep.dist is not None else "unknown"
            info = PluginInfo(name=ep.name, module=ep.value, distribution=dist, version=version)
            self.plugins.append(info)
            if only is not None and ep.name not in only and dist not in only:
                info.status = "not loaded"
                continue
            try:
                module = ep.load()
            except Exception as exc:  # a broken plugin must never break the CLI
                info.status, info.error = "failed", f"{type(exc).__name__}: {exc}"
                continue
            self._register_plugin(module, info)

    def add_module(self, module: ModuleType, name: str, distribution: str = "local", version: str = "0") -> PluginInfo:
        """Register a plugin module directly (tests, notebooks)."""
        info = PluginInfo(name=name, module=module.__name__, distribution=distribution, version=version)
        self.plugins.append(info)
        self._register_plugin(module, info)
        return info

    def _register_plugin(self, module: ModuleType, info: PluginInfo) -> None:
        if self.pm.is_registered(module):
            return
        try:
            self.pm.register(module, name=info.name)
        except Exception as exc:
            info.status, info.error = "failed", f"{type(exc).__name__}: {exc}"
            return
        impls = [i for i in self.pm.hook.register_backends.get_hookimpls() if i.plugin_name == info.name]
        added: list[BackendSpec] = []

        def register(kind: str, name: str, *, settings: type[BaseModel], factory: str, description: str = "",
                     requires: tuple[str, ...] | list[str] = (), extra: str = "") -> None:
            if kind not in KINDS:
                raise PluginError(f"unknown backend kind '{kind}' (kinds: {', '.join(KINDS)})")
            if not isinstance(name, str) or not name or ":" in name or not name.isprintable():
                raise PluginError(f"{kind} {name!r}: a backend name is a non-empty string without ':'")
            if not isinstance(factory, str) or ":" not in factory:
                raise PluginError(f"{kind} '{name}': factory must be a 'module:attr' string, got {factory!r}")
            if any(s.kind == kind and s.name == name for s in added):
                raise PluginError(f"{kind} '{name}' is registered twice by this plugin's own hook, a bug in the plugin: "
                                  f"report it to the authors of {info.distribution}")
            _check_settings_model(kind, name, settings)
            added.append(
                BackendSpec(kind, name, settings, factory, description, info.name, info.distribution, info.version,
                            tuple(requires), extra)
            )

        try:
            for impl in impls:
                impl.function(register=register)
        except Exception as exc:
            info.status = "failed"
            info.error = f"{type(exc).__name__}: {exc}"
            if not isinstance(exc, PluginError):
                info.error += " | " + traceback.format_exc(limit=2).strip().splitlines()[-1]
            self.pm.unregister(module)
            return
        for spec in added:
            self._add(spec)
            info.backends.append((spec.kind, spec.name))

    def _add(self, spec: BackendSpec) -> None:
        key = (spec.kind, spec.name)
        self._all.setdefault(key, []).append(spec)
        specs = self._all[key]
        builtin = [s for s in specs if s.distribution == BUILTIN_DISTRIBUTION]
        self._backends.pop(key, None)
        self._conflicts.pop(key, None)
        if len(specs) == 1 or len(builtin) == 1:
            self._backends[key] = builtin[0] if builtin else spec  # the built-in keeps its name
        else:
            self._conflicts[key] = list(specs)

    # -- lookup ----------------------------------------------------------------------------

    def backends(self, kind: str | None = None) -> list[BackendSpec]:
        """Registered, unambiguous backends, sorted by kind and name."""
        specs = [s for s in self._backends.values() if kind is None or s.kind == kind]
        return sorted(specs, key=lambda s: (KINDS.index(s.kind), s.name))

    def conflicts(self) -> dict[tuple[str, str], list[BackendSpec]]:
        """(kind, name) registered more than once with no built-in among them: the bare name is ambiguous."""
        return dict(self._conflicts)

    def shadowed(self) -> list[BackendSpec]:
        """Third-party backends that share a built-in's name: selectable only as ``plugin:name``."""
        return [s for key, spec in self._backends.items() for s in self._all.get(key, []) if s is not spec]

    def names(self, kind: str) -> list[str]:
        return [s.name for s in self.backends(kind)]

    def get(self, kind: str, name: str, where: str | None = None) -> BackendSpec:
        """The backend ``name`` of ``kind``; a one-line error with a suggestion when there is none."""
        key = (kind, name)
        if key in self._backends:
            return self._backends[key]
        where = where or kind
        if len(name) > 100 or not name.isprintable():
            raise PluginError(f"{where}: {kind} type {short_repr(name, 60)} is not a backend name (see `aecnav plugins`)")
        plugin, sep, bare = name.rpartition(":")
        if sep:
            for spec in self._all.get((kind, bare), []):
                if plugin in (spec.plugin, spec.distribution):
                    return spec
            owners = ", ".join(s.qualified for s in self._all.get((kind, bare), []))
            raise PluginError(f"{where}: no plugin '{plugin}' registers {kind} '{bare}'"
                              + (f"; choose one of: {owners}" if owners else " (see `aecnav plugins`)"))
        if key in self._conflicts:
            specs = self._conflicts[key]
            choose = " or ".join(f"'{where}: {s.qualified}'" for s in specs)
            dists = sorted({s.distribution for s in specs})
            if len(dists) == 1:  # one package, two entry points: its packaging bug, not the user's doing
                raise PluginError(f"{where}: {kind} '{name}' is registered twice by {dists[0]} (plugins "
                                  f"{', '.join(s.plugin for s in specs)}); choose one with {choose}, and report it to its authors")
            owners = " and ".join(f"'{s.distribution}' (plugin {s.plugin})" for s in specs)
            raise PluginError(f"{where}: {kind} '{name}' is registered by both {owners}; choose one with {choose}, "
                              f"or uninstall the one you do not want")
        failed = [p for p in self.plugins if p.status == "failed"]
        hint = suggest(name, self.names(kind))
        msg = f"{where}: unknown {kind} type '{name}'"
        msg += f"; did you mean '{hint}'?" if hint else f" (known: {', '.join(self.names(kind)) or 'none'})"
        if failed and not hint:
            msg += f"; {len(failed)} plugin(s) failed to load, see `aecnav plugins`"
        raise PluginError(msg)

    def create(self, kind: str, backend_config: Any) -> Any:
        """Build the backend a config section names: ``factory(settings)``."""
        spec = self.get(kind, backend_config.type)
        return spec.resolve()(backend_config.settings)

    def versions_used(self, cfg: Any) -> dict[str, dict[str, str]]:
        """The distribution and version behind each backend of a RunConfig, as plain data."""
        out: dict[str, dict[str, str]] = {}
        for section, kind in ((cfg.world_kind, cfg.world_kind), ("encoder", "encoder"), ("detector", "detector")):
            spec = self.get(kind, getattr(cfg, section).type)
            out[section] = {"type": spec.name, "plugin": spec.plugin, "distribution": spec.distribution, "version": spec.version}
        try:
            out["aecnav"] = {"version": metadata.version("aecnav")}
        except metadata.PackageNotFoundError:
            from aecnav_cli import __version__

            out["aecnav"] = {"version": __version__}
        return out


def suggest(name: str, candidates: list[str]) -> str | None:
    """The closest candidate to ``name``, if any is close enough."""
    matches = difflib.get_close_matches(name, candidates, n=1, cutoff=0.5)
    return matches[0] if matches else None


def _only_from_env() -> list[str] | None:
    raw = os.environ.get(LOAD_ENV)
    if raw is None:
        return None
    return [part.strip() for part in raw.split(",") if part.strip()]


_REGISTRY: Registry | None = None


def get_registry(reload: bool = False) -> Registry:
    """The process-wide registry, loading the entry points on first use."""
    global _REGISTRY
    if _REGISTRY is None or reload:
        registry = Registry()
        registry.load_entry_points(_only_from_env())
        _REGISTRY = registry
    return _REGISTRY
