"""RHS and CF4 timings of quintic_tension, all measured in the same run.

The paper's J and tensions (sasaki.scenario.PAPER).  Uses the
real generated code if ``generated/numpy_quintic_tension.py`` exists, else the
toy of ``tests/_toy_systems.py`` rendered into a temporary folder.

Rows: ns per RHS inside a C loop for the generated code and for the
hand-written structured recursion (``handwritten_quintic.c``), compiled
together in one translation unit with the runtime's flags; one Python -> C call
on a preallocated buffer (the ``bind(...).rhs_into`` fast path, and the
validating ``rhs``); numpy over a batch of 1e5 states; sympy lambdify (cse,
'math') per call; 5000 CF4 steps against 5000 x 4 x (one RHS in C).

``python benchmarks/bench_rhs.py`` prints the rows; ``benchmarks/run.py``
collects every ``bench_*.py``'s ``run()``.
"""
from __future__ import annotations

import ctypes
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from sasaki.scenario import PAPER

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
NAME = "quintic_tension"
PARAMS = {"J": PAPER.J, "eps1": PAPER.eps1, "eps2": PAPER.eps2}

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
%(generated)s
%(handwritten)s
static double bench_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return 1e9 * (double)t.tv_sec + (double)t.tv_nsec;
}
/* ns per call of eval_rhs (which = 0) or handwritten_quintic_rhs (1), cycling
 * over 64 states; the checksum goes to *sink so nothing is optimised away */
double bench_loop(int which, long iters, const double* Y, const double* P, double* sink)
{
    double out[N], acc = 0.0;
    const double t0 = bench_now();
    if (which == 0)
        for (long i = 0; i < iters; ++i) {
            eval_rhs(Y + (i & 63) * N, P, out);
            acc += out[N - 1];
        }
    else
        for (long i = 0; i < iters; ++i) {
            handwritten_quintic_rhs(Y + (i & 63) * N, P, out);
            acc += out[N - 1];
        }
    *sink = acc;
    return (bench_now() - t0) / (double)iters;
}
"""


def _source():
    sys.path.insert(0, str(REPO / "tests"))
    import _toy_systems as toys

    if toys.generated_available(NAME):
        from sasaki.backends import generated_dir

        return None, generated_dir(), None
    d = toys.toy_directory(NAME)
    return d, d, toys.toy_system(NAME)


def _states(n, rng, count):
    from scipy.spatial.transform import Rotation

    Y = rng.normal(size=(count, n))
    Y[:, :9] = Rotation.from_rotvec(rng.normal(size=(count, 3))).as_matrix().reshape(count, 9)
    return Y


def _best(fn, number, repeat=5):
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def run():
    from sasaki.backends.build import build_shared
    from sasaki.dynamics import load_system

    directory, src_dir, toy = _source()
    rows = []
    c = load_system(NAME, "c", directory)
    npb = load_system(NAME, "numpy", directory)
    rng = np.random.default_rng(0)
    n = c.n
    fast = c.bind(**PARAMS)
    P = fast._P

    # --- C loop: generated vs hand-written, one translation unit, same flags
    harness = _HARNESS % {
        "generated": (Path(src_dir) / f"c_{NAME}.c").read_text(),
        "handwritten": (HERE / "handwritten_quintic.c").read_text(),
    }
    lib = ctypes.CDLL(str(build_shared(harness, "bench_rhs")))
    loop = lib.bench_loop
    loop.argtypes = [ctypes.c_int, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    loop.restype = ctypes.c_double
    Y64 = np.ascontiguousarray(_states(n, rng, 64))
    sink = np.zeros(1)
    iters = 200_000
    # the two in turn, best of 9 each: the machine's speed drifts between seconds
    ts: dict[int, list[float]] = {0: [], 1: []}
    for _ in range(9):
        for which in (0, 1):
            ts[which].append(loop(which, iters, Y64.ctypes.data, P.ctypes.data, sink.ctypes.data))
    t_gen, t_hand = min(ts[0]), min(ts[1])
    rows += [
        ("C loop: generated rhs", t_gen, "ns/rhs", ""),
        ("C loop: hand-written structured rhs", t_hand, "ns/rhs", ""),
        ("ratio generated / hand-written", t_gen / t_hand, "", "target <= 1.0"),
    ]

    # --- Python -> C, one call on a preallocated buffer
    y = Y64[0].copy()
    out = np.empty(n)
    t_fast = _best(lambda: fast.rhs_into(y, out), 20_000) * 1e9
    caller = fast.rhs_caller(y, out)
    t_caller = _best(caller, 20_000) * 1e9
    t_bound = _best(lambda: fast.rhs(y, out=out), 5_000) * 1e9
    t_valid = _best(lambda: c.rhs(y, **PARAMS), 1_000) * 1e9
    rows += [
        ("Python->C bind().rhs_caller(y, out)()", t_caller, "ns/call", "target <= 1000"),
        ("Python->C bind().rhs_into(y, out) (no checks)", t_fast, "ns/call", "target <= 1000"),
        ("Python->C bind().rhs(y, out=out)", t_bound, "ns/call", ""),
        ("Python->C rhs(y, **params) (validating)", t_valid, "ns/call", ""),
    ]

    # --- numpy batch
    Yb = _states(n, rng, 100_000)
    t_np = _best(lambda: npb.rhs(Yb, **PARAMS), 1, repeat=3) / 1e5 * 1e9
    rows.append(("numpy batch N=1e5", t_np, "ns/state", "target <= 300"))
    t_cb = _best(lambda: c.rhs(Yb, **PARAMS), 1, repeat=3) / 1e5 * 1e9
    rows.append(("C batch N=1e5 (rhs_batch_p)", t_cb, "ns/state", ""))

    # --- sympy lambdify (cse, 'math'), for reference
    if True:
        try:
            import sympy as sp

            system = toy
            if system is None:
                sys.path.insert(0, str(REPO / "tests"))
                import _toy_systems as toys

                system = toys.real_system(NAME)
            syms = list(system.state)
            vals_p = []
            for p in system.params:
                for a, s in enumerate(p.symbols):
                    if isinstance(s, sp.Symbol) and s not in syms:
                        syms.append(s)
                        vals_p.append(float(np.ravel(fast.params[p.name])[a]))
            f = sp.lambdify(syms, list(system.rhs), modules="math", cse=True)
            args = list(map(float, y)) + vals_p
            t_l = _best(lambda: f(*args), 2_000) * 1e9
            rows.append(("sympy lambdify(cse, 'math') per call", t_l, "ns/call", "reference"))
        except ImportError:
            pass

    # --- CF4: 5000 steps vs 5000 x 4 x one RHS
    y0 = Y64[1].copy()
    y0[9:] *= 0.3
    steps = 5000
    t_cf4 = _best(lambda: fast.integrate_fixed(y0, 0.0, 1e-3, steps), 3) * 1e3
    t_sens = _best(lambda: fast.integrate_fixed_sens(y0, 0.0, 1e-3, steps), 1, repeat=3) * 1e3
    budget = steps * 4 * t_gen * 1e-6
    rows += [
        ("CF4 5000 steps (C)", t_cf4, "ms", ""),
        ("5000 x 4 x one RHS (C loop)", budget, "ms", ""),
        ("ratio CF4 / (5000 x 4 x RHS)", t_cf4 / budget, "", "target <= 2.0"),
        ("CF4 + sensitivities 5000 steps (C)", t_sens, "ms", f"STM {c.n_triv}x{c.n_triv}"),
    ]
    return rows


def format_rows(rows):
    w = max(len(r[0]) for r in rows)
    lines = []
    for name, value, unit, note in rows:
        lines.append(f"{name:<{w}}  {value:>12.4g} {unit:<9} {note}")
    return "\n".join(lines)


if __name__ == "__main__":
    t = time.perf_counter()
    print(format_rows(run()))
    print(f"({time.perf_counter() - t:.1f} s)")
