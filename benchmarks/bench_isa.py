"""The instruction-set flags of the C builds (``sasaki.backends.build.isa_flags``): their gain.

Each generated library is built twice into a temporary cache, with the
runtime's flags (``DEFAULT_CFLAGS`` + ``isa_flags()``, e.g. ``-mavx``) and with
``DEFAULT_CFLAGS`` alone, both are loaded in this process and their kernels
are called in turn on the same inputs; each row is the median over rounds of
the time with the flags divided by the time without, so the machine's drift
cancels.  Every pair of runs must agree bit for bit (the flags change the
encoding, not the arithmetic; ``tests/test_backends.py`` checks it too).

Rows, on the paper's scenario:

* the switch-located CF4 tracking run of each nominal (``cf4_located_p``, the
  paper's 2000 steps, M_max = 8: a sweep point's main cost);
* 2000 RKMK8 steps of each nominal's boundary problem system (``rk8_p``).

Run alone: ``python benchmarks/bench_isa.py [ROUNDS]``.  Nothing to compare
when ``isa_flags()`` is empty (no AVX, or ``SASAKI_ISA_FLAGS=""``).
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _pair(name: str, tmp: Path):
    """The system ``name`` with the runtime's flags and without them (two libraries)."""
    from sasaki.backends import generated_dir, load_numpy_module
    from sasaki.backends.c_backend import load_c
    from sasaki.dynamics import System

    out = []
    for isa in (None, ""):
        old = os.environ.get("SASAKI_ISA_FLAGS"), os.environ.get("SASAKI_CACHE_DIR")
        os.environ["SASAKI_CACHE_DIR"] = str(tmp / ("isa" if isa is None else "baseline"))
        if isa is not None:
            os.environ["SASAKI_ISA_FLAGS"] = isa
        try:
            clib = load_c(name, generated_dir() / f"c_{name}.c")
        finally:
            for k, v in zip(("SASAKI_ISA_FLAGS", "SASAKI_CACHE_DIR"), old):
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        out.append(System(name, "c", load_numpy_module(name), clib))
    return out


def _ratio(calls, rounds: int) -> tuple[float, float]:
    """Median over ``rounds`` of time(calls[0]) / time(calls[1]), and calls[0]'s median ms;
    each call returns an array, and the two must be equal."""
    ts = [[], []]
    for _ in range(rounds):
        got = []
        for k, f in enumerate(calls):
            t = time.perf_counter()
            got.append(f())
            ts[k].append(time.perf_counter() - t)
        assert all(np.array_equal(a, b) for a, b in zip(got[0], got[1])), "results differ"
    r = np.median(np.array(ts[0]) / np.array(ts[1]))
    return float(r), 1e3 * float(np.median(ts[0]))


def run(rounds: int = 15) -> list[tuple[str, float, str, str]]:
    from sasaki.backends.build import isa_flags
    from sasaki.bvp import solve_bvp
    from sasaki.scenario import NOMINALS, PAPER
    from sasaki.tracking import initial_state, tracking_params, tracking_system

    flags = " ".join(isa_flags())
    if not flags:
        return [("isa flags", float("nan"), "", "none on this machine: nothing to compare")]
    rows = []
    h, n = PAPER.T / PAPER.n_steps, PAPER.n_steps
    with tempfile.TemporaryDirectory() as tmp:
        for nominal in ("natural_quintic_tension", "cubic"):
            problem = NOMINALS[nominal][0]
            sol = solve_bvp(problem, **PAPER.bvp_data(nominal))
            name = tracking_system(PAPER, nominal)
            y0 = initial_state(PAPER, nominal, sol.y0)
            bs = [s.bind(**tracking_params(PAPER, nominal)) for s in _pair(name, Path(tmp))]
            r, ms = _ratio([lambda b=b, y0=y0: b.integrate_located(y0, h, n, PAPER.M_max, 64)[:2]
                            for b in bs], rounds)
            rows.append((f"{nominal} tracking run", r, "x", f"{flags}: {ms:.2f} ms, "
                         f"{n} CF4 steps, switches located"))
            data = PAPER.bvp_data(nominal)
            params = {k: data[k] for k in ("J", "eps1", "eps2") if k in data}
            bs = [s.bind(**params) for s in _pair(sol.system_name, Path(tmp))]
            r, ms = _ratio([lambda b=b, y=sol.y0: [b.integrate_fixed(y, 0.0, PAPER.T / n, n, "rk8")]
                            for b in bs], rounds)
            rows.append((f"{problem} RKMK8", r, "x", f"{flags}: {ms:.2f} ms, {n} steps"))
    return rows


if __name__ == "__main__":
    k = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    for name, value, unit, note in run(k):
        print(f"{name:<28s} {value:8.3f} {unit:<2s} {note}")
