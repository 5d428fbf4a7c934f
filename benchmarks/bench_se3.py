"""SE(3) against its anchors, measured side by side in one run.

1. **Geodesics**: 100 random pose pairs (T = 1 s) with a coupled metric, a body in
   an ideal fluid (Kirchhoff, 𝕀 = diag(J + J_a, m 1 + M_a) with an anisotropic
   added mass M_a; diagonal, in the body's principal axes, because geomstats 2.8
   ignores the off-diagonal entries of any other metric,
   ``baselines/geomstats_se3.py``). Ours, ``solve_bvp("geodesic", ...,
   group="SE3", metric=I)``, against geomstats' left-invariant ``log`` on
   ``SpecialEuclidean(3)``: the success rate of each (a solve succeeds when its
   twist, re-exponentiated by an accurate Euler-Poincare integration, ends within
   1e-6 of the target pose; the same judge for both), their agreement where
   both succeed, the time per solve and the ratio of the medians.
2. **Cubics**: our exact cubic (``solve_bvp("cubic", ...)``) against Belta &
   Kumar's projection method (``baselines/belta_kumar.py``) on the same pose
   pairs, T = 2 s, with end twists drawn per pair: the covariant acceleration cost
   ``1/2 int |W1|_I^2`` of each, computed from the sampled curves alone
   (``baselines/cost.py``), and the gap ``cost(BK) / cost(ours) - 1`` (median,
   smallest, and how many pairs ours costs less); how many first solves returned
   the direct rung's cubic because Newton's cost more than the product guess
   (``sasaki/bvp/least_cost.py``).
3. **Splines**: the variational SE(3) cubic spline (``solve_spline`` on SE(3), if
   it takes ``group=``) against the naive spline (``RotationSpline`` +
   ``CubicSpline``) through the same waypoints, by the same cost; not run where
   ``solve_spline`` has no SE(3).
4. **Speed against ourselves**: an SE(3) cubic against the SO(3) cubic of the
   same rotations, inertia and angular end velocities (best of 3 each, ``--repeat``,
   the two alternating; median ratio over 10 pairs).

Run: ``python benchmarks/bench_se3.py [--pairs 100] [--out FILE.md]``; it prints a
markdown report (machine, load, date, commit) and writes it atomically to
``--out``. ``make bench`` calls :func:`run`.
"""
from __future__ import annotations

import argparse
import inspect
import os
import platform
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

# One BLAS thread for every solve, ours and geomstats' alike (set before numpy loads
# OpenBLAS; no effect when numpy is loaded already, as under ``make bench``): on a
# loaded 2-core machine a threaded OpenBLAS spends ~20 ms waking its threads per call
# on these 2x2 to 32x32 matrices (scipy's expm of a 2x2: 20 ms against 20 us on one
# thread), more than our whole geodesic solve; none of the solves gains from threads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from baselines import cost as costs  # noqa: E402
from baselines.belta_kumar import belta_kumar_cubic  # noqa: E402
from baselines.naive_spline import naive_spline  # noqa: E402

from sasaki import se3, so3  # noqa: E402
from sasaki.bvp import solve_bvp  # noqa: E402
from sasaki.errors import BVPConvergenceError  # noqa: E402
from sasaki.fileio import write_text  # noqa: E402
from sasaki.layouts import slices  # noqa: E402

W0 = slices("se3_cubic")["W0"]
#: samples of a curve for its cost (uniform; the cost's stencil is of order 8)
SAMPLES = 801
#: the geodesics' and the cubics' horizons (s)
T_GEODESIC, T_CUBIC = 1.0, 2.0
#: solve_bvp's backend for every solve of ours (``--backend``)
BACKEND = {"backend": "auto"}
#: the benchmark's parts, in the order they run (``--parts``)
PARTS = ("geodesic", "cubic", "spline", "speed")
#: the segments of the cubic's solves from Belta-Kumar's curve (None: solve_bvp's own)
AGAIN_SEGMENTS = (None, 4, 8, 16)


def kirchhoff() -> tuple[np.ndarray, float]:
    """The benchmark's metric: an ellipsoid of semi-axes (0.6, 0.3, 0.2) m and
    200 kg in water, with the added inertia and mass of a prolate body (larger
    across than along): ``(I, L)``, L the largest semi-axis (m)."""
    m, (a, b, c) = 200.0, (0.6, 0.3, 0.2)
    J = m / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    J_a = np.array([0.05, 0.3, 0.3]) * J  # J + J_a still a body's (Belta-Kumar)
    M_a = m * np.array([0.1, 0.8, 1.4])
    return np.diag(np.concatenate([J + J_a, m + M_a])), a


def pose_pairs(n: int, L: float, seed: int = 27) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` pose pairs: a uniform start, a relative rotation of 0 to 150 degrees
    about a uniform axis and a translation of 0 to 4 body lengths (``2 L``)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        u = rng.normal(size=(3, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        g0 = se3.exp(np.concatenate([rng.uniform(0, np.pi) * u[0], L * rng.normal(size=3)]))
        rel = np.eye(4)
        rel[:3, :3] = so3.exp(np.deg2rad(rng.uniform(0.0, 150.0)) * u[1])
        rel[:3, 3] = rng.uniform(0.0, 8.0 * L) * u[2]
        out.append((g0, g0 @ rel))
    return out


def end_twists(n: int, L: float, seed: int = 28) -> np.ndarray:
    """``(n, 2, 6)`` end twists of the cubics: ``|omega| <= 1`` rad/s, ``|v| <= L`` m/s."""
    rng = np.random.default_rng(seed)
    tw = rng.normal(size=(n, 2, 6))
    tw[..., :3] *= rng.uniform(0, 1, (n, 2, 1)) / np.linalg.norm(tw[..., :3], axis=-1,
                                                                  keepdims=True)
    tw[..., 3:] *= L * rng.uniform(0, 1, (n, 2, 1)) / np.linalg.norm(tw[..., 3:], axis=-1,
                                                                      keepdims=True)
    return tw


def have_se3() -> tuple[bool, str]:
    """Whether ``solve_bvp`` solves on SE(3) here, and if not, why."""
    if "group" not in inspect.signature(solve_bvp).parameters:
        return False, "solve_bvp takes no group="
    gen = HERE.parent / "generated"
    if not (gen / "numpy_se3_cubic.py").exists():
        return False, "no generated SE(3) systems"
    if BACKEND["backend"] != "numpy" and not (gen / "c_se3_cubic.c").exists():
        return False, "no generated SE(3) C (run with --backend numpy)"
    return True, ""


def _ours(problem: str, T: float, g0, g1, I, **kw):  # noqa: E741
    """``(solution or None, seconds)`` of one SE(3) solve."""
    t0 = time.perf_counter()
    try:
        sol = solve_bvp(problem, T, g0, g1, group="SE3", metric=I, **BACKEND, **kw)
    except BVPConvergenceError:
        sol = None
    return sol, time.perf_counter() - t0


def _median(x) -> float:
    x = [v for v in x if np.isfinite(v)]
    return float(np.median(x)) if x else float("nan")


def _extreme(f, x) -> float:
    return float(f(x)) if len(x) else float("nan")


def _energy(xi: np.ndarray, I) -> float:  # noqa: E741
    """``1/2 xi^T I xi``, the energy of the geodesic of twist ``xi`` over unit time
    (constant along it; the log is the geodesic of least energy)."""
    return float(0.5 * xi @ I @ xi)


def geodesics(pairs, I, ours: bool) -> dict:  # noqa: E741
    """Part 1: ours against geomstats' log on ``pairs`` (module docstring); each twist
    judged by :func:`baselines.geomstats_se3.judge`, whose own largest error is kept."""
    from baselines.geomstats_se3 import ENDPOINT_TOL, geomstats_twist, judge

    if ours:  # the first solve compiles or loads the system: not timed
        _ours("geodesic", T_GEODESIC, *pairs[0], I)
    rec, judge_err, failed = [], 0.0, []
    for k, (g0, g1) in enumerate(pairs):
        tw_g, s_g = geomstats_twist(g0, g1, I)
        e_g, j_g = judge(g0, tw_g, g1, I)
        tw_o, e_o, j_o, s_o = np.full(6, np.nan), np.inf, 0.0, float("nan")
        if ours:
            sol, s_o = _ours("geodesic", T_GEODESIC, g0, g1, I)
            if sol is not None:
                tw_o = sol.y0[W0] * T_GEODESIC  # the twist over unit time
                e_o, j_o = judge(g0, tw_o, g1, I)
            if e_o > ENDPOINT_TOL:
                failed.append((k, e_o))
        # the judge's own error where its verdict could turn (within 1e3 x the tolerance)
        judge_err = max([judge_err] + [j for e, j in ((e_g, j_g), (e_o, j_o))
                                       if e <= 1e3 * ENDPOINT_TOL])
        rec.append((e_o <= ENDPOINT_TOL, e_g <= ENDPOINT_TOL, float(np.abs(tw_o - tw_g).max()),
                    s_o, s_g, _energy(tw_o, I), _energy(tw_g, I)))
    ok_o, ok_g, gap, s_o, s_g, E_o, E_g = (np.array(c) for c in zip(*rec))
    both = ok_o & ok_g
    same = both & (gap <= 1e-6)
    other = both & ~same
    return dict(n=len(pairs), ours_ok=int(ok_o.sum()), geomstats_ok=int(ok_g.sum()),
                both=int(both.sum()), agree_median=_median(gap[same]),
                agree_max=_extreme(np.max, gap[same]), same=int(same.sum()),
                other_median=_median(gap[other]), judge_err=judge_err,
                other_ours_lower=int((E_o[other] < E_g[other]).sum()),
                other_energy_ratio=_median(E_o[other] / E_g[other]),
                ours_failed=failed, ours_s=_median(s_o), geomstats_s=_median(s_g),
                ratio=_median(s_g) / _median(s_o) if ours else float("nan"))


def curve_guess(t: np.ndarray, g: np.ndarray, I) -> callable:  # noqa: E741
    """``solve_bvp``'s ``initial=`` for a cubic from a sampled curve ``g(t)``: ``t ->
    states`` ``(pose row-major, W0, W1)``, the twists and covariant acceleration of the
    samples (:mod:`baselines.cost`) interpolated linearly, the pose likewise."""
    xi, dxi = costs.twists(t, g)
    W1 = costs.covariant_acceleration(xi, dxi, I)
    table = np.concatenate([g.reshape(len(t), 16), xi, W1], axis=1)

    def states(tq):
        tq = np.atleast_1d(np.asarray(tq, dtype=float))
        return np.stack([np.interp(tq, t, col) for col in table.T], axis=1)

    return states


def _cubic_cost(t, g0, g1, tw, I, **kw) -> float:  # noqa: E741
    """The sampled-curve cost of our cubic from ``(g0, tw[0])`` to ``(g1, tw[1])`` (NaN
    when it does not converge)."""
    sol, _ = _ours("cubic", T_CUBIC, g0, g1, I, Omega0=tw[0], OmegaT=tw[1], **kw)
    c = costs.acceleration_cost(t, np.asarray(sol.pose(t)), I) if sol else np.nan
    return c if np.isfinite(c) else np.inf


def cubics(pairs, twists, I) -> dict:  # noqa: E741
    """Part 2: the exact cubic against Belta-Kumar's, by the sampled-curve cost; where
    ours costs more, ours again from Belta-Kumar's curve (``initial=``) on each of
    ``AGAIN_SEGMENTS`` (Newton keeps nearer its guess on more segments), the cheapest
    converged kept."""
    t = np.linspace(0.0, T_CUBIC, SAMPLES)
    rec = []
    for (g0, g1), tw in zip(pairs, twists):
        bk = belta_kumar_cubic(T_CUBIC, g0, g1, tw[0], tw[1], I, t)
        c_b = costs.acceleration_cost(t, bk, I)
        sol, _ = _ours("cubic", T_CUBIC, g0, g1, I, Omega0=tw[0], OmegaT=tw[1])
        c_o = costs.acceleration_cost(t, np.asarray(sol.pose(t)), I) if sol else np.nan
        # a step solved but another's solution returned: Newton's cubic cost more than
        # the product guess, and the direct rung's was cheaper (sasaki.bvp.least_cost)
        went_on = sol is not None and any(r.ok and not r.chosen for r in sol.stages)
        c_r = np.nan
        if not c_o < c_b:  # ours lost or failed: again from Belta-Kumar's curve
            c_r = min(_cubic_cost(t, g0, g1, tw, I, initial=curve_guess(t, bk, I),
                                  segments=M) for M in AGAIN_SEGMENTS)
        rec.append((c_o, c_b, c_r, went_on))
    c_o, c_b, c_r, went_on = (np.array(c) for c in zip(*rec))
    gap = c_b / c_o - 1.0
    solved = np.isfinite(c_o)
    again = ~(c_o < c_b)
    best = np.fmin(c_o, c_r)  # the cheaper of ours' solves (NaN: not solved, inf: none)
    gap_best = c_b / best - 1.0
    return dict(n=len(pairs), solved=int(solved.sum()), lower=int((gap[solved] > 0).sum()),
                gap_median=_median(gap), gap_min=_extreme(np.min, gap[solved]),
                gap_max=_extreme(np.max, gap[solved]), cost_median=_median(c_o),
                went_on=int(went_on.sum()),
                again=int(again.sum()), again_lower=int((c_r[again] < c_b[again]).sum()),
                again_gaps=(c_b[again] / c_r[again] - 1.0).tolist(),
                best_lower=int((gap_best > 0).sum()), best_median=_median(gap_best),
                best_min=_extreme(np.min, gap_best[np.isfinite(gap_best)]))


def splines(I, L: float, n_sets: int = 20) -> dict:  # noqa: E741
    """Part 3: the variational SE(3) spline against the naive one (if it exists)."""
    from sasaki.spline import solve_spline

    if "group" not in inspect.signature(solve_spline).parameters:
        return dict(run=False, why="solve_spline takes no group=")
    rng = np.random.default_rng(29)
    rec = []
    for _ in range(n_sets):
        knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.8, 1.6, 5))])
        poses = [se3.exp(np.concatenate([rng.normal(size=3), L * rng.normal(size=3)]))]
        for _ in range(5):
            poses.append(poses[-1] @ se3.exp(np.concatenate([0.5 * rng.normal(size=3),
                                                             L * rng.normal(size=3)])))
        poses = np.array(poses)
        t = np.linspace(0.0, knots[-1], 4 * SAMPLES)
        try:
            sol = solve_spline("cubic", knots, poses, group="SE3", metric=I, **BACKEND)
            c_o = costs.acceleration_cost(t, np.asarray(sol.pose(t)), I)
        except BVPConvergenceError:
            c_o = np.nan
        rec.append((c_o, costs.acceleration_cost(t, naive_spline(knots, poses, t), I)))
    c_o, c_n = (np.array(c) for c in zip(*rec))
    gap = c_n / c_o - 1.0
    ok = np.isfinite(gap)
    return dict(run=True, n=len(rec), solved=int(ok.sum()), lower=int((gap[ok] >= 0).sum()),
                gap_median=_median(gap), gap_min=_extreme(np.min, gap[ok]),
                gap_max=_extreme(np.max, gap[ok]))


def vacuum(I: np.ndarray) -> np.ndarray:  # noqa: E741
    """The benchmark's body without its fluid's coupling: ``diag(J, m I3)`` with ``J``
    the rotation block of ``I`` and ``m`` the mean of its translation block's diagonal.
    Its SE(3) cubic's rotation is the SO(3) cubic of ``J`` (the decoupling law), so it
    is the SE(3) problem comparable with that SO(3) one."""
    return np.diag(np.concatenate([np.diag(I)[:3], [float(np.mean(np.diag(I)[3:]))] * 3]))


def speed(pairs, twists, I, n: int = 10, repeat: int = 3) -> dict:  # noqa: E741
    """Part 4: the SE(3) cubic against the SO(3) cubic of the rotational data, with the
    body in water (``I``: the added mass's Munk moment couples rotation and
    translation, a harder problem than the SO(3) one) and in vacuum (:func:`vacuum`:
    the comparable problem); each time the best of ``repeat`` solves (more on a loaded
    machine, where the best of 3 of a 2 ms solve still carries other jobs' time), the
    SE(3) and the SO(3) solves of a pair alternating after one warm-up each
    (``bench_bvp.paired``): both minima from the same seconds of a shared machine,
    whose load changes within seconds."""
    from bench_bvp import paired

    J = I[:3, :3]
    res: dict = {"n": n, "repeat": repeat}
    for key, metric in (("", I), ("vacuum_", vacuum(I))):
        ratios, t3, t6 = [], [], []
        for (g0, g1), tw in list(zip(pairs, twists))[:n]:
            b, a = paired(lambda g0=g0, g1=g1, tw=tw, metric=metric: solve_bvp(
                "cubic", T_CUBIC, g0, g1, tw[0], tw[1], group="SE3", metric=metric,
                **BACKEND), lambda g0=g0, g1=g1, tw=tw: solve_bvp(
                "cubic", T_CUBIC, g0[:3, :3], g1[:3, :3], tw[0, :3], tw[1, :3], J=J,
                **BACKEND), rounds=repeat, inner=1)
            t3.append(a)
            t6.append(b)
            ratios.append(b / a)
        res.update({f"{key}so3_s": _median(t3), f"{key}se3_s": _median(t6),
                    f"{key}ratio": _median(ratios), f"{key}ratio_max": float(np.max(ratios))})
    return res


def machine() -> str:
    """The CPU model (``lscpu``), the core count and the load now."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        model = next(ln.split(":", 1)[1].strip() for ln in out.splitlines()
                     if ln.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        model = platform.processor() or platform.machine()
    return f"{model}, {os.cpu_count()} cores"


def _load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def measure(n_pairs: int = 100, n_speed: int = 10, n_sets: int = 20,
            parts: tuple[str, ...] = PARTS, repeat: int = 3) -> dict:
    """The ``parts`` on ``n_pairs`` pairs (the speed part on ``n_speed`` of them, the
    splines on ``n_sets`` waypoint sets); parts that need what is missing are not run."""
    I, L = kirchhoff()  # noqa: E741
    pairs, twists = pose_pairs(n_pairs, L), end_twists(n_pairs, L)
    ours, why = have_se3()
    res = dict(date=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
               machine=machine(), load_start=_load(), commit=_commit(), pairs=n_pairs,
               metric=np.diag(I).round(3).tolist(), L=L, why=why, backend=BACKEND["backend"],
               blas_threads=os.environ.get("OPENBLAS_NUM_THREADS", "unset"))
    if "geodesic" in parts:
        res["geodesic"] = geodesics(pairs, I, ours)
    if ours and "cubic" in parts:
        res["cubic"] = cubics(pairs, twists, I)
    if ours and "spline" in parts:
        res["spline"] = splines(I, L, n_sets)
    if ours and "speed" in parts:
        res["speed"] = speed(pairs, twists, I, min(n_speed, n_pairs), repeat)
    res["load_end"] = _load()
    return res


def _f(x: float, fmt: str = ".2e") -> str:
    return "n/a" if not np.isfinite(x) else format(x, fmt)


def _geodesic_table(r: dict, ours: bool) -> list[str]:
    g, n = r["geodesic"], r["geodesic"]["n"]
    yours = f"{g['ours_ok']}/{n}" if ours else f"not run ({r['why']})"
    failed = ", ".join(f"{k} ({e:.1e})" for k, e in g.get("ours_failed", [])) or "none"
    return [
        f"| geodesics, T = {T_GEODESIC:g} s, {n} pairs | ours | geomstats 2.8 |", "|---|---|---|",
        f"| solved (re-exponentiated end pose within 1e-6) | {yours} | {g['geomstats_ok']}/{n} |",
        f"| median time per solve | {_f(1e3 * g['ours_s'], '.2f')} ms | "
        f"{_f(1e3 * g['geomstats_s'], '.1f')} ms |",
        f"| time ratio, geomstats / ours (medians) | {_f(g['ratio'], '.0f')}x | |",
        f"| where both solved: the same geodesic (twists within 1e-6) | {g['same']}/{g['both']} "
        f"| |",
        f"| twist agreement on those: median, max | {_f(g['agree_median'])}, "
        f"{_f(g['agree_max'])} | |",
        f"| the others (another geodesic, both ends within 1e-6): median twist gap | "
        f"{_f(g.get('other_median', np.nan), '.3g')} | |",
        f"| ... of those, ours of lower energy; median energy ratio ours/geomstats | "
        f"{g.get('other_ours_lower', 0)}/{g['both'] - g['same']}; "
        f"{_f(g.get('other_energy_ratio', np.nan), '.3g')} | |",
        f"| the judge's own largest error, on every twist ending within 1e-3 (DOP853 at "
        f"1e-12 against 1e-13) | "
        f"{_f(g.get('judge_err', np.nan))} | |",
        f"| ours not solved: pair (end-pose error) | {failed} | |",
    ]


def _cubic_table(c: dict) -> list[str]:
    again = ", ".join(_f(x, ".3g") for x in c.get("again_gaps", [])) or "none"
    return [
        "", f"| cubics, T = {T_CUBIC:g} s, {c['n']} pairs, end twists drawn | value |",
        "|---|---|",
        f"| ours solved | {c['solved']}/{c['n']} |",
        f"| ours cheaper than Belta-Kumar | {c['lower']}/{c['solved']} |",
        f"| gap cost(BK)/cost(ours) - 1: median, smallest, largest | {_f(c['gap_median'], '.3g')}, "
        f"{_f(c['gap_min'], '.3g')}, {_f(c['gap_max'], '.3g')} |",
        f"| median cost of ours (J/s, 1/2 int W1^T I W1) | {_f(c['cost_median'], '.4g')} |",
        f"| first solves that went past Newton's cubic, dearer than the product guess, to "
        f"the direct rung's | {c.get('went_on', 0)} |",
        f"| pairs solved again from Belta-Kumar's curve (initial=; {AGAIN_SEGMENTS} "
        f"segments, the cheapest kept) | {c.get('again', 0)} |",
        f"| ... of those, ours then cheaper than Belta-Kumar; their gaps | "
        f"{c.get('again_lower', 0)}/{c.get('again', 0)}; {again} |",
        f"| the cheaper of ours' solves cheaper than Belta-Kumar | "
        f"{c.get('best_lower', 0)}/{c['n']} |",
        f"| its gap: median, smallest | {_f(c.get('best_median', np.nan), '.3g')}, "
        f"{_f(c.get('best_min', np.nan), '.3g')} |",
    ]


def _other_tables(r: dict) -> list[str]:
    lines = _cubic_table(r["cubic"]) if "cubic" in r else []
    if "spline" in r:
        sp = r["spline"]
        lines += ["", "| splines against the naive spline | value |", "|---|---|"]
        if sp["run"]:
            lines += [f"| waypoint sets (6 poses each); ours solved | {sp['n']}; "
                      f"{sp.get('solved', sp['n'])}/{sp['n']} |",
                      f"| ours costs no more | {sp['lower']}/{sp.get('solved', sp['n'])} |",
                      f"| gap cost(naive)/cost(ours) - 1: median, smallest, largest | "
                      f"{_f(sp['gap_median'], '.3g')}, {_f(sp['gap_min'], '.3g')}, "
                      f"{_f(sp.get('gap_max', np.nan), '.3g')} |"]
        else:
            lines += [f"| not run | {sp['why']} |"]
    if "speed" in r:
        s = r["speed"]
        lines += ["", f"| SE(3) cubic against the SO(3) cubic, {s['n']} pairs, best of "
                  f"{s.get('repeat', 3)} | value |", "|---|---|",
                  f"| median time SO(3), SE(3) | {_f(1e3 * s['so3_s'], '.2f')} ms, "
                  f"{_f(1e3 * s['se3_s'], '.2f')} ms |",
                  f"| time ratio SE(3)/SO(3): median, max | {_f(s['ratio'], '.2f')}, "
                  f"{_f(s['ratio_max'], '.2f')} |"]
        if "vacuum_ratio" in s:
            lines += [f"| in vacuum (diag(J, m 1)): median time SO(3), SE(3) | "
                      f"{_f(1e3 * s['vacuum_so3_s'], '.2f')} ms, "
                      f"{_f(1e3 * s['vacuum_se3_s'], '.2f')} ms |",
                      f"| in vacuum: time ratio SE(3)/SO(3): median, max | "
                      f"{_f(s['vacuum_ratio'], '.2f')}, {_f(s['vacuum_ratio_max'], '.2f')} |"]
    return lines


def report(r: dict) -> str:
    """The markdown report of :func:`measure`'s results."""
    head = [f"Measured {r['date']} on {r['machine']}, load {r['load_start']} at the start "
            f"and {r['load_end']} at the end (1/5/15 min), commit {r['commit']}. Metric "
            f"diag(J + J_a, m 1 + M_a) = diag({', '.join(f'{v:g}' for v in r['metric'])}) "
            f"(kg m^2, kg), body half length {r['L']:g} m; our solves on backend "
            f"{r.get('backend', 'auto')}, OPENBLAS_NUM_THREADS="
            f"{r.get('blas_threads', 'unset')}.", ""]
    ours = not r["why"]
    geo = _geodesic_table(r, ours) if "geodesic" in r else []
    return "\n".join(head + geo + (_other_tables(r) if ours else [])) + "\n"


def run() -> list[tuple[str, float, str, str]]:
    """``make bench``'s rows (``benchmarks/run.py``)."""
    r = measure()
    g = r["geodesic"]
    rows = [("se3 geodesic: geomstats solved", g["geomstats_ok"], "of 100", ""),
            ("se3 geodesic: geomstats median", 1e3 * g["geomstats_s"], "ms", "")]
    if "cubic" in r:
        rows += [("se3 geodesic: ours solved", g["ours_ok"], "of 100", ""),
                 ("se3 geodesic: ours median", 1e3 * g["ours_s"], "ms", ""),
                 ("se3 geodesic: geomstats/ours", g["ratio"], "x", "target >= 100"),
                 ("se3 geodesic: agreement max", g["agree_max"], "", "target 1e-8"),
                 ("se3 cubic: BK gap median", r["cubic"]["gap_median"], "", ""),
                 ("se3 cubic: BK gap smallest", r["cubic"]["gap_min"], "", "target > 0"),
                 ("se3/so3 cubic time, in water", r["speed"]["ratio"], "x", ""),
                 ("se3/so3 cubic time, in vacuum", r["speed"]["vacuum_ratio"], "x",
                  "target <= 3")]
    else:
        rows.append(("se3: ours not run", float("nan"), "", r["why"]))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=100)
    ap.add_argument("--speed-pairs", type=int, default=10)
    ap.add_argument("--spline-sets", type=int, default=20)
    ap.add_argument("--parts", default=",".join(PARTS),
                    help=f"comma-separated parts to run, of {','.join(PARTS)}")
    ap.add_argument("--backend", default="auto", help="solve_bvp's backend for ours")
    ap.add_argument("--repeat", type=int, default=3,
                    help="the speed part's best of this many solves (>= 1)")
    ap.add_argument("--out", help="write the markdown report here (atomically)")
    a = ap.parse_args(argv)
    BACKEND["backend"] = a.backend
    parts = tuple(p for p in a.parts.split(",") if p)
    if bad := [p for p in parts if p not in PARTS]:
        ap.error(f"--parts {','.join(bad)}: unknown part; choose from {','.join(PARTS)}")
    if a.repeat < 1:
        ap.error(f"--repeat {a.repeat}: the best of at least 1 solve; pass --repeat 3")
    text = report(measure(a.pairs, a.speed_pairs, a.spline_sets, parts, a.repeat))
    print(text, end="")
    if a.out:
        write_text(a.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
