"""Splines on valid but awkward data, and data the spline must refuse.

Independent checks: the waypoints and the knot conditions read off the returned
curve (attitudes at the knots, the jumps of the jets), the two-point solver on
each segment (an admissible curve through the same waypoints, whose cost bounds
the spline's minimum), and the time-scaling law derived in
``sasaki.spline.rescue`` checked on solves at two time scales.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from test_spline import _waypoints

from sasaki import so3
from sasaki.cli import main
from sasaki.scenario import PAPER
from sasaki.spline import optimal_times, solve_spline

REPO_ROOT = Path(__file__).resolve().parents[1]
J_PAPER = np.asarray(PAPER.bvp_data()["J"], float)
R3 = np.array([np.eye(3), so3.exp([0.6, 0.0, 0.0]),
               so3.exp([0.6, 0.0, 0.0]) @ so3.exp([0.0, 0.6, 0.0])])


def _meets_knots(sol, R, continuous: int, tol=1e-8):
    """The curve passes through every waypoint and its jets W0 .. W_(continuous-1) are
    continuous at the interior knots (the spline's knot conditions), each to ``tol``
    relative to its size (``max(1, |W_k|)``: at gaps of 1e-3 s, W3 is ~1e12)."""
    for t, Ri in zip(sol.knots, R):
        assert np.abs(so3.log(Ri.T @ sol.R(t))).max() <= tol
    size = np.abs(sol.starts[:, 9:].reshape(len(sol.starts), -1, 3)).max(axis=(0, 2))
    for k in range(continuous):
        assert np.abs(sol.jumps[:, k]).max(initial=0.0) <= tol * max(1.0, size[k]), k


# ---------------------------------------------------------------------------
# 1. W1 at an end whose velocity is free
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name, kw", [("W1_0", dict(W1_0=[1.0, 0.0, 0.0])),
                                      ("W1_T", dict(W1_T=[0.0, 1.0, 0.0], Omega0=[0, 0, 0]))])
def test_W1_at_a_free_end_is_refused(name, kw):
    with pytest.raises(ValueError) as e:
        solve_spline("quintic_tension", [0, 1, 2], R3, J=np.eye(3), **kw)
    msg = str(e.value)
    assert msg.startswith(f"{name} = ") and "velocity is free" in msg and "\n" not in msg


def test_W1_at_a_given_end_is_met():
    sol = solve_spline("quintic_tension", [0, 1, 2], R3, J=J_PAPER, W1_0=[1.0, 0.0, 0.0],
                       Omega0=[0.0, 0.0, 0.0])
    np.testing.assert_allclose(sol.field("W1", 0.0), [1.0, 0.0, 0.0], atol=1e-9)


# ---------------------------------------------------------------------------
# 3. crashes on valid input
# ---------------------------------------------------------------------------
GEODESIC = np.array([so3.exp([0.1 * k, 0.0, 0.0]) for k in range(4)])


def test_a_first_guess_that_meets_the_coarse_tolerance():
    """Waypoints on a geodesic (of J = I): the knot-rate guess is already within
    coarse_tol, and the fine level starts without Jacobian factors."""
    sol = solve_spline("cubic", [0, 1.0001, 2, 3], GEODESIC, J=np.eye(3))
    _meets_knots(sol, GEODESIC, 2)
    assert sol.residual <= 1e-10 and sol.cost < 1e-8
    best, info = optimal_times("cubic", GEODESIC, 3.0, J=np.eye(3))
    assert best.cost <= info["uniform_cost"] + 1e-12


@pytest.mark.parametrize("R", [GEODESIC[:2], np.array([np.eye(3)] * 3)],
                         ids=["two-waypoints", "identical"])
def test_optimal_times_at_zero_cost(R):
    best, info = optimal_times("cubic", R, 3.0, J=np.eye(3))
    assert info["uniform_cost"] == 0.0 and info["reduction"] == 0.0 and best.cost == 0.0


@pytest.mark.parametrize("problem, m", [("cubic", 3), ("quintic_tension", 5)])
def test_a_one_segment_spline_has_no_jumps(problem, m):
    sol = solve_spline(problem, [0.0, 2.0], R3[:2], J=J_PAPER)
    assert sol.jumps.shape == (0, m, 3)


@pytest.mark.parametrize("ends", ["given", "free"])
def test_simulate_a_two_waypoint_scenario(tmp_path, capsys, ends):
    """The shipped waypoint scenario cut to its first and last waypoints (with their
    velocities, or without: natural ends, where .jumps raised a traceback)."""
    text = (REPO_ROOT / "scenarios" / "waypoints.toml").read_text()
    a, b = text.index("[[maneuver.waypoints]]\nt = 2.0"), text.index(
        "[[maneuver.waypoints]]\nt = 8.0")
    text = text[:a] + text[b:].replace("samples = 4001", "samples = 401")
    if ends == "free":
        for line in ("Omega = [0.8, -0.6, 0.4]\n", "Omega = [-0.7, 1.1, -0.6]\n"):
            assert line in text
            text = text.replace(line, "")
    path = tmp_path / "two.toml"
    path.write_text(text)
    assert main(["simulate", "--scenario", str(path), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "summary.json").exists()
    assert "Traceback" not in capsys.readouterr().err


# ---------------------------------------------------------------------------
# 3. the rescue routes
# ---------------------------------------------------------------------------
def test_an_anisotropic_cubic_is_rescued_and_verified():
    """J eigenvalue ratio 100: Newton from the knot rates fails; the rescue's spline
    meets the knot conditions and the tolerance, and costs less than the curve made
    of two-point solves of every segment (admissible, so an upper bound)."""
    t, R = _waypoints(np.random.default_rng(0), 3, step=0.5)
    J = np.diag([1.0, 10.0, 100.0])
    sol = solve_spline("cubic", t, R, J=J, time_limit=60)
    first = sol.stages[0]
    assert first.stage.value == "spline:newton" and not first.ok
    won = sol.stages[-1]
    assert won.ok and won.stage.value == sol.info["route"] != "spline:newton"
    assert [r.ok for r in sol.stages].count(True) == 1
    assert sol.residual <= 1e-10
    _meets_knots(sol, R, 2)
    assert sol.info["segmentwise_cost"] is not None and sol.cost < sol.info["segmentwise_cost"]


def test_the_first_route_is_untouched_where_it_succeeds():
    t, R = _waypoints(np.random.default_rng(3), 4)
    sol = solve_spline("cubic", t, R, J=J_PAPER)
    assert [(r.stage.value, r.ok) for r in sol.stages] == [("spline:newton", True)]
    assert "route" not in sol.info


@pytest.mark.parametrize("problem, k, tension", [
    ("cubic", 2, {}), ("cubic_tension", 2, {"eps": 0.7}),
    ("quintic_tension", 3, {"eps1": 0.3, "eps2": 0.5})])
@pytest.mark.parametrize("s", [1e-3, 1e6])
def test_time_scaling(problem, k, tension, s):
    """The law of sasaki.spline.rescue: knot times t -> s t with rates / s, eps, eps2 / s,
    eps1 / s^2 give the same attitudes, W_k / s^(k+1) and cost / s^(2k-1).  Gaps of
    1e-3 s failed (|F| stalls at the rounding of rates ~1e3; now the time-scaled
    route)."""
    t = np.array([0.0, 1.0, 2.2, 3.0])
    R = np.concatenate([R3, [R3[-1] @ so3.exp([0, 0, 0.6])]])
    base = solve_spline(problem, t, R, J=J_PAPER, **tension)
    scaled = {"eps": tension.get("eps", 0) / s, "eps1": tension.get("eps1", 0) / s**2,
              "eps2": tension.get("eps2", 0) / s}
    sol = solve_spline(problem, t * s, R, J=J_PAPER, **{p: scaled[p] for p in tension})
    assert abs(sol.cost * s ** (2 * k - 1) - base.cost) <= 1e-8 * base.cost
    m = base.starts.shape[1] // 3 - 3
    power = np.repeat(s ** np.arange(1, m + 1), 3)
    np.testing.assert_allclose(sol.starts[:, 9:] * power, base.starts[:, 9:],
                               atol=1e-7 * np.abs(base.starts[:, 9:]).max())
    _meets_knots(sol, R, 2 * k - 2)
    if s < 1:
        assert sol.info["route"] == "spline:time-scaled"


def test_gaps_of_a_million_seconds():
    """Waypoints 0.6 rad apart, 1e6 s between them, free ends: the knot-rate guess met
    coarse_tol at once (and the fine level crashed); the spline is the unit-gap one
    scaled, cost / 1e18."""
    rng = np.random.default_rng(1)
    R = [np.eye(3)]
    for _ in range(3):
        a = rng.normal(size=3)
        R.append(R[-1] @ so3.exp(0.6 * a / np.linalg.norm(a)))
    R = np.array(R)
    unit = solve_spline("cubic", np.arange(4.0), R, J=np.eye(3))
    sol = solve_spline("cubic", np.arange(4.0) * 1e6, R, J=np.eye(3))
    assert abs(sol.cost * 1e18 - unit.cost) <= 1e-8 * unit.cost
    _meets_knots(sol, R, 2)


# ---------------------------------------------------------------------------
# 4. limits, before any work
# ---------------------------------------------------------------------------
def test_a_tension_beyond_the_bvp_limit_is_refused():
    with pytest.raises(ValueError, match=r"^eps2 T = 2e\+06 rad is above the limit 1e\+06"):
        solve_spline("quintic_tension", [0, 1, 2], R3, J=np.eye(3), eps2=1e6, time_limit=2)
    with pytest.raises(ValueError, match=r"^\|velocities\[1\]\| T = 2e\+06 rad"):
        solve_spline("cubic", [0, 1, 2], R3, J=np.eye(3), velocities={1: [1e6, 0, 0]})


def test_a_spline_beyond_the_memory_limit_is_refused():
    from sasaki.errors import MemoryLimitError

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(MemoryLimitError, match=r"spline's segment states .* GiB .*over "
                           r"the memory limit of 2 GiB") as e:
            solve_spline("cubic", [0, 1, 2], R3, J=np.diag([1e-12, 1.0, 1.0]))
    assert "\n" not in str(e.value)


def test_newton_checks_the_deadline_before_every_residual():
    """The solve's budget is passed into Newton: with an injected budget spent after
    three checks, exactly three residuals are evaluated, then BudgetSpent (no clock)."""
    from sasaki.bvp.budget import BudgetSpent
    from sasaki.dynamics import load_system
    from sasaki.spline import solve as S
    from sasaki.spline.conditions import SPLINE_PROBLEMS, knot_maps
    from sasaki.spline.newton import Segments, newton

    class Budget:
        def __init__(self, left):
            self.left = left

        def check(self, cost=0.0):
            if self.left == 0:
                raise BudgetSpent("spent")
            self.left -= 1

    t, R = _waypoints(np.random.default_rng(3), 4)
    vel = np.full((len(t), 3), np.nan)
    maps = knot_maps(SPLINE_PROBLEMS["cubic"], {"J": J_PAPER}, vel,
                     {"W1_0": np.zeros(3), "W1_T": np.zeros(3)})
    z, _ = S._guess(maps, t, R, vel, J_PAPER, 3)
    seg = Segments(load_system("cubic").bind(J=J_PAPER), t, R, maps, 3, np.full(4, 20))
    calls = []
    real = seg.residual
    seg.residual = lambda *a, **k: calls.append(1) or real(*a, **k)
    history = []
    with pytest.raises(BudgetSpent):
        newton(seg, z, 1e-14, 40, history, deadline=Budget(3))
    assert len(calls) == 3 and len(history) >= 1
    calls.clear()
    newton(seg, z, 1e-9, 40, [], deadline=Budget(10**6))  # unspent: it converges
    assert len(calls) > 3
