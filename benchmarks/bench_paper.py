"""The paper's experiment: ``sasaki paper`` against the published scripts' pipeline.

Baseline: :mod:`paper_baseline` (this folder), a reimplementation in the
style of the authors' scripts: ``scipy.integrate.solve_bvp`` at tol 1e-3 in
a logarithmic chart, a cubic-spline desired trajectory, a Python-loop
Crouch-Grossman RK4 at dt = 0.002.  Both compute the same two boundary
problems and the same two closed-loop simulations, without plots; the
ratio is taken within this run (wall and CPU time; the machine is shared).
The summaries must agree to the baseline's own accuracy (~1e-4), which
checks that the comparison is like for like.

Also measured: the full ``sasaki paper --out DIR`` in a fresh interpreter
(imports, both solves, both simulations, every output file and both
figures), with the build cache warm.  Targets: >= 50x faster than
the baseline; the full command < 5 s wall.

Run alone: ``python benchmarks/bench_paper.py``.
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _baseline():
    spec = importlib.util.spec_from_file_location("paper_baseline", HERE / "paper_baseline.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["paper_baseline"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _timed(f, repeat=1):
    best_wall = best_cpu = float("inf")
    out = None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = f()
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return out, best_wall, best_cpu


def run() -> list[tuple[str, float, str, str]]:
    from sasaki.experiment import run as run_experiment
    from sasaki.scenario import PAPER
    from sasaki.tracking import SUMMARY_KEYS

    base = _baseline()
    run_experiment(PAPER, None, plots=False)  # warm-up: loads (and if needed builds) the C code
    ours, w_ours, c_ours = _timed(lambda: run_experiment(PAPER, None, plots=False), repeat=5)
    ref, w_ref, c_ref = _timed(base.run)
    dev = max(
        abs(ours[n][k] - ref[n][k]) / abs(ref[n][k])
        for n in ("natural_quintic_tension", "cubic")
        for k in SUMMARY_KEYS
    )
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "sasaki.cli", "paper", "--out", tmp, "--quiet"]
        walls = []
        for _ in range(3):
            t = time.perf_counter()
            subprocess.run(cmd, check=True)
            walls.append(time.perf_counter() - t)
    return [
        ("baseline (published scripts' style), wall", w_ref, "s", "both BVPs + both simulations"),
        ("baseline, CPU", c_ref, "s", ""),
        ("sasaki experiment.run, no plots, wall", w_ours, "s", "best of 5"),
        ("sasaki experiment.run, no plots, CPU", c_ours, "s", "best of 5"),
        ("speed-up (wall)", w_ref / w_ours, "x", "target >= 50"),
        ("speed-up (CPU)", c_ref / c_ours, "x", "target >= 50"),
        ("summary max rel. deviation vs baseline", dev, "", "baseline accuracy ~1e-4"),
        ("sasaki paper --out DIR (fresh process, plots)", min(walls), "s", "best of 3; target < 5"),
    ]


if __name__ == "__main__":
    for name, value, unit, note in run():
        print(f"{name:<48} {value:>10.4g} {unit:<3} {note}")
