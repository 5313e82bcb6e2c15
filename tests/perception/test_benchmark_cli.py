"""benchmarks/perception.py: --device cuda without a GPU and --weights without weights are one line;
--smoke runs the paper's config on tiny random weights (here on the CPU; on a GPU it checks the device paths)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

ROOT = Path(__file__).resolve().parents[2]
_ENV = ("HF_HOME", "HF_HUB_OFFLINE", "TORCH_HOME", "MOBILE_SAM_CHECKPOINT", "AECNAV_TRUST_REMOTE_CODE")


@pytest.fixture
def bench(monkeypatch):
    for key in _ENV:  # the benchmark points these at --weights DIR; undo them after (setenv records an absent key)
        monkeypatch.setenv(key, "")
        monkeypatch.delenv(key)
    monkeypatch.syspath_prepend(str(ROOT))
    spec = importlib.util.spec_from_file_location("perception_bench", ROOT / "benchmarks" / "perception.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _lines(capsys) -> list[str]:
    return [line for line in capsys.readouterr().out.splitlines() if line.strip()]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_cuda_without_a_gpu_says_so_in_one_line(bench, capsys):
    assert bench.main(["--device", "cuda", "--weights", "/nowhere"]) == 0
    (line,) = _lines(capsys)
    assert "no CUDA GPU here" in line and "nothing measured" in line


def test_weights_dir_without_weights_says_so_in_one_line(bench, capsys, tmp_path):
    assert bench.main(["--device", "cpu", "--weights", str(tmp_path / "absent")]) == 0
    (line,) = _lines(capsys)
    assert "is not a folder" in line and "absent" in line
    assert bench.main(["--device", "cpu", "--weights", str(tmp_path)]) == 0
    (line,) = _lines(capsys)
    assert "no weights under" in line and "HF_HOME" in line and "TORCH_HOME" in line


def test_weights_that_do_not_load_are_one_line_naming_each_pair(bench, capsys, tmp_path):
    (tmp_path / "hf").mkdir()
    (tmp_path / "torch").mkdir()
    assert bench.main(["--device", "cpu", "--weights", str(tmp_path), "--pairs", "radio-sam3,siglip2-sam3"]) == 0
    (line,) = _lines(capsys)
    assert line.startswith("perception benchmark: no real weights load from")
    assert "radio-sam3: encoder c-radio-v4" in line and "siglip2-sam3: encoder siglip2" in line


@pytest.mark.slow  # ~2 min on the 2-core machine: SAM3's heads on the 72 x 72 grid, on the CPU
def test_smoke_runs_the_paper_config_on_tiny_random_weights(bench, capsys):
    assert bench.main(["--device", "cpu", "--smoke", "--frames", "2"]) == 0
    first = _lines(capsys)[0]
    assert first.startswith("perception smoke on cpu: ok") and "sam3 neck fed 72 x 72" in first
