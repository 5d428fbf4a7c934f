"""Checks of the built site, run when ``make docs`` finishes writing it.

* Every internal link of the HTML output (``href`` and ``src`` without a
  scheme) points to a file of the output, and its ``#fragment`` to an ``id``
  in that file (:func:`broken_links`).
* Every public name of :data:`sasaki.__all__` is documented by the API
  reference: the Python domain holds an object that resolves to it
  (:func:`undocumented`).

Each failure is a Sphinx warning, so ``-W`` turns it into a failed build.
"""
from __future__ import annotations

import importlib
from collections.abc import Iterable
from html.parser import HTMLParser
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlsplit

from sphinx.util import logging

logger = logging.getLogger(__name__)


class _Page(HTMLParser):
    """The ids and the link targets (``href``, ``src``) of one HTML page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if value is None:
                continue
            if name in ("id", "name"):
                self.ids.add(value)
            elif name in ("href", "src") and not (tag == "link" and "://" in value):
                self.links.append(value)


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8", errors="replace"))
    return page


def broken_links(outdir: Path) -> list[str]:
    """``page: target`` for every internal link of the HTML pages under ``outdir``
    (``_static`` apart) whose file, or whose fragment in that file, does not exist.

    Parameters
    ----------
    outdir : pathlib.Path
        The output directory of an HTML build.

    Returns
    -------
    list of str
        One entry per broken link, sorted by page.
    """
    outdir = Path(outdir)
    pages: dict[Path, _Page] = {}

    def page(p: Path) -> _Page:
        if p not in pages:
            pages[p] = _parse(p)
        return pages[p]

    broken = []
    for html in sorted(outdir.rglob("*.html")):
        if html.relative_to(outdir).parts[0] == "_static":  # the theme's templates
            continue
        for link in page(html).links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("javascript:", "mailto:")):
                continue
            target = (html.parent / unquote(parts.path)).resolve() if parts.path else html
            if target.is_dir():
                target = target / "index.html"
            fragment = unquote(parts.fragment)
            if not target.exists():
                broken.append(f"{html.relative_to(outdir)}: {link}")
            elif fragment and target.suffix == ".html" and fragment not in page(target).ids:
                broken.append(f"{html.relative_to(outdir)}: {link} (no id {fragment!r})")
    return broken


def undocumented(documented: Iterable[str]) -> list[str]:
    """The names of :data:`sasaki.__all__` that no documented object resolves to.

    Parameters
    ----------
    documented : iterable of str
        Full dotted names the API reference documents (``sasaki.bvp.solve_bvp``).

    Returns
    -------
    list of str
        The public names (``__version__`` apart) without a documented object.
    """
    import sasaki

    by_last: dict[str, list[str]] = {}
    for full in documented:
        by_last.setdefault(full.rsplit(".", 1)[-1], []).append(full)
    missing = []
    for name in sasaki.__all__:
        if name == "__version__":
            continue
        obj = getattr(sasaki, name)
        if not any(_resolve(full) is obj for full in by_last.get(obj.__name__, [])):
            missing.append(name)
    return missing


def _resolve(full: str) -> Any:
    """The object a dotted name documents, or None."""
    parts = full.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr, None)
        return obj
    return None


def _check_site(app: Any, exception: Exception | None) -> None:
    if exception is not None or app.builder.format != "html":
        return
    for entry in broken_links(Path(app.outdir)):
        logger.warning("broken internal link: %s", entry)
    for name in undocumented(app.env.get_domain("py").objects):
        logger.warning("sasaki.%s is public (sasaki.__all__) but has no page in the API "
                       "reference (docs/api/*.rst)", name)


def setup(app: Any) -> dict[str, bool]:
    app.connect("build-finished", _check_site)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
