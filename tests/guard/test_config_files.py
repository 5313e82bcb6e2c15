"""Config files that would hang, crash or flood: each is refused in one short line."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from aecnav_cli.config import load_config, parse_override, read_yaml
from aecnav_cli.errors import AecnavError
from aecnav_cli.files.safeyaml import MAX_DEPTH, load_yaml_text, short_repr

REPO = Path(__file__).resolve().parents[2]
BASE = "sim: {type: procedural}\nencoder: {type: oracle}\ndetector: {type: oracle}\n"

# The 9 x 9 "billion laughs" (470 bytes): 9^9 = 387 million strings once expanded.
ALIAS_BOMB = "\n".join(
    ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [f"{c}: &{c} [" + ",".join([f"*{p}"] * 9) + "]" for p, c in zip("abcdefg", "bcdefgh")]
    + ["nav: {gate: {tau_gate: [" + ",".join(["*h"] * 9) + "]}}"]
) + "\n" + BASE


def _one_line_error(fn, *args, limit: int = 400) -> str:
    with pytest.raises(AecnavError) as info:
        fn(*args)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) <= limit, msg[:500]
    return msg


def test_alias_bomb_is_refused_quickly(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(ALIAS_BOMB)
    assert len(ALIAS_BOMB) < 700
    t0 = time.monotonic()
    msg = _one_line_error(load_config, path)
    assert time.monotonic() - t0 < 2.0
    assert "aliases" in msg and str(path) in msg


def test_a_few_anchors_and_merge_keys_still_work(tmp_path):
    path = tmp_path / "anchors.yaml"
    path.write_text(BASE + "nav:\n  map: &m {cell_size: 0.1}\n  control: {forward_m: 0.5}\nrun: {episodes: 3}\n")
    cfg = load_config(path)
    assert cfg.nav.map.cell_size == 0.1 and cfg.run.episodes == 3
    data = load_yaml_text("a: &x {p: 1, q: 2}\nb: {<<: *x, q: 3}\n", "t")
    assert data["b"] == {"p": 1, "q": 3}


def test_a_file_of_very_many_plain_values_is_refused_without_blaming_aliases(tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text("sim:\n" + "- a\n" * 150_000)
    msg = _one_line_error(load_config, path)
    assert "more than 100,000 values" in msg and "alias" not in msg


def test_recursive_alias_is_refused(tmp_path):
    assert "recursive" in _one_line_error(load_yaml_text, "sim: &a [1, *a]\n", "t")


@pytest.mark.parametrize("opener, closer", [("[", "]"), ("{a: ", "}")])
def test_five_thousand_nested_brackets_are_one_line(tmp_path, opener, closer):
    path = tmp_path / "deep.yaml"
    path.write_text("sim: " + opener * 5000 + closer * 5000 + "\n")
    msg = _one_line_error(load_config, path)
    assert f"deeper than {MAX_DEPTH}" in msg


def test_a_ten_megabyte_file_gives_a_short_line(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("sim: {type: '" + "x" * 10_000_000 + "'}\n")
    assert "larger than" in _one_line_error(load_config, path, limit=200)


def test_a_long_value_is_shown_cut(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(BASE.replace("procedural}", "procedural, width: '" + "9x" * 200_000 + "'}"))
    msg = _one_line_error(load_config, path, limit=250)
    assert msg.startswith("sim.width:") and "..." in msg


def test_long_unknown_keys_and_types_are_cut(tmp_path):
    path = tmp_path / "keys.yaml"
    path.write_text(BASE + ("k" * 50_000) + ": 1\n")
    _one_line_error(load_config, path, limit=250)
    path.write_text(BASE.replace("type: oracle}", "type: " + "o" * 50_000 + "}", 1))
    _one_line_error(load_config, path, limit=250)
    path.write_text(BASE.replace("type: oracle}", "type: [1, 2]}", 1))
    assert "expected a backend name" in _one_line_error(load_config, path)


def test_unreadable_inputs(tmp_path):
    assert "folder" in _one_line_error(read_yaml, tmp_path)
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"sim: {type: caf\xe9}\n")
    assert "UTF-8" in _one_line_error(read_yaml, bad)
    nul = tmp_path / "nul.yaml"
    nul.write_bytes(b"sim: \x00\x01\n")
    assert "not valid YAML" in _one_line_error(read_yaml, nul)


def test_set_values_get_the_same_limits():
    assert "deeper" in _one_line_error(parse_override, "nav.gate.tau_gate=" + "[" * 3000 + "]" * 3000)
    assert parse_override("nav.gate.tau_gate=[oops")[1] == "[oops"  # not YAML: kept as the string typed


def test_cross_field_errors_read_as_sentences(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(BASE + "nav: {evidence: {stop_hits: 7}}\n")
    msg = _one_line_error(load_config, path)
    assert msg.startswith("nav.evidence: stop_hits (7) is larger than stop_window (5)"), msg


def test_short_repr_does_not_render_a_shared_structure_whole():
    node: list = ["lol"] * 9
    for _ in range(12):  # 9^13 leaves if rendered
        node = [node] * 9
    t0 = time.monotonic()
    text = short_repr(node)
    assert time.monotonic() - t0 < 0.5 and len(text) <= 80


def test_cli_config_validate_on_the_bomb_exits_2_with_one_line(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(ALIAS_BOMB)
    proc = subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", "config", "validate", str(path)],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in proc.stderr
