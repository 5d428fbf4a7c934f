"""Spline scaling: the natural quintic in tension through N waypoints.

1. N = 10, 100, 1000 random waypoints (0.6-1.4 s apart, steps of 0.4 rad per
   axis, the paper's J and tensions, rest at both ends): seconds per segment,
   against one two-point solve of the same problem on a typical segment
   (``solve_bvp("natural_quintic_tension")``, its own first segment's data)
   measured in the same run (target: within 2x), and the fitted exponent of
   time against N (target: <= 1.1).
2. N = 100 against scipy's ``RotationSpline`` through the same waypoints
   (ours solves a nonlinear boundary problem to |F| <= 1e-10; target: within 30x).

Run alone: ``python benchmarks/bench_spline.py``.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_bvp import best_of  # noqa: E402

from sasaki import so3, solve_bvp  # noqa: E402
from sasaki.dynamics import load_system  # noqa: E402
from sasaki.scenario import PAPER as SCENARIO  # noqa: E402
from sasaki.spline import solve_spline  # noqa: E402

J = np.asarray(SCENARIO.bvp_data()["J"], float)
EPS = {"eps1": SCENARIO.eps1, "eps2": SCENARIO.eps2}


def waypoints(N: int, seed: int = 0):
    rng = np.random.default_rng([seed, N])
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.6, 1.4, N))])
    R = [so3.exp(rng.normal(size=3) * 0.5)]
    for _ in range(N):
        R.append(R[-1] @ so3.exp(rng.normal(size=3) * 0.4))
    return t, np.array(R)


def main(quiet: bool = False) -> list[tuple[str, float, str, str]]:
    system = load_system("quintic_tension")
    rows = []
    times = {}
    for N in (10, 100, 1000):
        t, R = waypoints(N)

        def spline(t=t, R=R):
            return solve_spline("natural_quintic_tension", t, R, J=J, Omega0=np.zeros(3),
                                OmegaT=np.zeros(3), system=system, **EPS)

        sol = spline()
        times[N] = best_of(spline, repeat=3 if N < 1000 else 1)
        if N == 10:  # the two-point baseline: the first segment of this spline
            d = dict(T=t[1], R0=R[0], RT=R[1], Omega0=np.zeros(3),
                     OmegaT=sol.field("W0", t[1]), J=J)
            one = best_of(lambda d=d: solve_bvp("natural_quintic_tension", **d, **EPS,
                                                system=system), repeat=20)
        rows.append((f"spline N={N}: seconds per segment", times[N] / N, "s",
                     f"{times[N] / N / one:.2f}x one two-point solve; |F| {sol.residual:.1e}"))
    rows.append(("two-point natural quintic solve (baseline)", one, "s", ""))
    Ns = np.array(sorted(times), float)
    slope = float(np.polyfit(np.log(Ns), np.log([times[n] for n in sorted(times)]), 1)[0])
    rows.append(("fitted exponent of time against N", slope, "", "target <= 1.1"))
    from scipy.spatial.transform import Rotation, RotationSpline

    t, R = waypoints(100)
    rot = Rotation.from_matrix(R)
    t_rs = best_of(lambda: RotationSpline(t, rot), repeat=20)
    rows.append(("scipy RotationSpline N=100", t_rs, "s",
                 f"ours / RotationSpline = {times[100] / t_rs:.1f}x (target <= 30x)"))
    if not quiet:
        for r in rows:
            print(f"{r[0]:48s} {r[1]:12.5g} {r[2]:3s} {r[3]}")
    return rows


def run() -> list[tuple[str, float, str, str]]:
    return main(quiet=True)


if __name__ == "__main__":
    main()
