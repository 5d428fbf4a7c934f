"""Memory and time limits of every kind of work, and the CLI's exit codes for them.

Deadlines are tested with deadlines already in the past or with budgets of
integrator steps (:class:`sasaki.bvp.budget.RunLimit`), never against the
machine's speed.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from sasaki.backends import build
from sasaki.dynamics import load_system
from sasaki.scenario import PAPER

needs_cc = pytest.mark.skipif(
    not build.have_compiler() or os.environ.get("SASAKI_BACKEND", "auto") == "numpy",
    reason="no C compiler (or SASAKI_BACKEND=numpy)")


def _segments(n_seg=3, steps=100):
    bound = load_system("cubic", "c").bind(J=PAPER.J)
    y0 = np.zeros(bound.n)
    y0[:9] = np.eye(3).ravel()
    y0[9:12] = [0.3, -0.2, 0.1]
    return bound, np.tile(y0, (n_seg, 1)), np.full(n_seg, 0.01), np.full(n_seg, steps)


@needs_cc
def test_segments_under_a_limit_that_never_triggers_are_bit_for_bit_unchanged():
    from sasaki.bvp.budget import RunLimit

    bound, y0s, h, steps = _segments()
    cols = [0, 4]
    ref, S_ref = bound.integrate_segments(y0s, h, steps, cols)
    lim = RunLimit(seconds=1e6, max_steps=10**9)
    got, S = bound.integrate_segments(y0s, h, steps, cols, limit=lim)
    assert np.array_equal(ref, got) and np.array_equal(S_ref, S)
    assert lim.steps == int(steps.sum())


@needs_cc
def test_a_step_budget_stops_the_c_run_after_that_many_steps():
    from sasaki.bvp.budget import BudgetSpent, RunLimit
    from sasaki.errors import TimeLimitError

    bound, y0s, h, steps = _segments()
    lim = RunLimit(max_steps=150)
    with pytest.raises(TimeLimitError, match="budget of 150 integrator steps"):
        bound.integrate_segments(y0s, h, steps, limit=lim)
    assert lim.steps == 150
    # one budget spans several calls: the next call stops at its first step
    with pytest.raises(BudgetSpent):
        bound.integrate_segments(y0s[:1], h[:1], steps[:1], limit=lim)
    assert lim.steps == 150


@needs_cc
def test_a_deadline_in_the_past_stops_the_c_run_at_its_first_check():
    from sasaki.bvp.budget import RunLimit
    from sasaki.errors import TimeLimitError

    bound, y0s, h, steps = _segments()
    lim = RunLimit(deadline=0.0)
    with pytest.raises(TimeLimitError, match="time limit"):
        bound.integrate_segments(y0s, h, steps, limit=lim)
    assert lim.steps == 0


# ---------------------------------------------------------------- memory
def test_integrate_with_a_billion_steps_is_refused_by_name():
    import sasaki
    from sasaki.errors import MemoryLimitError

    s = load_system("cubic")
    y0 = np.zeros(s.n)
    y0[:9] = np.eye(3).ravel()
    with pytest.raises(MemoryLimitError) as e:
        sasaki.integrate(s, y0, 1.0, n_steps=10**9, J=PAPER.J)
    msg = str(e.value)
    assert "\n" not in msg and "n_steps=1,000,000,000" in msg
    assert "GiB" in msg and "memory limit of 2 GiB" in msg and "SASAKI_MEMORY_LIMIT" in msg
    assert e.value.need > e.value.limit == 2 * 1024**3


def test_the_memory_limit_is_read_from_the_environment(monkeypatch):
    from sasaki.bvp.budget import memory_limit
    from sasaki.errors import MemoryLimitError

    s = load_system("cubic")
    y0 = np.zeros(s.n)
    y0[:9] = np.eye(3).ravel()
    monkeypatch.setenv("SASAKI_MEMORY_LIMIT", "1e5")
    assert memory_limit() == 1e5
    # 1000 steps: 1001 states of 18 and their times, 152 kB
    with pytest.raises(MemoryLimitError, match="memory limit"):
        __import__("sasaki").integrate(s, y0, 1.0, n_steps=1000, J=PAPER.J)
    monkeypatch.setenv("SASAKI_MEMORY_LIMIT", "lots")
    with pytest.raises(ValueError, match="SASAKI_MEMORY_LIMIT must be a number of bytes"):
        memory_limit()


def test_a_spline_needing_terabytes_is_refused_before_the_allocation():
    import sasaki
    from sasaki.errors import MemoryLimitError

    with pytest.raises(MemoryLimitError, match="GiB"):
        sasaki.solve_spline("cubic", [0.0, 1.0, 2.0], [np.eye(3), [0.5, 0, 0], [0.5, 0.5, 0]],
                            J=np.diag([1e-12, 1.0, 1.0]), time_limit=30)


def test_the_free_motion_path_over_the_memory_limit_fails_its_ladder_step():
    from sasaki.bvp import solve as S
    from sasaki.bvp.budget import TimeBudget, TooLarge
    from sasaki.bvp.level import Context
    from sasaki.bvp.paths import FreeMotionPath
    from sasaki.bvp.problems import get_problem
    from sasaki.bvp.rung import Rung

    spec = get_problem("cubic")
    J = np.diag([1e-9, 1.0, 1.0])
    data = S._data(spec, 1.0, np.eye(3), [0.5, 0.2, 0.1], [1e-2, 2e-3, 3e-3],
                   [2e-3, 1e-3, 1e-3], None, None)
    params = S._params(spec, J, None, None, None, data[0])
    system = load_system("cubic")
    opts = S._options("rk8", 1e-10, 1e-12, 40, 1e-3, None, None, None)
    ctx = Context(spec, params, system, system.bind(**params), data, opts, TimeBudget(np.inf))
    rung = Rung.at(ctx, 1)
    # 10^9 steps: 134 GiB of states in one segment's integration
    with pytest.raises(TooLarge, match="free motion at 1,000,000,000 steps"):
        FreeMotionPath().begin(ctx, Rung(1, rung.guess, 10**9))


# ---------------------------------------------------------------- tracking
def _paper_with(**kw):
    return PAPER.with_(**kw)


def test_a_tracking_run_over_the_memory_limit_is_refused_before_any_work():
    from sasaki.errors import MemoryLimitError
    from sasaki.tracking import simulate

    sc = _paper_with(steps_per_sample=10**6)
    with pytest.raises(MemoryLimitError) as e:
        simulate(sc, "cubic", np.zeros(18))  # refused before the state is even read
    msg = str(e.value)
    assert "steps_per_sample 1,000,000" in msg and "fewer output.steps_per_sample" in msg
    assert "\n" not in msg


@pytest.fixture(scope="module")
def cubic_y0():
    from sasaki.experiment import plan

    return plan(PAPER, "cubic").y0


@needs_cc
@pytest.mark.parametrize("M_max", [PAPER.M_max, None])
def test_a_tracking_run_stops_at_a_step_budget_inside_the_c_run(cubic_y0, M_max):
    from sasaki.bvp.budget import RunLimit
    from sasaki.errors import TimeLimitError
    from sasaki.tracking import _integrate_located, initial_state, tracking_params

    sc = _paper_with(M_max=M_max) if M_max is None else PAPER
    system = load_system("tracking_cubic", "c")
    bound = system.bind(**tracking_params(sc, "cubic"))
    y0 = initial_state(sc, "cubic", cubic_y0)
    h, M_raw = sc.T / sc.n_steps, system.output_slices["M_raw"]
    ref, ev = _integrate_located(bound, y0, h, sc.n_steps, sc.M_max, M_raw)
    lim = RunLimit(seconds=1e6)
    got, ev2 = _integrate_located(bound, y0, h, sc.n_steps, sc.M_max, M_raw, lim)
    assert np.array_equal(ref, got) and ev == ev2  # bit for bit under a limit not reached
    lim = RunLimit(max_steps=100)
    with pytest.raises(TimeLimitError, match="budget of 100 integrator steps"):
        _integrate_located(bound, y0, h, sc.n_steps, sc.M_max, M_raw, lim)
    assert lim.steps == (100 if M_max else 0)  # the Python loop asks before each window


@needs_cc
def test_simulate_time_limit_stops_the_c_run(cubic_y0, monkeypatch):
    from sasaki.bvp import budget
    from sasaki.errors import TimeLimitError
    from sasaki.tracking import simulate

    # the clock the limit is set by reads 0: its deadline (1 s after 0) is long past
    monkeypatch.setattr(budget, "_monotonic", lambda: 0.0)
    with pytest.raises(TimeLimitError, match="tracking run stopped after 0 steps: its time "
                                             "limit of 1 s is spent"):
        simulate(PAPER, "cubic", cubic_y0, "c", time_limit=1.0)


def test_a_disturbance_faster_than_the_step_is_named(cubic_y0):
    from sasaki.errors import ScenarioError
    from sasaki.tracking import simulate

    sc = _paper_with(disturbance_amplitude=np.array([0.1, 0.0, 0.0]),
                     disturbance_frequency=1e6)
    with pytest.raises(ScenarioError) as e:
        simulate(sc, "cubic", cubic_y0)
    msg = str(e.value)
    assert "disturbance.frequency = 1e+06 Hz is faster than the step h = 0.001 s" in msg
    assert "output.steps_per_sample to >= 8,000" in msg and "gains" not in msg


# ---------------------------------------------------------------- sweeps
def test_a_sweep_points_time_limit_covers_its_tracking_runs(monkeypatch):

    pytest.importorskip("pandas")
    from sasaki import sweep
    from sasaki.bvp import budget
    from sasaki.sweep import point

    text = """
[sweep]
base = "paper"
nominals = ["cubic"]
time_limit = 30.0
[grid]
"output.steps_per_sample" = { values = [2, 2000] }
"""
    s = sweep.loads_spec(text)
    point._MEMO.clear()
    assert sweep.run_point(s, 0)["status"] == "ok"  # solves the cubic's problem
    # the second point reuses that solve (same boundary data); its tracking run is
    # 2000 x 1000 steps.  The run limit's clock reads 0: the deadline it gets, what is
    # left of the point's 30 s after 0, is long past, so the run stops at its first check
    monkeypatch.setattr(budget, "_monotonic", lambda: 0.0, raising=False)
    row = sweep.run_point(s, 1)
    assert row["cubic.bvp_reused"] == 1 and row["cubic.bvp_status"] == "ok"
    assert row["status"] == "failed"
    assert row["cubic.error"].startswith("BudgetSpent: tracking_cubic: the tracking run "
                                         "stopped after 0 steps: its time limit of")


# ---------------------------------------------------------------- the CLI
def _toml(tmp_path, old, new):
    from sasaki.scenario import to_toml

    text = to_toml(PAPER)
    assert old in text
    f = tmp_path / "s.toml"
    f.write_text(text.replace(old, new, 1))
    return f


@pytest.mark.parametrize("old, new, words", [
    ("T = 2.0", "T = 1e4", "MemoryLimitError: T=10000 with segments=5000"),
    ("eps2 = 0.5", "eps2 = 1e6", "ValueError: eps2 T = 2e+06 rad is above the limit"),
    ("steps_per_sample = 2", "steps_per_sample = 1000000", "MemoryLimitError: the tracking_"),
])
def test_simulate_input_errors_are_one_line_exit_2(tmp_path, capsys, old, new, words):
    from _cli_helpers import one_line

    from sasaki.cli import USAGE_ERROR, main

    f = _toml(tmp_path, old, new)
    assert main(["simulate", "--scenario", str(f), "--out", str(tmp_path / "o"),
                 "--quiet", "--no-plots"]) == USAGE_ERROR
    assert one_line(capsys.readouterr().err).startswith(f"sasaki simulate: {words}")


def test_one_exit_code_map_for_every_command(tmp_path, capsys):
    from sasaki import cli
    from sasaki.errors import BVPConvergenceError, MemoryLimitError, ScenarioError, TimeLimitError
    from sasaki.experiment import OutputPathError

    assert (cli.OK, cli.FAILED, cli.USAGE_ERROR, cli.INTERRUPTED, cli.TERMINATED) == (
        0, 1, 2, 130, 143)
    for err, code in [(ScenarioError("x"), 2), (MemoryLimitError("x"), 2),
                      (OutputPathError("x"), 2), (ValueError("x"), 2), (ImportError("x"), 2),
                      (BVPConvergenceError("x"), 1), (TimeLimitError("x"), 1),
                      (FloatingPointError("x"), 1), (KeyboardInterrupt(), 130)]:
        assert cli.exit_code(err) == code, err
    # an unwritable --out: the same code for simulate and plan
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["simulate", "--scenario", "paper", "--out", str(blocker / "o"),
                     "--quiet"]) == 2
    assert cli.main(["plan", "--out", str(blocker / "o.npz"), "--quiet"]) == 2
    # a bad scenario is bad input, as a bad value is
    bad = _toml(tmp_path, "T = 2.0", "T = -2.0")
    assert cli.main(["simulate", "--scenario", str(bad), "--out", str(tmp_path / "o"),
                     "--quiet"]) == 2


def test_the_direct_rungs_ipopt_limit_is_on_the_budgets_clock():
    """IPOPT's time option follows the budget's clock: wall seconds, or CPU seconds when
    the budget counts them (the battery's ``--cpu``), so that a loaded machine cannot
    stop IPOPT before the rest of the solve's budget is spent."""
    import battery

    from sasaki.bvp import budget

    assert budget.ipopt_limit(5.0) == {"max_wall_time": 5.0}
    assert budget.ipopt_limit(0.0) == {"max_wall_time": 1e-3}
    with battery.cpu_clock(True):
        assert budget.ipopt_limit(5.0) == {"max_cpu_time": 5.0}
    assert budget.ipopt_limit(math.inf) == {"max_wall_time": 1e6}
