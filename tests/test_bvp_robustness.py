"""solve_bvp under hostile input: a time budget, progress logging, one-line errors,
extreme magnitudes refused or stopped within the budget, validated options."""
from __future__ import annotations

import logging
import math
import re
import tracemalloc

import _bvp_helpers as H
import numpy as np
import pytest

from sasaki import so3
from sasaki.bvp import Stage, solve_bvp
from sasaki.bvp.budget import DEFAULT_TIME_LIMIT
from sasaki.bvp.problems import STATE
from sasaki.errors import BVPConvergenceError

BACKENDS = ("c", "numpy")

EASY = dict(
    T=2.0, R0=np.eye(3), RT=so3.exp(np.array([0.3, -0.2, 0.5])),
    Omega0=np.array([0.1, 0.2, -0.1]), OmegaT=np.array([0.0, 0.1, 0.2]), J=H.PAPER_J,
)
# a near-flip (170 degrees), fast spin (|Omega| = 2.5), long horizon (T = 10), inertia
# eigenvalue ratio 30: Newton fails, and the ladder solves it only at its direct rung,
# 1.6 s into the solve with C on the fastest machine seen (2026-12-24; over 2 s before);
# numpy's estimate of one residual is 1.1 s (measured)
HARD = dict(
    T=10.0, R0=np.eye(3), RT=so3.exp(np.deg2rad(170.0) * np.array([1.0, 1.0, 0.0]) / math.sqrt(2)),
    Omega0=2.5 * np.array([0.8, -0.6, 0.0]), OmegaT=2.5 * np.array([-0.6, 0.0, 0.8]),
    J=np.diag([1.0, 4.0, 30.0]),
)


def _failure(exc, **kw):
    with pytest.raises(exc) as ei:
        solve_bvp(**kw)
    return ei.value


@pytest.fixture
def jump_clock(monkeypatch):
    """Install a :class:`_clock.JumpClock` as the budget's clock: ``jump_clock(n)`` makes
    the solve's time stand still until its ``n``-th reading, then pass 10 s at once."""
    from _clock import JumpClock

    import sasaki.bvp.budget as budget

    def install(jump_at: int) -> JumpClock:
        clock = JumpClock(jump_at, 10.0)
        monkeypatch.setattr(budget, "time", clock)
        return clock

    return install


def _one_line(e: Exception) -> None:
    s = str(e)
    assert "\n" not in s and len(s) < 300, (len(s), s)


@pytest.mark.parametrize("backend", BACKENDS)
def test_time_limit_stops_a_hard_problem_with_its_details(backend, jump_clock):
    # the budget's clock passes the limit at its 5th reading, after a first iterate (C:
    # a third of its fastest solve seen; numpy: time for a residual, 1.1 s estimated):
    # the solve stops at the next reading, whatever the machine's speed
    limit = {"c": 0.5, "numpy": 2.0}[backend]
    clock = jump_clock(5)
    e = _failure(BVPConvergenceError, problem="cubic", backend=backend, time_limit=limit,
                 **HARD)
    assert clock.reads_at_jump == 5 and clock.reads_after_jump <= 1, clock.reads
    assert f"time limit of {limit:g} s" in e.reason, e.reason
    assert e.stages and e.stages[0].stage is Stage.NEWTON and not any(r.ok for r in e.stages)
    assert e.best_iterate.shape == (18,) and np.isfinite(e.best_iterate).all()
    assert e.residual_history and math.isfinite(e.best_residual)
    # the best residual is the data's own (continuation instances' residuals are in
    # the history too, and can be smaller)
    assert e.best_residual in e.residual_history
    _one_line(e)
    assert e.stages[-1].stage.value in str(e) and f"{e.best_residual:.3e}" in str(e)


def test_the_message_of_a_plain_failure_is_one_line():
    e = _failure(BVPConvergenceError, problem="cubic", max_iter=1, continuation=False, **EASY)
    _one_line(e)
    (rec,) = e.stages
    assert rec.stage is Stage.NEWTON and not rec.ok
    assert str(e).startswith("cubic: no convergence to |F| <= 1e-10") and "(hint: " in str(e)
    assert e.reason == "" and e.hint in str(e)


def test_one_info_line_per_stage_and_no_warning(caplog):
    import battery

    # a battery problem the ladder solves at its seventh step (the direct rung; without
    # it, pseudo-arclength at the eleventh)
    d, kw = battery.problem(2024, 12, "cubic")
    with caplog.at_level(logging.INFO, logger="sasaki"):
        sol = solve_bvp("cubic", **d, **kw)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    recs = [r for r in caplog.records if r.name == "sasaki.bvp"]
    assert len(sol.stages) >= 2
    assert [r.levelno for r in recs] == [logging.INFO] * len(sol.stages)
    for r, st in zip(recs, sol.stages):
        msg = r.getMessage()
        assert msg.startswith(st.stage.value) and "|F|" in msg and msg.endswith(" s"), msg
        assert ("ok" if st.ok else "fail") in msg


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "problem, extra",
    [
        ("cubic", {"Omega0": np.array([1e4, 0.0, 0.0])}),
        ("cubic_tension", {"eps": 4e5}),  # eps T = 8e5 rad, under MAX_TURN
        ("cubic", {"T": 1e3}),
    ],
)
def test_extreme_magnitudes_end_within_the_budget(backend, problem, extra, jump_clock):
    # the budget's clock passes the 2 s limit at its 20th reading: the solve has ended
    # by then (a residual estimated past the limit is refused) or ends at the next one
    clock = jump_clock(20)
    e = _failure(BVPConvergenceError, problem=problem, backend=backend, time_limit=2.0,
                 **{**EASY, **extra})
    assert clock.reads_after_jump <= 1, clock.reads
    assert "time limit of 2 s" in e.reason, e.reason
    assert e.reason and e.stages
    _one_line(e)


@pytest.mark.parametrize("backend", BACKENDS)
def test_huge_horizon_is_refused_before_allocating(backend, jump_clock):
    clock = jump_clock(1)
    tracemalloc.start()
    try:
        e = _failure(ValueError, problem="cubic", backend=backend, **{**EASY, "T": 1e6})
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "T=1e+06" in str(e) and "segments=500000" in str(e) and "limit of 2 GiB" in str(e)
    # refused before the solve's time budget started, and before any large allocation
    assert clock.reads == 0 and peak < 50e6, (clock.reads, peak)


@pytest.mark.parametrize("backend", BACKENDS)
def test_huge_step_count_is_refused_before_allocating(backend):
    tracemalloc.start()
    try:
        e = _failure(ValueError, problem="cubic", backend=backend, steps=10**9, **EASY)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "steps=1000000000" in str(e) and "GiB" in str(e)
    assert peak < 50e6, peak


@pytest.mark.parametrize("bad", [0, -1.0, math.nan, math.inf, "soon", [2.0]])
def test_time_limit_is_validated(bad):
    with pytest.raises(ValueError, match="time_limit"):
        solve_bvp("cubic", time_limit=bad, **EASY)


def test_no_time_limit_and_the_default():
    sol = solve_bvp("cubic", time_limit=None, **EASY)
    assert sol.residual_history[-1] <= 1e-10
    assert 0.0 < DEFAULT_TIME_LIMIT <= 60.0


@pytest.mark.parametrize(
    "kw, name",
    [({"continuation": "yes"}, "continuation"), ({"backend": "gpu"}, "backend"),
     ({"segments": 0}, "segments"), ({"steps_per_unit": -1.0}, "steps_per_unit"),
     ({"coarse_tol": math.nan}, "coarse_tol"), ({"int_tol": 0.0}, "int_tol"),
     ({"method": "rk4"}, "method")],
)
def test_every_option_is_validated(kw, name):
    with pytest.raises(ValueError, match=name):
        solve_bvp("cubic", system=H.system("cubic"), **kw, **EASY)


def test_c_kernel_statuses_are_typed_errors():
    from sasaki.bvp.shooting import _c_failure

    with pytest.raises(ValueError, match="segments=3, steps=7"):
        _c_failure("shoot_solve_p", -1, 3, 7)
    with pytest.raises(MemoryError, match="segments=3"):
        _c_failure("shoot_solve_p", -2, 3, 7)
    assert _c_failure("shoot_solve_p", 5, 3, 7) is None


@pytest.mark.parametrize("change, fragment", [
    (dict(OmegaT=[0.0, 0.0, 7.5e145]), "|OmegaT| T"),          # OverflowError before
    (dict(Omega0=[1e300, 0.0, 0.0]), "|Omega0| T"),            # math domain error before
    (dict(T=1e-300), "T must be >= 1e-06"),                    # LinAlgError before
    (dict(T=2.2e153, Omega0=[0.0] * 3, OmegaT=[0.0] * 3), "GiB"),  # OverflowError before
    (dict(eps=1e12), "eps T"),
])
def test_absurd_data_is_refused_by_name(change, fragment):
    """Found by tests/test_fuzz.py: each raised from inside the arithmetic."""
    kw = dict(EASY, problem="cubic_tension" if "eps" in change else "cubic")
    kw.update(change)
    with pytest.raises(ValueError, match=re.escape(fragment)):
        solve_bvp(**kw)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_returned_solution_meets_tol(backend):
    """Found by tests/test_fuzz.py: Newton's last step, taken after |F| <= tol, left
    this noise-floor problem at |F| = 1.2e-10 > tol = 1e-10 and it was returned."""
    sol = solve_bvp("cubic", 0.2, np.eye(3), so3.exp(np.array([0.0, 0.0, 0.8930794730238443])),
                    [3.5, 0.0, 0.515625], [2.0, 0.5, 0.0], J=np.diag([0.01, 0.01, 0.90625]),
                    backend=backend, time_limit=None)
    assert sol.residual_history[-1] <= 1e-10


# ---------------------------------------------------------------------------
# min_command on the robustness battery (tests/battery.py, the paper's actuator)
# ---------------------------------------------------------------------------
def test_min_command_battery_subset():
    """Six battery problems (seed 12; inertia ratios 1.0 to 8.6) in ~2 s: each returns
    the cheaper of Newton's and the direct route's solutions, checked against the
    continuous data.  Seed 12 #2 (ratio 8.6) stalled at |F| ~1.4e-10 under an absolute
    residual test; relative to its jets it meets tol."""
    import battery

    for index in (0, 1, 2, 3, 4, 5):
        d, kw = battery.problem(12, index, "min_command")
        sol = solve_bvp("min_command", **d, **kw, time_limit=None)
        battery.check(sol, d)
        (rec,) = [r for r in sol.stages if r.chosen]
        assert rec.ok and rec.cost == min(r.cost for r in sol.stages if r.ok)
        assert any(r.stage is Stage.DIRECT for r in sol.stages)


def test_min_command_converges_at_its_rounding_floor():
    """Seed 2024 #155 (inertia ratio 7.9, T = 7.9): Newton from the direct rung's optimum
    reaches |F| ~5e-11 <= tol, but its shooting Jacobian's condition (~3e9) turns the
    residual's rounding noise into Newton steps of 3e-12 to 2e-11 relative, never below
    the jet problems' step test of 1e-12 (it failed after 40 such steps at every step
    count).  The minimum-command step test accepts it; the curve meets the continuous
    data and costs what the direct route's optimum from it costs."""
    pytest.importorskip("casadi")
    import battery

    from sasaki.ocp import solve_min_command

    d, kw = battery.problem(2024, 155, "min_command")
    sol = solve_bvp("min_command", **d, **kw, time_limit=None)
    battery.check(sol, d)
    ocp = solve_min_command(d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], d["J"],
                            kw["C"], kw["K"], guess=sol)
    assert abs(sol.cost - ocp.cost) <= 1e-6 * ocp.cost
    # the jet problems keep their step test: the default is step_tol = 1e-12 there
    d2, kw2 = battery.problem(2024, 155, "cubic_tension")
    a = solve_bvp("cubic_tension", **d2, **kw2)
    b = solve_bvp("cubic_tension", **d2, **kw2, step_tol=1e-12)
    assert np.array_equal(a.y0, b.y0) and a.residual_history == b.residual_history


def test_min_command_residual_is_relative_where_the_jets_are_large():
    """Seed 2024 #188 (inertia ratio 25, T = 7.5): at the solution |W4| reaches 1e3, and
    its continuity rows carry rounding above an absolute 1e-10 (the ladder ran out of
    time, 20 s of CPU, at |F| 2.6e-10 with that test).  Relative to the jets' size the
    residual meets tol, and the curve meets the continuous data."""
    import battery

    d, kw = battery.problem(2024, 188, "min_command")
    with battery.cpu_clock():
        sol = solve_bvp("min_command", **d, **kw)
    battery.check(sol, d)
    big = max(np.abs(sol(t)[STATE["W4"]]).max() for t in np.linspace(0, d["T"], 9))
    assert big > 100.0  # the premise: the jets are large


def test_min_command_shoots_on_segments_short_against_the_nutation():
    """Seed 7 #182 (inertia ratio 25, T = 4.1 s, the free body's nutation ~46 1/s): from
    the direct route's optimum Newton fails on 5 to 20 segments and converges on 40; the
    direct stage goes there at once, so the solve ends in its first two stages."""
    import battery

    d, kw = battery.problem(7, 182, "min_command")
    sol = solve_bvp("min_command", **d, **kw, time_limit=None)  # caps free of the clock
    battery.check(sol, d)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT]
    assert sol.info["segments"] >= 40


@pytest.mark.slow
def test_min_command_converges_from_the_refined_optimum():
    """Seed 7 #36 (inertia ratio 19, T = 9.8 s): from the optimum on the rung's
    collocation intervals Newton stalls at |F| ~5e-3 on every segment count (and,
    capped by the time limit, failed in CI); shooting needs 8-16x the rung's segments,
    so the optimum is refined on 4x the intervals first, and from it Newton converges
    (on 160 segments)."""
    import battery

    d, kw = battery.problem(7, 36, "min_command")
    # no time limit: the iteration caps then do not depend on how fast the machine is
    sol = solve_bvp("min_command", **d, **kw, time_limit=None)
    battery.check(sol, d)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT]


@pytest.mark.slow
def test_min_command_refines_the_optimum_first_when_its_intervals_are_coarse():
    """Seed 7 #58 (T = 11.7 s, inertia ratio 11): shooting needs 96 segments, 8x the
    optimum's 12 intervals.  From that optimum Newton crawled on 96 segments (33 s),
    and the solution found later cost 6.5e-4 more than the coarse optimum, whose
    collocation error put it below the continuous problem's minimum: it was refused.
    The optimum refined on 4x the intervals first gives the solution in one attempt,
    and its cost (within 1e-7 of the shooting solution's) replaces the coarse one as
    the ceiling."""
    import battery

    d, kw = battery.problem(7, 58, "min_command")
    sol = solve_bvp("min_command", **d, **kw, time_limit=None)
    battery.check(sol, d)
    assert [r.stage for r in sol.stages] == [Stage.NEWTON, Stage.DIRECT]
    assert sol.info["segments"] >= 96


def test_a_refined_estimate_supersedes_the_coarse_one_as_the_ceiling():
    from types import SimpleNamespace

    from sasaki.bvp import select
    from sasaki.bvp.level import SolveState

    ctx = SimpleNamespace(state=SolveState(), ceiling=(math.inf, ""))
    select.see(ctx, 1.0, "coarse")
    select.see(ctx, 1.3, "nominal")
    assert ctx.ceiling == (1.0, "coarse")
    select.see(ctx, 1.2, "refined", supersedes="coarse")
    assert ctx.ceiling == (1.2, "refined")  # the coarse estimate is gone
    select.see(ctx, 1.5, "refined again", supersedes="refined")
    assert ctx.ceiling == (1.3, "nominal")  # the lowest feasible curve left
    select.see(ctx, math.nan, "no cost")
    assert ctx.ceiling == (1.3, "nominal")


# The two development seeds of the battery for min_command, 200 problems each, the time
# limit in CPU seconds (battery.cpu_clock: the measurement does not depend on the
# machine's load), and the standard of the other problems: >= 99.5 %, 199 of 200.
# Measured on the two shared cores (2026-12-24, load 1.4 and 1.7): 200/200 (seed 2024,
# slowest 14 s of CPU, the 200 in 32 s on 2 processes) and 199/200 (seed 7, 46 s; #58
# ends at the time limit with |F| 7e-4).  What brought it there from 180 and 171: the
# residual relative to the jets' size (problems.ProblemSpec.relative_residual), the
# step test at the rounding floor (problems.STEP_TOL_MC), a final step that never
# leaves tol (shooting.Shooter._final_step), and from the direct route's optimum the
# segments short against the nutation and a refined optimum (ladder.Direct).  With the
# band LU of the shooting kernel and the optimum refined first where shooting needs far
# shorter segments: 200/200 on both (slowest 2.6 and 6.3 s of CPU, load 8.8 and 9.1).
MIN_COMMAND_FLOOR = {2024: 199, 7: 199}  # of 200


@pytest.mark.slow
@pytest.mark.battery
@pytest.mark.parametrize("seed", sorted(MIN_COMMAND_FLOOR))
def test_battery_min_command(seed):
    import battery

    res = battery.run(seed, 200, problems=("min_command",), jobs=2, cpu=True)
    print(battery.report(res))
    assert sum(r.ok for r in res) >= MIN_COMMAND_FLOOR[seed], battery.report(res)
    assert max(r.cpu_seconds for r in res) <= 20.0 + 1.0, battery.report(res)
