"""Targets by name: what a user types ("Coffee machines", "TV") mapped to a world's category.

One resolver for every command that takes a target (``aecnav run --target``, ``aecnav robot go2
--target``): case, spaces, hyphens, plurals and a few common synonyms are accepted; a name that
matches nothing is a one-line error with the closest category. Imports nothing heavy.

How the CLI learns a world's categories without building the world (a convention, not a hook):
the world's settings model may define a method ``target_categories(self) -> Iterable[str]`` that
names every category a target may name; without one, the settings' ``goal_categories`` field (the
categories its episodes are drawn from) is the list, and a name outside it is still accepted when
the settings validate with it as their only goal category (the world's own validator decides).
A target is applied by setting ``goal_categories`` to that one category, so a world that takes
targets has that field.
"""

from __future__ import annotations

import difflib
import json
import re
from pathlib import Path
from typing import Any, Iterable

from aecnav_cli.errors import ConfigError

SYNONYMS: dict[str, str] = {
    "tv": "tv_monitor",
    "television": "tv_monitor",
    "monitor": "tv_monitor",
    "tv_screen": "tv_monitor",
    "couch": "sofa",
    "potted_plant": "plant",
    "houseplant": "plant",
    "trash": "trash_can",
    "trash_bin": "trash_can",
    "bin": "trash_can",
    "garbage_can": "trash_can",
    "wastebasket": "trash_can",
    "coffee_maker": "coffee_machine",
    "espresso_machine": "coffee_machine",
    "fridge": "refrigerator",
    "bath": "bathtub",
    "tub": "bathtub",
    "water_cooler": "water_dispenser",
}
"""Common names for a category: consulted only when the name itself is not a category."""

_MAX_SHOWN = 60


def normalize_target(name: str) -> str:
    """``"  Coffee-Machine "`` -> ``"coffee_machine"``: lower case, runs of spaces, hyphens and
    underscores become one underscore."""
    return re.sub(r"[\s_\-]+", "_", name.strip().lower()).strip("_")


def _singulars(word: str) -> list[str]:
    """Candidate singulars of an English plural, most specific first (``benches`` -> ``bench``)."""
    out = []
    if word.endswith("ies") and len(word) > 4:
        out.append(word[:-3] + "y")
    if word.endswith("es") and len(word) > 3:
        out.append(word[:-2])
    if word.endswith("s") and not word.endswith("ss") and len(word) > 2:
        out.append(word[:-1])
    return out


def _forms(key: str) -> list[str]:
    """The normalised name and its singular forms (plural on the last word only)."""
    head, _, last = key.rpartition("_")
    forms = [key]
    for singular in _singulars(last):
        forms.append(f"{head}_{singular}" if head else singular)
    return forms


def _shown(name: str) -> str:
    return repr(name if len(name) <= _MAX_SHOWN else name[:_MAX_SHOWN] + "...")


def resolve_target(name: str, categories: Iterable[str]) -> str:
    """The category of ``categories`` that ``name`` means.

    Tries, in order: the normalised name, its singular, and the synonyms of either. Raises
    ``ConfigError`` in one line, with a did-you-mean where a category is close, otherwise.
    """
    cats = list(dict.fromkeys(categories))
    if not cats:
        raise ConfigError("this world has no goal categories to choose a target from")
    key = normalize_target(name)
    if not key:
        raise ConfigError("the target is empty; name an object, e.g. --target 'coffee machine'")
    by_key = {normalize_target(c): c for c in cats}
    for form in _forms(key):
        if form in by_key:
            return by_key[form]
        alias = SYNONYMS.get(form)
        if alias is not None and alias in by_key:
            return by_key[alias]
    close = [c for c in difflib.get_close_matches(key, list(by_key), n=3, cutoff=0.6) if _every_word_close(key, c)][:1]
    if not close and "_" not in key:  # one word of a longer name: "machine" -> "coffee machine"
        close = [f for f in by_key if key in f.split("_")][:1]
    hint = f"; did you mean {by_key[close[0]].replace('_', ' ')!r}?" if close else ""
    return _raise_unknown(name, cats, hint)


def _every_word_close(key: str, candidate: str) -> bool:
    """Whether every word of ``key`` is close to a word of ``candidate``: "cofee_machine" is close to
    "coffee_machine", "washing_machine" is not (one shared word does not make a misspelling)."""
    words = candidate.split("_")
    return all(difflib.SequenceMatcher(None, w, cw).ratio() >= 0.7 for w in key.split("_") for cw in
               [max(words, key=lambda cw, w=w: difflib.SequenceMatcher(None, w, cw).ratio())])


def _raise_unknown(name: str, cats: list[str], hint: str) -> str:
    listing = ", ".join(c.replace("_", " ") for c in sorted(cats))
    if len(listing) > 400:
        listing = listing[:400] + ", ..."
    if hint:
        raise ConfigError(f"no category of this world matches the target {_shown(name)}{hint}")
    raise ConfigError(f"{_shown(name)} is not in this world: no category matches it; the categories are: {listing}")


def target_names(name: str) -> list[str]:
    """The category names ``name`` may stand for, most literal first: the normalised name, its
    singulars, then their synonyms (``"Fridges"`` -> ``["fridges", "fridge", "refrigerator"]``)."""
    out: list[str] = []
    for form in _forms(normalize_target(name)):
        out.append(form)
        alias = SYNONYMS.get(form)
        if alias is not None:
            out.append(alias)
    return [n for n in dict.fromkeys(out) if n]


def world_categories(settings: Any) -> list[str]:
    """The categories a target may name in the world of ``settings`` (a validated settings model),
    by this module's convention. Raises ``ConfigError`` when the world takes no target."""
    declared = getattr(settings, "target_categories", None)
    if callable(declared):
        return [str(c) for c in declared()]
    cats = getattr(settings, "goal_categories", None)
    if cats is None or isinstance(cats, str):
        raise ConfigError(f"this world ({type(settings).__name__}) takes no target: its settings have no goal_categories "
                          "field; choose the goal with its own settings (see `aecnav plugins --options`)")
    return [str(c) for c in cats]


def resolve_world_target(name: str, settings: Any) -> str:
    """The world category ``name`` means, for a world's validated ``settings`` (see the module docstring)."""
    cats = world_categories(settings)
    try:
        return resolve_target(name, cats)
    except ConfigError:
        if callable(getattr(settings, "target_categories", None)) or not normalize_target(name):
            raise
        if _accepts(settings, _NOT_A_CATEGORY):
            raise  # the validator checks no categories, so it cannot vouch for this name
        for candidate in target_names(name):  # a category of the world outside its default goal set
            if _accepts(settings, candidate):
                return candidate
        raise


_NOT_A_CATEGORY = "no_such_category_zz"


def _accepts(settings: Any, category: str) -> bool:
    from pydantic import ValidationError

    try:
        type(settings).model_validate({**settings.model_dump(), "goal_categories": [category]})
    except (ValidationError, ValueError, TypeError):
        return False
    return True


def config_with_target(cfg: Any, name: str) -> Any:
    """A copy of the RunConfig ``cfg`` whose world asks only for the category ``name`` means."""
    from aecnav_cli.config import apply_overrides

    if "goal_categories" not in type(cfg.world.settings).model_fields:
        world_categories(cfg.world.settings)  # raises the one-line "takes no target" error
        raise ConfigError(f"{cfg.world_kind} '{cfg.world.type}' lists target categories but has no goal_categories "
                          "setting to set; its plugin must add one for --target to work")
    category = resolve_world_target(name, cfg.world.settings)
    return apply_overrides(cfg, [f"{cfg.world_kind}.goal_categories={json.dumps([category])}"])


def default_config_path() -> Path:
    """The built-in default run config (a copy of the repository's ``configs/default.yaml`` shipped
    in the package, so ``aecnav find`` works outside a checkout)."""
    return Path(__file__).with_name("default.yaml")
