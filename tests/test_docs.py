"""The documentation product: the README's size, links and example, and the site's pages.

The README's Python block is extracted and run as a user would paste it, and
what it prints is checked against what the README says it prints.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)


def _markdown_files():
    return [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _relative_links(path: Path):
    text = FENCE.sub("", path.read_text(encoding="utf-8"))
    for target in LINK.findall(text):
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            continue
        yield target.split("#", 1)[0]


def _exists(page: Path, target: str) -> bool:
    p = (page.parent / target).resolve()
    if p.exists():
        return True
    # a Sphinx page linked by name, or the gallery generated at build time
    return p.with_suffix(".md").exists() or "auto_examples" in p.parts


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= 150, f"README.md has {n} lines; the rest belongs on the site's pages"


@pytest.mark.parametrize("page", _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_files(page):
    missing = [t for t in _relative_links(page) if not _exists(page, t)]
    assert not missing, f"{page.relative_to(ROOT)} links to missing files: {missing}"


def test_link_checker_catches_a_missing_file(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("[there](there.md) and [gone](docs/gone.png)\n", encoding="utf-8")
    (tmp_path / "there.md").write_text("x", encoding="utf-8")
    assert [t for t in _relative_links(page) if not _exists(page, t)] == ["docs/gone.png"]


def test_readme_example_runs_and_prints_what_it_claims(tmp_path):
    text = README.read_text(encoding="utf-8")
    blocks = [body for lang, body in FENCE.findall(text) if lang == "python"]
    assert len(blocks) == 1, "the README has one Python example"
    script = tmp_path / "example.py"
    script.write_text(blocks[0], encoding="utf-8")
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    m = re.search(r"RotationSpline ([\d.]+), Riemannian cubic ([\d.]+)", run.stdout)
    assert m, run.stdout
    ref, cubic = float(m[1]), float(m[2])
    assert cubic <= ref  # the minimiser is never costlier
    claimed = re.search(r"It prints `RotationSpline ([\d.]+), Riemannian cubic ([\d.]+)`",
                        " ".join(text.split()))
    assert claimed and (float(claimed[1]), float(claimed[2])) == (ref, cubic)
    knots = float(re.search(r"knots met to (\S+)", run.stdout)[1])
    assert knots < 1e-9


def test_quick_start_commands_are_make_targets():
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    targets = set(re.findall(r"^([A-Za-z][\w-]*):", makefile, re.M))
    text = README.read_text(encoding="utf-8")
    commands = set(re.findall(r"^make ([\w-]+)", text, re.M))
    assert {"demo", "test"} <= commands
    assert commands <= targets, commands - targets
    assert "docs" in targets


def test_every_site_page_is_in_a_toctree():
    docs = ROOT / "docs"
    pages = {p.relative_to(docs).with_suffix("").as_posix() for p in docs.rglob("*.md")
             if "_build" not in p.parts}
    listed = set()
    for p in [*docs.rglob("*.md"), *docs.rglob("*.rst")]:
        for block in re.findall(r"```\{toctree\}\n(.*?)```", p.read_text(encoding="utf-8"), re.S):
            base = p.parent.relative_to(docs)
            listed |= {(base / line.strip()).as_posix().removeprefix("./")
                       for line in block.splitlines() if line.strip() and ":" not in line}
    assert pages - {"index"} <= listed, pages - {"index"} - listed
