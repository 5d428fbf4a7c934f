"""What the command-line tests share (the ``no_compute`` fixture is in conftest.py)."""
from __future__ import annotations


def one_line(err: str) -> str:
    """The single line of ``err``, which must not be a traceback."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]
