"""The boundary-value robustness battery: its distribution, its problems, a runner.

Problem ``index`` of seed ``seed`` is drawn from ``numpy.random.default_rng([seed,
index])``, so any one can be rebuilt alone (:func:`problem`).  The distribution
(:data:`WIDE`): rotations of 0 to 178 degrees about a uniform axis from a uniform
``R0``, ``|Omega|`` uniform in [0, 3] rad/s at each end, ``T`` uniform in
[0.5, 12] s, and ``J`` the paper's (half the draws) or a random SPD matrix with
eigenvalue ratio log-uniform in [1, 30], a uniform orientation and trace in
[0.2, 3] kg m^2.  Tensions: ``eps = 0.5`` (cubic in tension), the paper's
``eps1, eps2`` (quintics); ``W1`` data of ``quintic_tension`` uniform in
[-1, 1]^3.

Run as a script it solves a seed on a process pool, one solver per core (BLAS
pinned to one thread), and prints the counts and the slowest ten solves::

    python tests/battery.py --seed 2024 --count 200 --jobs 2 [--time-limit 20] [--cpu]

``--tol`` sets the solver's ``tol`` and the residual bound of :func:`check` (the
battery's standard is the default, 1e-10: a diagnostic, to tell problems the
ladder cannot solve from those stopped at the rounding floor of their data).
``--cpu`` counts the time limit in the solver process's CPU seconds
(``time.process_time``) instead of wall seconds: on a machine whose cores other
jobs share, the limit then means what it means on an idle core (IPOPT's own
``max_wall_time`` inside the direct rung stays a wall-clock limit).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")  # one core per solver: before numpy is imported

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from dataclasses import asdict, dataclass  # noqa: E402

import numpy as np  # noqa: E402

from sasaki import so3  # noqa: E402
from sasaki.bvp import solve_bvp  # noqa: E402
from sasaki.bvp.problems import STATE  # noqa: E402
from sasaki.errors import BVPConvergenceError  # noqa: E402
from sasaki.scenario import PAPER  # noqa: E402

PROBLEMS = ("cubic", "cubic_tension", "quintic_tension", "natural_quintic_tension")


@dataclass(frozen=True)
class Distribution:
    """Ranges of the battery's data (see the module docstring)."""

    max_angle_deg: float = 178.0
    max_omega: float = 3.0
    T: tuple[float, float] = (0.5, 12.0)
    max_J_ratio: float = 30.0


WIDE = Distribution()
# the battery's earlier, narrower distribution (T <= 8 there)
NARROW = Distribution(max_angle_deg=170.0, max_omega=2.0, T=(1.0, 8.0), max_J_ratio=100.0)

TENSIONS = {
    "cubic": {},
    "cubic_tension": {"eps": 0.5},
    "quintic_tension": {"eps1": PAPER.eps1, "eps2": PAPER.eps2},
    "natural_quintic_tension": {"eps1": PAPER.eps1, "eps2": PAPER.eps2},
    # the paper's actuator (C = 0.75 s, K = 0.15)
    "min_command": {"C": PAPER.C, "K": PAPER.K},
}


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _inertia(rng: np.random.Generator, dist: Distribution) -> np.ndarray:
    if rng.uniform() < 0.5:
        return np.array(PAPER.J, dtype=float)
    ratio = math.exp(rng.uniform(0.0, math.log(dist.max_J_ratio)))
    lam = np.array([1.0, ratio ** rng.uniform(), ratio])
    Q = so3.exp(rng.uniform(0.0, np.pi) * _unit(rng))
    J = Q @ np.diag(lam) @ Q.T
    J = 0.5 * (J + J.T)
    return J / np.trace(J) * rng.uniform(0.2, 3.0)


def problem(seed: int, index: int, name: str, dist: Distribution = WIDE) -> tuple[dict, dict]:
    """``(data, options)`` of problem ``index`` of ``seed``: the keyword arguments of
    :func:`sasaki.solve_bvp` for ``name`` (data shared by the four problems of an index)."""
    rng = np.random.default_rng([seed, index])
    R0 = so3.exp(rng.uniform(0.0, np.pi) * _unit(rng))
    R1 = R0 @ so3.exp(np.deg2rad(rng.uniform(0.0, dist.max_angle_deg)) * _unit(rng))
    Om0 = rng.uniform(0.0, dist.max_omega) * _unit(rng)
    Om1 = rng.uniform(0.0, dist.max_omega) * _unit(rng)
    T = rng.uniform(*dist.T)
    J = _inertia(rng, dist)
    W1 = rng.uniform(-1.0, 1.0, (2, 3))
    d = dict(T=T, R0=R0, RT=R1, Omega0=Om0, OmegaT=Om1, J=J)
    kw = dict(TENSIONS[name])
    if name == "quintic_tension":
        kw.update(W1_0=W1[0], W1_T=W1[1])
    return d, kw


@dataclass
class Result:
    """One solve of the battery: ``ok``, its seconds, its ladder stages and, on failure,
    the error's one-line message."""

    seed: int
    index: int
    problem: str
    ok: bool
    seconds: float
    stages: int
    last_stage: str
    residual: float
    message: str = ""
    cpu_seconds: float = math.nan


def check(sol, d: dict, tol: float = 1e-10) -> None:
    """The returned curve meets the data of the continuous problem (not only the
    discrete residual ``<= tol``): raises ``AssertionError`` otherwise."""
    assert sol.residual_history[-1] <= tol, sol.residual_history[-1]
    assert so3.distance(sol.R(d["T"]), d["RT"]) <= 1e-9
    assert np.abs(sol(d["T"])[STATE["W0"]] - d["OmegaT"]).max() <= 1e-9
    assert np.abs(sol.y0[STATE["W0"]] - d["Omega0"]).max() == 0.0


class _ProcessTime:
    """The ``time`` module with ``perf_counter`` reading the process's CPU time."""

    perf_counter = staticmethod(time.process_time)

    def __getattr__(self, name):
        return getattr(time, name)


@contextlib.contextmanager
def cpu_clock(on: bool = True):
    """Within: the solver's time budget (:mod:`sasaki.bvp.budget`) counts CPU seconds."""
    from sasaki.bvp import budget

    saved = budget.time
    if on:
        budget.time = _ProcessTime()
    try:
        yield
    finally:
        budget.time = saved


def solve_one(seed: int, index: int, name: str, time_limit: float | None = 20.0,
              dist: Distribution = WIDE, cpu: bool = False, tol: float = 1e-10,
              **options) -> Result:
    """Solve one battery problem (``cpu``: the time limit in CPU seconds,
    :func:`cpu_clock`); a failure is a :class:`Result`, an accepted but wrong
    solution an ``AssertionError``."""
    d, kw = problem(seed, index, name, dist)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        with cpu_clock(cpu):
            sol = solve_bvp(name, **d, **kw, time_limit=time_limit, tol=tol, **options)
    except BVPConvergenceError as e:
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        assert e.residual_history and e.hint and e.best_iterate is not None
        last = e.stages[-1].stage.value if e.stages else "none"
        return Result(seed, index, name, False, dt, len(e.stages), last, e.best_residual,
                      str(e), dc)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    check(sol, d, tol)
    return Result(seed, index, name, True, dt, len(sol.stages), sol.stages[-1].stage.value,
                  float(sol.residual_history[-1]), cpu_seconds=dc)


def _task(args) -> Result:
    seed, index, name, time_limit, dist, cpu, tol = args
    return solve_one(seed, index, name, time_limit, dist, cpu, tol)


def run(seed: int, count: int, problems=PROBLEMS, jobs: int = 1, time_limit: float | None = 20.0,
        dist: Distribution = WIDE, start: int = 0, cpu: bool = False,
        tol: float = 1e-10) -> list[Result]:
    """Solve ``count`` problems of ``seed`` (indices ``start ...``) for each of ``problems``
    on ``jobs`` processes (``1``: in this process; ``cpu``: the time limit in CPU
    seconds; ``tol``: the solver's and the check's)."""
    tasks = [(seed, i, p, time_limit, dist, cpu, tol) for i in range(start, start + count)
             for p in problems]
    if jobs == 1:
        return [_task(t) for t in tasks]
    # spawned, not forked: each worker imports numpy afresh with the one-thread BLAS
    # settings above (under pytest numpy is imported before this module, and forked
    # workers then ran two BLAS threads each on two cores: seed 7 lost three solves)
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(_task, tasks, chunksize=1))


def report(results: list[Result], slowest: int = 10) -> str:
    """Counts per problem, the slowest ``slowest`` solves and every failure."""
    lines = []
    for p in dict.fromkeys(r.problem for r in results):
        rs = [r for r in results if r.problem == p]
        ok = sum(r.ok for r in rs)
        lines.append(f"{p:24s} {ok}/{len(rs)} solved, slowest {max(r.seconds for r in rs):.2f} s "
                     f"({max(r.cpu_seconds for r in rs):.2f} s CPU)")
    lines.append(f"slowest {slowest}:")
    for r in sorted(results, key=lambda r: -r.seconds)[:slowest]:
        lines.append(f"  {r.seconds:7.2f} s  seed {r.seed} #{r.index:<4d} {r.problem:24s} "
                     f"{'ok' if r.ok else 'FAILED'} after {r.stages} stages ({r.last_stage})")
    for r in results:
        if not r.ok:
            lines.append(f"failed: seed {r.seed} #{r.index} {r.problem}: {r.message}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--time-limit", type=float, default=20.0, help="seconds; 0 for none")
    ap.add_argument("--problems", default=",".join(PROBLEMS))
    ap.add_argument("--narrow", action="store_true", help="the earlier, narrower distribution")
    ap.add_argument("--cpu", action="store_true", help="the time limit in CPU seconds")
    ap.add_argument("--tol", type=float, default=1e-10, help="solve_bvp's tol (a diagnostic)")
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run(a.seed, a.count, tuple(a.problems.split(",")), a.jobs, a.time_limit or None,
              NARROW if a.narrow else WIDE, a.start, a.cpu, a.tol)
    print(report(res))
    print(f"{len(res)} solves in {time.perf_counter() - t0:.1f} s on {a.jobs} processes, "
          f"load {os.getloadavg()[0]:.2f}")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump([asdict(r) for r in res], f, indent=1)
    return 0 if all(r.ok for r in res) else 1


if __name__ == "__main__":
    sys.exit(main())
