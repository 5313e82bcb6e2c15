"""benchmarks/step_latency.py --scaling: rows per building size and the 169-frontier map, a plot, a JSON line."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


def _load(name: str):
    sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # step_latency imports _scaling by name: let it find this one
    spec.loader.exec_module(mod)
    return mod


def test_the_building_maps_have_the_rooms_and_frontiers_they_claim():
    sc = _load("_scaling")
    maps = sc.building_maps(20.0, 600)
    area = maps.explored.sum() * 0.05**2
    assert 0.6 * 400 < area < 0.85 * 400  # a quarter of the 16 rooms is left unexplored
    maps, agent = sc.pocket_maps()
    from aecnav_cli.nav.explore import Explorer
    from aecnav_cli.nav.params import ExploreConfig

    ex = Explorer(ExploreConfig(max_candidates=0), maps.cfg)
    assert ex.best_frontier(maps, agent, 0.0) is not None and len(ex.frontiers) == 169
    capped = Explorer(ExploreConfig(), maps.cfg)  # the default scores the nearest few
    assert capped.best_frontier(maps, agent, 0.0) is not None and len(capped.frontiers) == ExploreConfig().max_candidates


def test_scaling_prints_a_table_saves_a_plot_and_ends_with_json(tmp_path, capsys, monkeypatch):
    sc = _load("_scaling")
    real = sc.run_scaling
    monkeypatch.setattr(sc, "run_scaling", lambda **kw: real(sides=(10, 20), steps=3, **{k: v for k, v in kw.items() if k != "steps"}))
    bench = _load("step_latency")
    plot = tmp_path / "s.png"
    assert bench.main(["--scaling", "--plot", str(plot), "--clock", "cpu"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    out = json.loads(lines[-1])
    rows = out["rows"]
    assert [r["map"] for r in rows[:2]] == ["10x10 m rooms", "20x20 m rooms"] and rows[0]["explored_m2"] < rows[1]["explored_m2"]
    assert all(0 < r["searched_m2"] <= r["explored_m2"] for r in rows)  # the search reaches explored cells only
    from aecnav_cli.nav.params import ExploreConfig

    cap = ExploreConfig().max_candidates
    assert rows[-1]["frontiers"] == cap and out["max_candidates"] == cap and all(np.isfinite(r["total"]["median_ms"]) for r in rows)
    assert plot.stat().st_size > 1000 and out["plot"] == str(plot)
    assert any(line.startswith("20x20 m rooms") for line in lines)


def test_scaling_rejects_a_bad_step_count(capsys):
    bench = _load("step_latency")
    assert bench.main(["--scaling", "--scaling-steps", "0"]) == 2
    assert "scaling-steps" in capsys.readouterr().err


def test_a_synthetic_walk_through_a_room_grid_replays(capsys):
    bench = _load("step_latency")
    assert bench.main(["--synthetic", "30", "--building", "10", "--clock", "cpu"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["frames"] == 30 and out["image"] == [120, 160] and out["mean_frontiers"] > 0
    assert bench.main(["--synthetic", "5", "--building", "200"]) == 2
    assert "--building" in capsys.readouterr().err


def test_the_candidate_cap_reaches_the_replay_and_a_negative_one_is_refused(capsys):
    bench = _load("step_latency")
    assert bench.main(["--synthetic", "40", "--building", "20", "--clock", "cpu", "--max-candidates", "0"]) == 0
    full = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert bench.main(["--synthetic", "40", "--building", "20", "--clock", "cpu", "--max-candidates", "2"]) == 0
    capped = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert full["max_candidates"] == 0 and capped["max_candidates"] == 2
    assert capped["mean_frontiers"] <= 3 < full["mean_frontiers"]  # two nearest, plus the pursued one
    assert bench.main(["--synthetic", "5", "--max-candidates", "-1"]) == 2
    assert "--max-candidates" in capsys.readouterr().err
