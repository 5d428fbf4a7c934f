"""``docs/api.md`` lists the public API: every name of ``sasaki.__all__``, once, and no other."""
from __future__ import annotations

import builtins
import re
from pathlib import Path

import sasaki

PAGE = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def _listed() -> list[str]:
    """The names of the page's table rows (the first cell, up to a parenthesis)."""
    rows = re.findall(r"^\| `([A-Za-z_][A-Za-z0-9_]*)[(`]", PAGE.read_text(), re.MULTILINE)
    return rows


def test_the_api_page_lists_every_public_name_once():
    listed = _listed()
    assert len(listed) == len(set(listed)), [n for n in listed if listed.count(n) > 1]
    assert set(listed) == set(sasaki.__all__), (
        set(sasaki.__all__) - set(listed), set(listed) - set(sasaki.__all__))


def test_the_api_page_is_in_the_sites_table_of_contents():
    index = (PAGE.parent / "index.md").read_text()
    toctrees = re.findall(r"```\{toctree\}(.*?)```", index, re.DOTALL)
    assert any(re.search(r"^api$", tree, re.MULTILINE) for tree in toctrees)


def test_each_error_row_names_its_builtin_base():
    """An error's line says which builtin it also is, as its class says."""
    text = PAGE.read_text()
    for name in sasaki.__all__:
        obj = getattr(sasaki, name)
        if not (isinstance(obj, type) and issubclass(obj, Exception)) or name == "SasakiError":
            continue
        row = re.search(rf"^\| `{name}` \|(.*)\|$", text, re.MULTILINE)
        assert row, name
        named = re.findall(r"a `(\w+)`\)", row.group(1))
        if named:
            base = getattr(sasaki, named[0], None) or getattr(builtins, named[0])
            assert issubclass(obj, base), (name, named[0])
