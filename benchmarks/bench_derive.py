"""Wall and CPU time of ``make derive`` (``python -m sasaki.derive``).

Four runs, each a fresh ``python -m sasaki.derive`` writing to a temporary
folder with a temporary cache (``$SASAKI_DERIVE_CACHE``), so neither
``generated/`` nor the user's cache is touched:

``cold``            empty cache: everything derived, on up to two processes;
``one functional``  after editing one functional (a comment inside its
                    ``Functional(...)`` entry of ``derive/functionals.py``,
                    restored afterwards): what reads it is re-derived;
``nothing changed`` every unit from the cache;
``check``           ``--check``: the full uncached re-derivation CI runs.

CPU time is user + sys of the run and of its worker processes.  The machine
load (1-minute average) is printed with each run, since the figures are only
comparable on a quiet machine.  ``python benchmarks/bench_derive.py`` prints
the table; ``make bench`` runs it with the other benchmarks.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FUNCTIONALS = REPO / "derive" / "functionals.py"
EDITED = "cubic_tension"


def _timed(args: list[str], env: dict[str, str]) -> tuple[float, float, float, int]:
    """(wall s, cpu s, 1-min load, exit status) of ``python -m sasaki.derive *args``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = os.getloadavg()[0]
    t = time.perf_counter()
    status = subprocess.run(
        [sys.executable, "-m", "sasaki.derive", "--quiet", *args], env=env, cwd=REPO
    ).returncode
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, load, status


def _edit_functional(text: str, name: str) -> str:
    """``text`` with a comment line added inside the ``Functional`` entry of ``name``."""
    anchor = f'name="{name}",'
    if text.count(anchor) != 1:
        raise RuntimeError(f"cannot find the entry of {name} in {FUNCTIONALS}")
    return text.replace(anchor, anchor + "  # edited by benchmarks/bench_derive.py", 1)


def run(echo: bool = False) -> list[tuple[str, float, str, str]]:
    """The four timings as ``(name, wall s, "s", cpu and load)`` rows; ``echo`` prints each."""
    rows = []

    def add(row: tuple[str, float, str, str]) -> None:
        rows.append(row)
        if echo:
            print(f"{row[0]:<28} {row[1]:8.1f} {row[2]}  {row[3]}", flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "SASAKI_DERIVE_CACHE": str(Path(tmp) / "cache")}
        out = ["--out", str(Path(tmp) / "generated")]
        runs = [("cold", out), ("one functional", out), ("nothing changed", out)]
        original = FUNCTIONALS.read_text()
        for label, args in runs:
            try:
                if label == "one functional":
                    FUNCTIONALS.write_text(_edit_functional(original, EDITED))
                wall, cpu, load, status = _timed(args, env)
            finally:
                FUNCTIONALS.write_text(original)
            if status:
                raise RuntimeError(f"python -m sasaki.derive {' '.join(args)}: exit {status}")
            add((f"derive {label}", wall, "s", f"cpu {cpu:.1f} s, load {load:.1f}"))
        # exit 1 only says that generated/ is not current (e.g. its manifest)
        wall, cpu, load, status = _timed(["--check"], env)
        note = f"cpu {cpu:.1f} s, load {load:.1f}, exit {status}"
        add(("derive --check (uncached)", wall, "s", note))
    return rows


if __name__ == "__main__":
    run(echo=True)
