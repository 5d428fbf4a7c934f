"""The one step-control loop (sasaki/stepcontrol.py) on model problems whose error
law is known exactly: ``|F_(n/2) - F_n| = A ((n/2)^-p - n^-p)`` for ``e(n) = A n^-p``.

The expected step counts are worked out by hand from the law in the module
docstring, not read off the code.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sasaki.stepcontrol import ROUNDS, first_steps, grown, refine, richardson


class Law:
    """A problem with integration error ``A n^-p`` per part, converging at every ``n``
    (or refusing the step counts in ``refuse``); records what the loop asked for."""

    def __init__(self, A, p, refuse=()):
        self.A, self.p, self.refuse = np.asarray(A, float), p, set(refuse)
        self.asked = []

    def converge_at(self, n):
        self.asked.append(np.copy(n))
        return int(np.max(n)) not in self.refuse

    def difference_at(self, n):
        n = np.asarray(n, float)
        d = self.A * ((n / 2.0) ** -self.p - n ** -self.p)
        return float(d) if d.ndim == 0 else d


def test_richardson_is_two_to_the_order_minus_one():
    assert richardson(8) == 255.0 and richardson(4) == 15.0


def test_first_steps_follow_the_order_law_and_never_go_below_the_coarse_count():
    # e(8) = 1e-6 at order 4, target 1e-10: n = 8 (1e-6 / 5e-11)^(1/4) = 8 * 20000^(1/4)
    assert first_steps(8, 1e-6, order=4, int_tol=1e-10) == math.ceil(8 * 20000 ** 0.25)
    assert first_steps(8, 1e-14, order=4, int_tol=1e-10) == 8
    # per part: each by its own estimate
    n = first_steps(np.array([8, 8]), np.array([1e-6, 1e-14]), order=4, int_tol=1e-10)
    assert n.tolist() == [math.ceil(8 * 20000 ** 0.25), 8]


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_coarse_estimate_keeps_the_coarse_count(bad):
    assert first_steps(8, bad, order=8, int_tol=1e-10) == 8
    assert first_steps(np.array([8, 6]), np.array([bad, 1e-20]), order=8,
                       int_tol=1e-10).tolist() == [8, 6]


def test_growth_is_the_order_law_at_least_a_quarter_and_only_where_the_error_is_high():
    # err 16 x target at order 4: (16 / 0.5)^(1/4) = 32^(1/4) ~ 2.378
    assert grown(10, 16e-10, order=4, int_tol=1e-10) == math.ceil(10 * 32 ** 0.25)
    # just above the target: the law asks ~1.19, at least 1.25
    assert grown(10, 1.00001e-10, order=4, int_tol=1e-10) == math.ceil(12.5)
    assert grown(10, math.nan, order=4, int_tol=1e-10) == 13
    n = grown(np.array([10, 10, 10]), np.array([16e-10, 1e-11, math.nan]), order=4,
              int_tol=1e-10)
    assert n.tolist() == [math.ceil(10 * 32 ** 0.25), 10, 13]


def test_refine_reaches_the_first_verified_even_count_of_the_law():
    p, A, tol = 4, 1e-2, 1e-10
    law = Law(A, p)
    r = refine(law, 10, order=p, int_tol=tol)
    assert r.ok
    n = int(r.steps)
    err = A * ((n / 2) ** -p - n ** -p) / richardson(p)
    assert n % 2 == 0 and err <= tol and r.err == pytest.approx(err, rel=1e-12)
    # every count asked before the last failed the verification
    for m in law.asked[:-1]:
        m = float(m)
        assert A * ((m / 2) ** -p - m ** -p) / richardson(p) > tol
    assert all(int(m) % 2 == 0 for m in law.asked)


def test_refine_grows_only_the_parts_that_fail():
    p, tol = 8, 1e-10
    law = Law([1e3, 1e-30], p)
    r = refine(law, np.array([4, 4]), order=p, int_tol=tol)
    assert r.ok and r.steps[1] == 4 and r.steps[0] > 4
    assert all(m[1] == 4 for m in law.asked)


def test_refine_stops_where_a_convergence_fails_and_after_its_rounds():
    law = Law(1e-2, 4, refuse={12})
    r = refine(law, 11, order=4, int_tol=1e-10)
    assert not r.ok and r.steps == 12 and r.err is None
    # an error that no step count meets: ROUNDS rounds, then the grown count
    hopeless = Law(1e60, 2)
    hopeless.difference_at = lambda n: 1e30  # an error no step count reduces
    r = refine(hopeless, 2, order=2, int_tol=1e-10)
    assert not r.ok and len(hopeless.asked) == ROUNDS and r.steps > int(hopeless.asked[-1])
    # far beyond int64, still a positive count (for the memory check to refuse)
    assert isinstance(r.steps, int) and r.steps > 2**63


def test_a_fixed_step_count_converges_once_without_an_estimate():
    law = Law(1.0, 4)
    r = refine(law, 7, order=4, int_tol=1e-10, verify=False)
    assert r.ok and r.steps == 8 and r.err is None and len(law.asked) == 1
