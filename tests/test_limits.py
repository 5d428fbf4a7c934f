"""Memory and time limits of every kind of work, and the CLI's exit codes for them.

Deadlines are tested with deadlines already in the past or with budgets of
integrator steps (:class:`sasaki.bvp.budget.RunLimit`), never against the
machine's speed.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from sasaki.backends import build
from sasaki.bvp.budget import BudgetSpent, RunLimit
from sasaki.dynamics import load_system
from sasaki.errors import TimeLimitError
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
    bound, y0s, h, steps = _segments()
    cols = [0, 4]
    ref, S_ref = bound.integrate_segments(y0s, h, steps, cols)
    lim = RunLimit(seconds=1e6, max_steps=10**9)
    got, S = bound.integrate_segments(y0s, h, steps, cols, limit=lim)
    assert np.array_equal(ref, got) and np.array_equal(S_ref, S)
    assert lim.steps == int(steps.sum())


@needs_cc
def test_a_step_budget_stops_the_c_run_after_that_many_steps():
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
    bound, y0s, h, steps = _segments()
    lim = RunLimit(deadline=0.0)
    with pytest.raises(TimeLimitError, match="time limit"):
        bound.integrate_segments(y0s, h, steps, limit=lim)
    assert lim.steps == 0
