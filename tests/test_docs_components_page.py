"""docs/components.md, the what-to-use-for-what table, stays in step with the library."""
from __future__ import annotations

import re
from pathlib import Path

import hydronet.components as hc

PAGE = Path(__file__).resolve().parents[1] / "docs" / "components.md"


def _first_column_names() -> set[str]:
    names: set[str] = set()
    for line in PAGE.read_text().splitlines():
        if line.startswith("| `"):
            first = line.split("|")[1]
            names.update(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", first))
    return names


def test_every_public_component_is_in_the_table():
    missing = sorted(set(hc.__all__) - _first_column_names())
    assert not missing, f"add these to docs/components.md: {missing}"


def test_every_name_in_the_table_exists():
    unknown = sorted(n for n in _first_column_names() if n not in hc.__all__)
    assert not unknown, f"docs/components.md names components that do not exist: {unknown}"
