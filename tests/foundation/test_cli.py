"""The `aecnav` command as a user runs it, in subprocesses."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("torch", "cv2", "open3d", "numba", "transformers")


def run_cli(*args: str, env: dict | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    full_env = {**os.environ, **(env or {})}
    return subprocess.run([sys.executable, "-m", "aecnav_cli.commands.cli", *args], capture_output=True, text=True,
                          env=full_env, cwd=cwd or REPO, timeout=120)


def fake_distribution(root: Path, dist: str, entry_points: dict[str, str], modules: dict[str, str]) -> Path:
    """An installed-looking distribution (dist-info + modules) in ``root``, for PYTHONPATH."""
    info = root / f"{dist.replace('-', '_')}-0.3.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.3\n")
    lines = "\n".join(f"{name} = {target}" for name, target in entry_points.items())
    (info / "entry_points.txt").write_text(f"[aecnav]\n{lines}\n")
    for name, source in modules.items():
        (root / f"{name}.py").write_text(textwrap.dedent(source))
    return root


def test_help_and_plugins_import_nothing_heavy():
    code = textwrap.dedent(
        f"""
        import sys
        from typer.testing import CliRunner
        from aecnav_cli.commands.cli import app
        r = CliRunner()
        assert r.invoke(app, ["--help"]).exit_code == 0
        out = r.invoke(app, ["plugins", "--json", "--options"])
        assert out.exit_code == 0, out.output
        print(",".join(m for m in {HEAVY!r} if m in sys.modules))
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "", f"imported at startup: {proc.stdout.strip()}"


def test_broken_entry_point_is_reported_and_cli_still_works(tmp_path):
    root = fake_distribution(tmp_path, "aecnav-broken", {"broken": "broken_mod"},
                             {"broken_mod": "import not_a_real_package_xyz\n"})
    env = {"PYTHONPATH": str(root)}
    proc = run_cli("plugins", "--json", env=env)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    broken = [r for r in rows if r["name"] == "broken"]
    assert broken and broken[0]["status"] == "failed" and "not_a_real_package_xyz" in broken[0]["description"]
    assert broken[0]["distribution"] == "aecnav-broken"
    assert run_cli("--help", env=env).returncode == 0
    assert run_cli("config", "validate", "configs/default.yaml", env=env).returncode == 0


def test_duplicate_from_two_distributions_shows_as_conflict(tmp_path):
    plugin = """
        from pydantic import BaseModel, ConfigDict
        from aecnav_cli.hookspecs import hookimpl
        class S(BaseModel):
            model_config = ConfigDict(extra="forbid")
        @hookimpl
        def register_backends(register):
            register("encoder", "twin", settings=S, factory="x:Y", description="twin")
        """
    fake_distribution(tmp_path / "a", "aecnav-a", {"a": "plug_a"}, {"plug_a": plugin})
    fake_distribution(tmp_path / "b", "aecnav-b", {"b": "plug_b"}, {"plug_b": plugin})
    env = {"PYTHONPATH": os.pathsep.join([str(tmp_path / "a"), str(tmp_path / "b")])}
    rows = json.loads(run_cli("plugins", "--json", env=env).stdout)
    twin = [r for r in rows if r["name"] == "twin"]
    assert len(twin) == 1 and twin[0]["status"] == "conflict"
    assert "aecnav-a" in twin[0]["description"] and "aecnav-b" in twin[0]["description"]


def test_load_plugins_env_limits_what_loads(tmp_path):
    rows = json.loads(run_cli("plugins", "--json", env={"AECNAV_LOAD_PLUGINS": "procedural"}).stdout)
    loaded = {r["name"] for r in rows if r["status"] == "ok"}
    assert "procedural" in loaded
    assert {r["status"] for r in rows if r["name"] == "oracle-encoder"} == {"not loaded"}


def test_validate_misspelled_backend_prints_one_line_and_fails(tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text((REPO / "configs/default.yaml").read_text().replace("type: procedural", "type: procedurl"))
    proc = run_cli("config", "validate", str(cfg))
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "sim.type" in lines[0] and "did you mean 'procedural'?" in lines[0]
    assert "Traceback" not in proc.stderr


def test_config_show_applies_overrides():
    proc = run_cli("config", "show", "configs/default.yaml", "--set", "nav.explore.lambda_dist=0.5")
    assert proc.returncode == 0, proc.stderr
    assert "lambda_dist: 0.5" in proc.stdout and "tau_gate: 0.08" in proc.stdout


def test_version():
    from aecnav_cli import __version__

    assert run_cli("--version").stdout.strip() == f"aecnav {__version__}"


def test_example_plugin_installs_and_is_listed(tmp_path):
    target = tmp_path / "site"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                          "--target", str(target), str(REPO / "examples" / "aecnav-example-plugin")],
                         capture_output=True, text=True, timeout=300)
    if pip.returncode != 0 and "setuptools" in pip.stderr:
        pytest.skip("setuptools is not installed in this environment (needed to build the example)")
    assert pip.returncode == 0, pip.stderr
    env = {"PYTHONPATH": str(target)}
    rows = json.loads(run_cli("plugins", "--json", env=env).stdout)
    mine = [r for r in rows if r["name"] == "color-prior"]
    assert mine and mine[0]["status"] == "ok" and mine[0]["distribution"] == "aecnav-example-plugin"
    check = run_cli("check", "encoder", "color-prior", env=env)
    assert check.returncode == 0, check.stdout + check.stderr
    assert "FAIL" not in check.stdout
