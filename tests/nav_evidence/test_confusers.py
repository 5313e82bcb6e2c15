"""The confuser table: the shipped file, normalised lookup, merge and atomic save, bad input."""

import json

import pytest

from aecnav_cli.nav.confusers import ConfuserEntry, ConfuserTable, default_confuser_paths, load_confusers

EMBEDDED_GOALS = (
    "chair bed plant toilet tv_monitor sofa table picture cabinet cushion chest_of_drawers sink stool towel "
    "shower bathtub counter fireplace gym_equipment seating clothes printer coffee_machine trash_can "
    "water_dispenser bench"
).split()


def test_shipped_table_covers_the_embedded_goals():
    table = load_confusers()
    assert table.path is not None and table.path.name == "confusers.json"
    for goal in EMBEDDED_GOALS:
        cs = table.lookup(goal)
        assert 1 <= len(cs) <= 3 and goal not in cs, goal


def test_lookup_normalises_case_spaces_and_plurals():
    table = ConfuserTable({"tv_monitor": ConfuserEntry(("computer_monitor", "microwave")), "bench": ConfuserEntry(("chair",))})
    assert table.lookup("TV Monitor") == ["computer_monitor", "microwave"]
    assert table.lookup("tv-monitors") == ["computer_monitor", "microwave"]
    assert table.lookup("  Benches ") == ["chair"]
    assert "benches" in table


def test_missing_goal_gives_no_confusers_and_a_warning():
    with pytest.warns(UserWarning, match="unicorn"):
        assert ConfuserTable().lookup("unicorn") == []


def test_entries_are_cleaned_to_three_distinct_confusers_without_the_goal():
    table = ConfuserTable({"Chair": ConfuserEntry(("chairs", "Bench", "bench", "stool", "sofa", "table"))})
    assert table.lookup("chair") == ["bench", "stool", "sofa"]


def test_merge_keeps_existing_entries_unless_told_and_save_round_trips(tmp_path):
    table = ConfuserTable({"chair": ConfuserEntry(("bench",), "hand")})
    changed = table.merge({"chair": ["sofa"], "Arm Chair": ["sofa", "chair"]}, source="llm:test")
    assert changed == ["arm_chair"]
    assert table.lookup("chair") == ["bench"]
    table.merge({"chairs": ["sofa"]}, source="llm:test", overwrite=True)
    assert table.lookup("chair") == ["sofa"] and table.entry("chair").source == "llm:test"
    out = table.save(tmp_path / "c.json")
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]  # no temp file left behind
    again = load_confusers(out)
    assert again.to_json() == table.to_json()
    assert json.loads(out.read_text())["format"] == 1


def test_merge_of_a_plain_mapping_needs_a_source():
    with pytest.raises(ValueError, match="source"):
        ConfuserTable().merge({"chair": ["sofa"]})
    with pytest.raises(ValueError, match="list"):
        ConfuserTable().merge({"chair": "sofa"}, source="hand")


def test_bad_files_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_confusers(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_confusers(bad)
    bad.write_text(json.dumps({"format": 2, "targets": {}}))
    with pytest.raises(ValueError, match="format"):
        load_confusers(bad)
    bad.write_text(json.dumps({"format": 1, "targets": {"chair": {"confusers": "sofa"}}}))
    with pytest.raises(ValueError, match="chair"):
        load_confusers(bad)


def test_environment_variable_points_at_another_table(tmp_path, monkeypatch):
    path = ConfuserTable({"lamp": ConfuserEntry(("vase",))}).save(tmp_path / "mine.json")
    monkeypatch.setenv("AECNAV_CONFUSERS", str(path))
    assert default_confuser_paths()[0] == path
    assert load_confusers().lookup("lamps") == ["vase"]
