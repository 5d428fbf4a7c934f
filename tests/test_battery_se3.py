"""The SE(3) robustness battery (tests/battery.py, ``problem_se3``): its distribution,
a subset in the default suite, and the full battery (``make test-battery-se3``, part of
``make test-battery``).

The solves need the SE(3) systems (``generated/numpy_se3_*.py`` and
``generated/c_se3_*.c``: the numpy reference alone takes seconds a solve) and
``solve_bvp(..., group="SE3")``; where either is missing their tests skip with
that reason, and the distribution's own tests still run.
"""
from __future__ import annotations

import inspect
import math
from pathlib import Path

import battery
import numpy as np
import pytest

from sasaki import se3, so3
from sasaki.bvp import solve_bvp

SEEDS = (2026, 11)
#: the issue's success floor: 99.5 % of each seed's 800 solves
FLOOR = 0.995
COUNT = 200

_GENERATED = Path(__file__).resolve().parents[1] / "generated"
_HAVE_SE3 = (all((_GENERATED / f"{k}_se3_cubic.{e}").exists() for k, e in (("numpy", "py"),
                                                                           ("c", "c")))
             and "group" in inspect.signature(solve_bvp).parameters)
needs_se3 = pytest.mark.skipif(not _HAVE_SE3,
                               reason="no generated SE(3) systems (numpy and C) or group= in "
                                      "solve_bvp")


def _draws(seed=2026, n=300):
    return [battery.problem_se3(seed, i, "cubic")[0] for i in range(n)]


def test_se3_metrics_are_coupled_spd_and_span_the_ratio_range():
    """Every metric is SPD with eigenvalue ratio <= 100, the draws reach beyond 50,
    and most couple rotation and translation (the offset's blocks, or added-mass
    principal axes not those of the inertia)."""
    ds = _draws()
    ratios = []
    for d in ds:
        I = d["metric"]  # noqa: E741
        assert np.array_equal(I, I.T)
        w = np.linalg.eigvalsh(I)
        assert w[0] > 0
        ratios.append(w[-1] / w[0])
    assert max(ratios) <= 100.0 and max(ratios) > 50.0 and min(ratios) < 10.0
    offset = [np.abs(d["metric"][3:, :3]).max() > 0 for d in ds]
    assert 0.3 < np.mean(offset) < 0.7
    # the translational block is anisotropic (the added mass): not a multiple of 1
    aniso = [np.ptp(np.linalg.eigvalsh(d["metric"][3:, 3:])) > 1e-3 for d in ds
             if not np.abs(d["metric"][3:, :3]).max()]
    assert all(aniso)


def test_se3_boundary_data_span_the_distribution():
    """Poses in SE(3), rotations between them up to 178 degrees (and beyond 170),
    T in [0.5, 12] s, six-vector end twists."""
    ds = _draws()
    angles = []
    for d in ds:
        g0, gT = d["R0"], d["RT"]
        for g in (g0, gT):
            assert np.abs(g[:3, :3].T @ g[:3, :3] - np.eye(3)).max() < 1e-12
            assert np.array_equal(g[3], [0.0, 0.0, 0.0, 1.0])
        angles.append(math.degrees(np.linalg.norm(so3.log(g0[:3, :3].T @ gT[:3, :3]))))
        assert 0.5 <= d["T"] <= 12.0
        assert d["Omega0"].shape == d["OmegaT"].shape == (6,)
        assert d["group"] == "SE3"
    assert max(angles) <= 178.0 + 1e-9 and max(angles) > 170.0


def test_se3_translations_are_up_to_ten_body_lengths():
    """Redraw the generator's body length alongside (same stream) and bound the
    translation by 10 body lengths, 2 L."""
    dist = battery.SE3_WIDE
    moves = []
    for i in range(300):
        rng = np.random.default_rng([2026, i, 3])
        _, L = battery.se3_metric(rng, dist)
        d, _ = battery.problem_se3(2026, i, "cubic")
        moves.append(np.linalg.norm(d["RT"][:3, 3] - d["R0"][:3, 3]) / (2 * L))
    assert max(moves) <= 10.0 and max(moves) > 9.0


def test_se3_problems_are_reproducible_and_share_their_data():
    a, ka = battery.problem_se3(11, 7, "quintic_tension")
    b, kb = battery.problem_se3(11, 7, "quintic_tension")
    c, kc = battery.problem_se3(11, 7, "cubic")
    for k in ("T", "R0", "RT", "Omega0", "OmegaT", "metric"):
        assert np.array_equal(a[k], b[k]) and np.array_equal(a[k], c[k])
    assert set(ka) == {"eps1", "eps2", "W1_0", "W1_T"} and kc == {}
    assert not np.array_equal(battery.problem_se3(11, 8, "cubic")[0]["R0"], a["R0"])


def test_se3_check_refuses_a_wrong_end_pose():
    """``check_se3`` sees an end pose off by 1e-8 (a stand-in solution that reports
    the data's end state except for that)."""
    d, _ = battery.problem_se3(2026, 0, "cubic")
    off = d["RT"] @ se3.exp(np.r_[0, 0, 0, 1e-8, 0, 0])

    class Stub:
        residual_history = [1e-12]
        y0 = np.r_[np.zeros(16), d["Omega0"], np.zeros(12)]

        def pose(self, t):
            return off

        def __call__(self, t):
            return np.r_[np.zeros(16), d["OmegaT"], np.zeros(12)]

    with pytest.raises(AssertionError):
        battery.check_se3(Stub(), d)
    off = d["RT"]
    battery.check_se3(Stub(), d)


@pytest.mark.slow
@needs_se3
def test_se3_battery_subset():
    """One data set x 4 problems, with the 20 s time limit in CPU seconds (so it does not
    depend on the machine's load): each either solved and checked against the continuous
    data, or a clean BVPConvergenceError (battery.solve_one asserts its best iterate,
    history and hint)."""
    res = battery.run(5, 1, start=1, time_limit=20.0, cpu=True, group="SE3", strict=False)
    assert all(r.clean for r in res), battery.report(res)


@pytest.mark.slow
@pytest.mark.battery_se3
@needs_se3
@pytest.mark.parametrize("seed", SEEDS)
def test_se3_battery_full(seed):
    """200 problems per type on a seed: at least 99.5 % solved, every failure a clean
    BVPConvergenceError (``battery.solve_one``) inside the 20 s time limit, counted in
    CPU seconds as the battery was measured (so that the other process's load does not
    spend it)."""
    res = battery.run(seed, COUNT, jobs=2, group="SE3", strict=False, cpu=True)
    print(battery.report(res))
    assert all(r.clean for r in res), battery.report(res)
    assert sum(r.ok for r in res) >= math.ceil(FLOOR * len(res)), battery.report(res)
    assert max(r.cpu_seconds for r in res) <= 20.0 + 1.0, battery.report(res)


def test_group_problems_test_convergence_relative_to_the_jets():
    """Every problem on SE(3), SE(2) and a user's group takes the minimum command's
    tests (relative to the jets at the nodes, step test 1e-8); SO(3)'s keep the
    absolute test and ``STEP_TOL``."""
    from sasaki.bvp import problems
    from sasaki.defaults import STEP_TOL, STEP_TOL_MIN_COMMAND
    from sasaki.group import SE2

    for key in ("SE3", "SE2"):
        for name in problems.GROUP_PROBLEMS:
            spec = problems.get_problem(name, key)
            assert spec.relative_residual and spec.step_tol == STEP_TOL_MIN_COMMAND
    user = problems.user_problem("cubic", SE2(), "plane")
    assert user.relative_residual and user.step_tol == STEP_TOL_MIN_COMMAND
    for name in ("cubic", "cubic_tension", "quintic_tension", "natural_quintic_tension"):
        spec = problems.get_problem(name)
        assert not spec.relative_residual and spec.step_tol == STEP_TOL


@pytest.mark.slow
@needs_se3
@pytest.mark.parametrize("name", ["quintic_tension", "natural_quintic_tension"])
def test_se3_fast_translation_solves_to_the_tolerance(name):
    """Seed 2026 #67: 9 m in 0.59 s with an anisotropic mass, its quintics' jets of order
    1e3 and more.  With the absolute residual test Newton from the direct optimum
    stalled at |F| 2e-9 on 8 segments until the 20 s were spent; relative to the
    jets it solves, and the curve meets the continuous data (``battery.solve_one``
    checks it)."""
    r = battery.solve_one(2026, 67, name, time_limit=20.0, cpu=True, group="SE3")
    assert r.ok, r.message
