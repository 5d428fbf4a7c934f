"""What the command-line tests share (the ``no_compute`` fixture is in conftest.py)."""
from __future__ import annotations

from pathlib import Path


def one_line(err: str) -> str:
    """The single line of ``err``, which must not be a traceback."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def indexed_parts(out: Path) -> int:
    """The parts ``out``'s store has indexed so far: a part counts from its index
    line, which is written after the part's rename (:mod:`sasaki.sweep.store`)."""
    index = out / "parts" / "index.jsonl"
    return index.read_bytes().count(b"\n") if index.is_file() else 0
