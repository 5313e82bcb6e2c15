"""Target names as users type them, mapped to a world's categories."""

import pytest

from aecnav_cli.errors import ConfigError
from aecnav_cli.config.targets import normalize_target, resolve_target

CATS = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa", "bench", "coffee_machine", "trash_can", "stool")


@pytest.mark.parametrize(
    "typed, category",
    [
        ("coffee machine", "coffee_machine"),
        ("  Coffee-Machine ", "coffee_machine"),
        ("coffee machines", "coffee_machine"),
        ("COFFEE_MACHINE", "coffee_machine"),
        ("benches", "bench"),
        ("chairs", "chair"),
        ("TV", "tv_monitor"),
        ("couch", "sofa"),
        ("trash cans", "trash_can"),
    ],
)
def test_natural_names_map_to_the_category(typed, category):
    assert resolve_target(typed, CATS) == category


def test_normalize_collapses_separators():
    assert normalize_target(" a -  b__c ") == "a_b_c"


def test_misspelt_target_gets_one_line_suggestion():
    with pytest.raises(ConfigError) as err:
        resolve_target("cofee machine", CATS)
    message = str(err.value)
    assert "\n" not in message
    assert "did you mean 'coffee machine'" in message


def test_unknown_target_lists_the_categories():
    with pytest.raises(ConfigError) as err:
        resolve_target("zebra", CATS)
    assert "coffee machine" in str(err.value) and "\n" not in str(err.value)


def test_synonym_only_applies_when_the_world_has_its_category():
    with pytest.raises(ConfigError):
        resolve_target("tv", ("chair", "bed"))


def test_empty_target_is_refused():
    with pytest.raises(ConfigError, match="empty"):
        resolve_target("   ", CATS)


def test_huge_target_is_cut_in_the_message():
    with pytest.raises(ConfigError) as err:
        resolve_target("x" * 10_000, CATS)
    assert len(str(err.value)) < 500


def test_a_name_sharing_one_word_with_a_category_is_not_in_this_world():
    with pytest.raises(ConfigError) as err:
        resolve_target("washing machine", CATS)
    assert "did you mean" not in str(err.value) and "'washing machine' is not in this world" in str(err.value)
    with pytest.raises(ConfigError, match="did you mean 'coffee machine'"):
        resolve_target("machine", CATS)  # a word of the name alone still points at it


def test_the_procedural_world_lists_every_category_a_target_may_name():
    pytest.importorskip("aecnav_plugins.sims.procedural.settings")
    from aecnav_plugins.sims.procedural.settings import ProceduralSettings

    from aecnav_cli.config.targets import resolve_world_target

    settings = ProceduralSettings()
    with pytest.raises(ConfigError) as err:
        resolve_world_target("xyzzy", settings)
    for runs_too in ("refrigerator", "counter", "microwave"):
        assert runs_too in str(err.value)
        assert resolve_world_target(runs_too, settings) == runs_too
