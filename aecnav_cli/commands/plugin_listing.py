"""``aecnav plugins`` in a narrow terminal: one block per backend instead of a seven-column table."""

from __future__ import annotations

import json
import textwrap
from typing import Any

WIDE_TABLE_COLUMNS = 120
"""Below this terminal width the table would wrap every cell; the listing is used instead."""


def plugin_lines(rows: list[dict[str, Any]], width: int) -> list[str]:
    """Lines of at most ``width`` characters: a head line per backend, its description indented under it.

    Head: ``kind  name  status[: what is missing]  (distribution version)``; the fields of a row of
    ``aecnav plugins --json``.
    """
    width = max(int(width), 40)
    kind_w = max([len(str(r["kind"])) for r in rows] + [4])
    name_w = min(max([len(str(r["name"])) for r in rows] + [4]), 24)
    out = ["AECNav backends (a terminal of 120 columns or more shows a table)"]
    for r in rows:
        state = r["status"] if r.get("ready") in ("yes", "", None) else f"{r['status']}, not ready"
        origin = " ".join(str(x) for x in (r.get("distribution"), r.get("version")) if x)
        head = f"{str(r['kind']):<{kind_w}}  {str(r['name']):<{name_w}}  {state}" + (f"  ({origin})" if origin else "")
        out += textwrap.wrap(head, width, subsequent_indent=" " * (kind_w + 2), break_on_hyphens=False) or [head]
        notes = [] if r.get("ready") in ("yes", "", None) else [f"needs: {r['ready']}"]
        for text in notes + [str(r.get("description") or "")]:
            if text:
                out += textwrap.wrap(text, width, initial_indent="    ", subsequent_indent="    ", break_on_hyphens=False)
    return out


def option_lines(row: dict[str, Any], width: int) -> list[str]:
    """The settings of one backend (``row["options"]``) as ``field (type) = default`` lines and their descriptions."""
    width = max(int(width), 40)
    out = [f"{row['kind']} {row['name']}: settings"]
    for name, opt in row["options"].items():
        out += textwrap.wrap(f"  {name} ({opt['type']}) = {json.dumps(opt['default'])}", width, subsequent_indent="      ",
                             break_on_hyphens=False)
        if opt.get("description"):
            out += textwrap.wrap(opt["description"], width, initial_indent="      ", subsequent_indent="      ",
                                 break_on_hyphens=False)
    return out
