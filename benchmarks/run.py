"""Run every ``benchmarks/bench_*.py`` and print one table (``make bench``).

Each bench module provides ``run() -> list of (name, value, unit, note)``;
ratios are computed inside a module from figures of the same run.
"""
from __future__ import annotations

import importlib.util
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    names = sorted(HERE.glob("bench_*.py"))
    print(f"# sasaki benchmarks  ({platform.machine()}, python {platform.python_version()})")
    status = 0
    for path in names:
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = mod
        t = time.perf_counter()
        try:
            spec.loader.exec_module(mod)
            rows = mod.run()
        except Exception as e:  # report and keep going
            print(f"\n## {path.name}: FAILED: {type(e).__name__}: {e}")
            status = 1
            continue
        print(f"\n## {path.name}  ({time.perf_counter() - t:.1f} s)")
        w = max(len(r[0]) for r in rows)
        print(f"{'benchmark':<{w}}  {'value':>12} {'unit':<9} note")
        for name, value, unit, note in rows:
            print(f"{name:<{w}}  {value:>12.4g} {unit:<9} {note}")
    return status


if __name__ == "__main__":
    sys.exit(main())
