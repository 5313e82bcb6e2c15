"""The drawing of imports: no backend (``plugins/``) imports the benchmark (``aecnav_cli/bench``) or the
episode loop (``aecnav_cli/episode``), the method (``aecnav_cli/nav``) and the datasets import no backend,
and recordings and views (``aecnav_cli/viz``) import neither the loop that calls them nor the benchmark.

Walks the AST of every module, so imports inside functions (the lazy ones) count too, and so do
``importlib.import_module("...")`` calls with a literal name.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def imported_modules(source: str, package: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``source``; relative imports are resolved
    against ``package`` (the dotted package the module lives in)."""
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            # ``from aecnav_cli import bench`` names the package in the imported names
            out += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            out.append((node.lineno, node.args[0].value))
    return out


def offenders(folder: Path, package: str, forbidden: tuple[str, ...]) -> list[str]:
    """``path:line module`` for every import under ``folder`` of a module in (or under) ``forbidden``."""
    bad = []
    for path in sorted(folder.rglob("*.py")):
        rel = path.relative_to(folder).with_suffix("")
        parts = [package, *rel.parts]
        pkg = ".".join(parts[:-1] if rel.name != "__init__" else parts[:-1])
        for line, mod in imported_modules(path.read_text(encoding="utf-8"), pkg):
            if any(mod == f or mod.startswith(f + ".") for f in forbidden):
                bad.append(f"{path.relative_to(ROOT)}:{line} {mod}")
    return bad


def test_the_walker_sees_every_form_of_import():
    src = ("import aecnav_cli.bench.runner\nfrom aecnav_cli import bench\nfrom aecnav_cli.bench.results import x\n"
           "def f():\n    import importlib\n    importlib.import_module('aecnav_cli.bench.summary')\n"
           "from ...bench import runner\n")
    mods = [m for _, m in imported_modules(src, "aecnav_cli.datasets.sub")]
    hits = [m for m in mods if m == "aecnav_cli.bench" or m.startswith("aecnav_cli.bench.")]
    assert len({line for line, m in imported_modules(src, "aecnav_cli.datasets.sub") if m in hits}) == 5
    assert "aecnav_cli.benchmarks" not in hits  # a prefix is not a match


@pytest.mark.parametrize("folder, package, forbidden", [
    ("plugins", "aecnav_plugins", ("aecnav_cli.bench",)),
    ("aecnav_cli/datasets", "aecnav_cli.datasets", ("aecnav_cli.bench", "aecnav_plugins")),
    ("aecnav_cli/nav", "aecnav_cli.nav", ("aecnav_cli.bench", "aecnav_plugins")),
    # the episode loop is below the benchmark, the recorder, the rerun view and the commands that drive it
    ("plugins", "aecnav_plugins", ("aecnav_cli.episode", "aecnav_cli.commands")),
    ("aecnav_cli/viz", "aecnav_cli.viz", ("aecnav_cli.bench", "aecnav_cli.episode", "aecnav_cli.commands")),
    ("aecnav_cli/episode", "aecnav_cli.episode", ("aecnav_cli.bench", "aecnav_cli.commands")),
    ("aecnav_cli/bench", "aecnav_cli.bench", ("aecnav_cli.commands",)),
])
def test_layers(folder, package, forbidden):
    assert (ROOT / folder).is_dir()
    bad = offenders(ROOT / folder, package, forbidden)
    assert bad == [], "imports across layers:\n" + "\n".join(bad)
