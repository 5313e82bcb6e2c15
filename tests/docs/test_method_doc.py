"""docs/method.md names every `nav.*` field of the config, with its default."""

from __future__ import annotations

import re

from aecnav_cli.commands.explain import model_fields
from aecnav_cli.nav.params import NavConfig

from tests.foundation.test_cli import REPO

DOC = REPO / "docs" / "method.md"


def _nav_fields():
    return [row for row in model_fields(NavConfig(), "nav") if not row.section]


def test_every_nav_field_has_a_row_in_method_md():
    text = DOC.read_text()
    rows = _nav_fields()
    assert len(rows) > 40
    missing = [r.path for r in rows if f"| `{r.path}` |" not in text]
    assert not missing, f"docs/method.md has no table row for: {missing}"


def test_each_row_states_the_code_default():
    text = DOC.read_text()
    wrong = []
    for row in _nav_fields():
        m = re.search(rf"^\| `{re.escape(row.path)}` \| [^|]* \| ([^|]+) \|", text, re.M)
        if m is None:
            continue  # reported by the test above
        shown = m.group(1).strip()
        expected = str(row.default).lower() if isinstance(row.default, bool) else row.default
        ok = shown == expected if isinstance(expected, str) else _number(shown) == expected
        if not ok:
            wrong.append(f"{row.path}: doc {shown}, code {row.default}")
    assert not wrong, wrong


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return None


def test_method_md_points_nowhere_outside_the_repository():
    text = DOC.read_text()
    assert "../shared" not in text and "METHOD.md" not in text
    for link in re.findall(r"\]\(([^)#]+)", text):
        assert (DOC.parent / link).exists(), link
