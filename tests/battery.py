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

The SE(3) battery (:func:`problem_se3`, distribution :data:`SE3_WIDE`) draws a
rigid body in an ideal fluid and its boundary data, shared by the four problems of
an index: an ellipsoid of semi-axes ``L (1, s1, s2)`` (``L`` log-uniform in
[0.2, 2] m, ``s1, s2`` in [0.2, 1]) and mass log-uniform in [0.5, 50] kg, its
inertia about the centre of mass, an added inertia and an anisotropic added mass
(up to 1 and 2 times the body's per principal axis) with their own principal axes
rotated uniformly, and half the draws measured at a reference point ``c`` up to
``L`` from the centre of mass (``I = T^T diag(...) T``, the metric of
``sasaki.derive.lie.metric.rigid_body``'s ``offset``), so the metric couples
rotation and translation; a draw whose eigenvalue ratio exceeds 100 is drawn
again. The end poses differ by a rotation of 0 to 178 degrees about a uniform
axis and a translation of 0 to 10 body lengths (``2 L``) in a uniform direction,
``|omega|`` is uniform in [0, 3] rad/s and ``|v|`` in [0, 3 L] m/s at each end,
``T`` uniform in [0.5, 12] s; ``W1`` data of ``quintic_tension`` uniform in
[-1, 1]^3 (rotation) and [-L, L]^3 (translation).

Run as a script it solves a seed on a process pool, one solver per core (BLAS
pinned to one thread), and prints the counts and the slowest ten solves::

    python tests/battery.py --seed 2024 --count 200 --jobs 2 [--time-limit 20] [--cpu]
    python tests/battery.py --group SE3 --seed 2026 --count 200 --jobs 2

``--tol`` sets the solver's ``tol`` and the residual bound of :func:`check` (the
battery's standard is the default, 1e-10: a diagnostic, to tell problems the
ladder cannot solve from those stopped at the rounding floor of their data).
``--cpu`` counts the time limit in the solver process's CPU seconds
(``time.process_time``) instead of wall seconds: on a machine whose cores other
jobs share, the limit then means what it means on an idle core (the direct rung's
IPOPT then gets ``max_cpu_time``, :func:`sasaki.bvp.budget.ipopt_limit`).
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

from sasaki import se3, so3  # noqa: E402
from sasaki.bvp import solve_bvp  # noqa: E402
from sasaki.bvp.problems import STATE  # noqa: E402
from sasaki.errors import BVPConvergenceError  # noqa: E402
from sasaki.layouts import slices  # noqa: E402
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


@dataclass(frozen=True)
class SE3Distribution:
    """Ranges of the SE(3) battery's data (see the module docstring)."""

    max_angle_deg: float = 178.0
    max_body_lengths: float = 10.0
    max_omega: float = 3.0
    max_speed_lengths: float = 3.0
    T: tuple[float, float] = (0.5, 12.0)
    max_ratio: float = 100.0
    L: tuple[float, float] = (0.2, 2.0)
    mass: tuple[float, float] = (0.5, 50.0)


SE3_WIDE = SE3Distribution()


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return math.exp(rng.uniform(math.log(lo), math.log(hi)))


def _rotated(rng: np.random.Generator, diag: np.ndarray) -> np.ndarray:
    Q = so3.exp(rng.uniform(0.0, np.pi) * _unit(rng))
    A = Q @ np.diag(diag) @ Q.T
    return 0.5 * (A + A.T)


def _se3_metric_draw(rng: np.random.Generator, dist: SE3Distribution) -> tuple[np.ndarray, float]:
    """One draw of the body in the fluid: ``(I, L)`` (the module docstring)."""
    L = _log_uniform(rng, *dist.L)
    m = _log_uniform(rng, *dist.mass)
    a, b, c = L * np.array([1.0, *rng.uniform(0.2, 1.0, 2)])
    moments = m / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    I = np.zeros((6, 6))  # noqa: E741
    I[:3, :3] = _rotated(rng, moments * (1.0 + rng.uniform(0.0, 1.0, 3)))
    I[3:, 3:] = _rotated(rng, m * (1.0 + rng.uniform(0.0, 2.0, 3)))
    if rng.uniform() < 0.5:  # measured at a reference point off the centre of mass
        T = np.eye(6)
        T[3:, :3] = so3.hat(rng.uniform(0.0, L) * _unit(rng))
        I = T.T @ I @ T  # noqa: E741
    return 0.5 * (I + I.T), L


def se3_metric(rng: np.random.Generator, dist: SE3Distribution = SE3_WIDE
               ) -> tuple[np.ndarray, float]:
    """A coupled metric ``I`` (6x6 SPD, kg m^2 / kg m / kg blocks) and the body's
    half length ``L`` (m), its eigenvalue ratio at most ``dist.max_ratio``."""
    while True:
        I, L = _se3_metric_draw(rng, dist)  # noqa: E741
        w = np.linalg.eigvalsh(I)
        if w[-1] <= dist.max_ratio * w[0]:
            return I, L


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    return g


def problem_se3(seed: int, index: int, name: str, dist: SE3Distribution = SE3_WIDE
                ) -> tuple[dict, dict]:
    """``(data, options)`` of SE(3) problem ``index`` of ``seed``: the keyword arguments
    of :func:`sasaki.solve_bvp` for ``name`` on SE(3), the poses as ``R0``, ``RT``
    (4x4) and the metric as ``metric`` (data shared by the four problems of an
    index)."""
    rng = np.random.default_rng([seed, index, 3])
    I, L = se3_metric(rng, dist)  # noqa: E741
    R0 = so3.exp(rng.uniform(0.0, np.pi) * _unit(rng))
    R1 = R0 @ so3.exp(np.deg2rad(rng.uniform(0.0, dist.max_angle_deg)) * _unit(rng))
    p0 = L * rng.normal(size=3)
    p1 = p0 + rng.uniform(0.0, dist.max_body_lengths * 2.0 * L) * _unit(rng)
    twists = [np.concatenate([rng.uniform(0.0, dist.max_omega) * _unit(rng),
                              rng.uniform(0.0, dist.max_speed_lengths * L) * _unit(rng)])
              for _ in range(2)]
    T = rng.uniform(*dist.T)
    W1 = np.concatenate([rng.uniform(-1.0, 1.0, (2, 3)), L * rng.uniform(-1.0, 1.0, (2, 3))],
                        axis=1)
    d = dict(T=T, R0=_pose(R0, p0), RT=_pose(R1, p1), Omega0=twists[0], OmegaT=twists[1],
             metric=I, group="SE3")
    kw = dict(TENSIONS[name])
    if name == "quintic_tension":
        kw.update(W1_0=W1[0], W1_T=W1[1])
    return d, kw


def check_se3(sol, d: dict, tol: float = 1e-10) -> None:
    """The returned SE(3) curve meets the data of the continuous problem: raises
    ``AssertionError`` otherwise (the end pose to 1e-9 in the twist of
    ``g(T)^{-1} RT``, the end twists to 1e-9, the start twist exactly)."""
    W0 = slices("se3_cubic")["W0"]
    assert sol.residual_history[-1] <= tol, sol.residual_history[-1]
    gap = se3.log(se3.inverse(np.asarray(sol.pose(d["T"]))) @ d["RT"])
    assert np.abs(gap).max() <= 1e-9, gap
    assert np.abs(sol(d["T"])[W0] - d["OmegaT"]).max() <= 1e-9
    assert np.abs(sol.y0[W0] - d["Omega0"]).max() == 0.0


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
    clean: bool = True


def check(sol, d: dict, tol: float = 1e-10) -> None:
    """The returned curve meets the data of the continuous problem (not only the
    discrete residual ``<= tol``): raises ``AssertionError`` otherwise."""
    assert sol.residual_history[-1] <= tol, sol.residual_history[-1]
    assert so3.distance(sol.R(d["T"]), d["RT"]) <= 1e-9
    assert np.abs(sol(d["T"])[STATE["W0"]] - d["OmegaT"]).max() <= 1e-9
    assert np.abs(sol.y0[STATE["W0"]] - d["Omega0"]).max() == 0.0


#: the battery of each group: its problem generator, its check, its distribution
GROUPS = {"SO3": (problem, check, WIDE), "SE3": (problem_se3, check_se3, SE3_WIDE)}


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
              dist: Distribution | SE3Distribution | None = None, cpu: bool = False,
              tol: float = 1e-10, group: str = "SO3", **options) -> Result:
    """Solve one battery problem of ``group`` (``"SO3"`` or ``"SE3"``; ``dist``: its
    distribution, by default the group's, :data:`GROUPS`; ``cpu``: the time limit in CPU
    seconds, :func:`cpu_clock`); a failure is a :class:`Result`, an accepted but wrong
    solution an ``AssertionError``."""
    make, verify, default = GROUPS[group]
    d, kw = make(seed, index, name, default if dist is None else dist)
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
    verify(sol, d, tol)
    return Result(seed, index, name, True, dt, len(sol.stages), sol.stages[-1].stage.value,
                  float(sol.residual_history[-1]), cpu_seconds=dc)


def _task(args) -> Result:
    seed, index, name, time_limit, dist, cpu, tol, group, strict = args
    if strict:
        return solve_one(seed, index, name, time_limit, dist, cpu, tol, group)
    try:
        return solve_one(seed, index, name, time_limit, dist, cpu, tol, group)
    except AssertionError as e:  # counted, not raised: an unclean failure or a wrong curve
        return Result(seed, index, name, False, math.nan, 0, "none", math.nan,
                      f"not clean: {e!r}", clean=False)


def run(seed: int, count: int, problems=PROBLEMS, jobs: int = 1, time_limit: float | None = 20.0,
        dist: Distribution | SE3Distribution | None = None, start: int = 0, cpu: bool = False,
        tol: float = 1e-10, group: str = "SO3", strict: bool = True) -> list[Result]:
    """Solve ``count`` problems of ``seed`` (indices ``start ...``) for each of ``problems``
    on ``jobs`` processes (``1``: in this process; ``cpu``: the time limit in CPU
    seconds; ``tol``: the solver's and the check's; ``group``: ``"SO3"`` or ``"SE3"``,
    ``dist`` by default its distribution; ``strict``: an ``AssertionError`` of a solve,
    a wrong curve or an unclean failure, is raised, else recorded as a
    ``Result(clean=False)``)."""
    tasks = [(seed, i, p, time_limit, dist, cpu, tol, group, strict)
             for i in range(start, start + count) for p in problems]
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
        unclean = sum(not r.clean for r in rs)
        lines.append(f"{p:24s} {ok}/{len(rs)} solved, slowest {max(r.seconds for r in rs):.2f} s "
                     f"({max(r.cpu_seconds for r in rs):.2f} s CPU)"
                     + (f", {unclean} not clean" if unclean else ""))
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
    ap.add_argument("--group", choices=sorted(GROUPS), default="SO3",
                    help="the configuration group (SE3: coupled metrics, SE3_WIDE)")
    ap.add_argument("--cpu", action="store_true", help="the time limit in CPU seconds")
    ap.add_argument("--tol", type=float, default=1e-10, help="solve_bvp's tol (a diagnostic)")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--lenient", action="store_true",
                    help="record an unclean failure or a wrong curve instead of stopping")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run(a.seed, a.count, tuple(a.problems.split(",")), a.jobs, a.time_limit or None,
              NARROW if a.narrow else None, a.start, a.cpu, a.tol, a.group, not a.lenient)
    print(report(res))
    print(f"{len(res)} solves in {time.perf_counter() - t0:.1f} s on {a.jobs} processes, "
          f"load {os.getloadavg()[0]:.2f}")
    if a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump([asdict(r) for r in res], f, indent=1)
    return 0 if all(r.ok for r in res) else 1


if __name__ == "__main__":
    sys.exit(main())
