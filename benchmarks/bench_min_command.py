"""The minimum-command solve against its two baselines, in the same run.

1. ``solve_bvp("min_command")`` against ``solve_bvp("natural_quintic_tension")`` on the
   paper's data (target: at most 3x), interleaved (:func:`bench_bvp.paired`).
2. The variational route against the direct route (CasADi + IPOPT Gauss
   collocation, :func:`sasaki.ocp.solve_min_command`) on the same problem and
   optimum, at its default discretisation, whose cost agrees with ours to
   ``< 1e-9`` relative (target: >= 100x).  The direct route is timed with the
   NLP build and with IPOPT alone.

Both routes start from the curve the variational route finds (the paper's
data have two local optima; tests/test_min_command.py).  Run alone:
``python benchmarks/bench_min_command.py``.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_bvp import best_of, paired  # noqa: E402

from sasaki import solve_bvp  # noqa: E402
from sasaki.dynamics import load_system  # noqa: E402
from sasaki.scenario import PAPER as SCENARIO  # noqa: E402

PAPER = SCENARIO.bvp_data()
ACT = {"C": SCENARIO.C, "K": SCENARIO.K}
EPS = {"eps1": SCENARIO.eps1, "eps2": SCENARIO.eps2}


def main(quiet: bool = False) -> list[tuple[str, float, float, float]]:
    smc, sq = load_system("min_command"), load_system("quintic_tension")
    rows = []

    def ours():
        return solve_bvp("min_command", **PAPER, **ACT, system=smc)

    def quintic():
        return solve_bvp("natural_quintic_tension", **PAPER, **EPS, system=sq)

    t_mc, t_q = paired(ours, quintic, rounds=4, inner=10)
    sol = ours()
    rows.append(("paper min_command: sasaki.solve_bvp", t_mc, sol.residual_history[-1], 1.0))
    rows.append(("paper natural quintic: sasaki.solve_bvp", t_q, float("nan"), t_mc / t_q))
    try:
        from sasaki.ocp import solve_min_command
    except ImportError:  # pragma: no cover
        return rows
    J = np.asarray(PAPER["J"], float)
    guess = sol  # the direct route starts from our optimum (the same local one)

    args = (PAPER["T"], PAPER["R0"], PAPER["RT"], PAPER["Omega0"], PAPER["OmegaT"], J,
            ACT["C"], ACT["K"])
    t0 = time.perf_counter()
    ocp = solve_min_command(*args, guess=guess)
    t_build_solve = best_of(lambda: solve_min_command(*args, guess=guess), repeat=2)
    t_ipopt = ocp.stats["seconds"]
    rel = abs(ocp.cost - sol.cost) / sol.cost
    rows.append((f"direct route (CasADi+IPOPT, {ocp.stats['intervals']}x deg "
                 f"{ocp.stats['degree']}), build+solve; |dcost| {rel:.1e}",
                 t_build_solve, float("nan"), t_build_solve / t_mc))
    rows.append(("direct route, IPOPT alone", t_ipopt, float("nan"), t_ipopt / t_mc))
    _ = t0
    if not quiet:
        print(f"{'case (ratio = row / sasaki min_command)':72s} {'seconds':>10s} "
              f"{'residual':>10s} {'ratio':>8s}")
        for r in rows:
            print(f"{r[0]:72s} {r[1]:10.5f} {r[2]:10.1e} {r[3]:8.2f}")
    return rows


def run() -> list[tuple[str, float, str, str]]:
    """Rows for benchmarks/run.py: (name, value, unit, note with the ratio)."""
    return [(n, v, "s", f"ratio to min_command {q:.2f}") for n, v, _, q in main(quiet=True)]


if __name__ == "__main__":
    main()
