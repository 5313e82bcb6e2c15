"""Text from users and files is never parsed: not as rich markup by the console, not as mathtext by
the report's plots; the one-line error carries it as it was written."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from aecnav_cli.commands import cli
from aecnav_cli.bench import results as R

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = str(ROOT / "configs" / "default.yaml")


def _main(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["aecnav", *args])
    with pytest.raises(SystemExit) as info:
        cli.main()
    out, err = capsys.readouterr()
    return info.value.code or 0, out, err


@pytest.mark.parametrize("args, shown", [
    (["config", "validate", "x[/red].yaml"], "error: x[/red].yaml: no such config file"),
    (["config", "show", DEFAULT, "--set", "nav.[/x]=1"], "error: nav.[/x]: unknown field"),
    (["run", "-c", DEFAULT, "--target", "[/red]", "-o", "unused"], "'[/red]' is not in this world"),
])
def test_markup_in_user_text_is_printed_as_written(monkeypatch, capsys, tmp_path, args, shown):
    monkeypatch.chdir(tmp_path)
    code, out, err = _main(monkeypatch, capsys, *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and shown in lines[0] and "MarkupError" not in err, err


def test_a_valid_config_whose_name_is_markup_prints_its_name(monkeypatch, capsys, tmp_path):
    cfg = tmp_path / "x[red]y[bold].yaml"  # markup would swallow both tags
    cfg.write_text(Path(DEFAULT).read_text())
    code, out, err = _main(monkeypatch, capsys, "config", "validate", str(cfg))
    assert code == 0 and f"{cfg}: valid" in out.replace("\n", ""), err  # (rich wraps long lines)


def test_a_category_name_that_is_mathtext_draws_as_text_in_the_report(tmp_path):
    pytest.importorskip("matplotlib")
    from aecnav_cli.bench.report import write_report

    out = tmp_path / "run"
    out.mkdir()
    for i, cat in enumerate(["$\\frac{1}{$", "$x^", "chair"]):
        R.append_jsonl(out / R.EPISODES_FILE, {
            "episode_id": f"e{i}", "scene_id": "s", "object_category": cat, "success": i % 2 == 0, "spl": 0.5,
            "soft_spl": 0.5, "distance_to_goal": 1.0, "steps": 10 + i, "path_length": 2.0, "stage_ms": {},
            "gate_calls": 1, "gate_skips": 0, "failure_cause": None if i % 2 == 0 else "timeout", "error": None,
            "wall_s": 1.0})
    html = write_report(out).read_text()
    assert "$\\frac{1}{$" in html and html.count("data:image/png;base64,") >= 3  # the plots were drawn


def test_mathtext_is_still_on_outside_the_report_plots():
    """The switch is scoped to the report's plots: the paper figures keep their lambda labels."""
    pytest.importorskip("matplotlib")
    import matplotlib

    from aecnav_cli.bench import plots

    plots.bars_png(["$a$"], {"x": [1.0]}, "t", "y")
    assert matplotlib.rcParams["text.parse_math"] is True
