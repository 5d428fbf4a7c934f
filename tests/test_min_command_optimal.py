"""The minimum command is minimal: solve_bvp compares what Newton finds with the direct route.

Independent references: the direct route (sasaki.ocp.solve_min_command, CasADi +
IPOPT on its own 200-interval transcription, tol 1e-12) and the feed-forward cost
of the cubic through the same end data (a feasible curve: its command flies it
exactly, so no minimum may cost more).
"""
from __future__ import annotations

import math

import _bvp_helpers as H
import numpy as np
import pytest

from sasaki.bvp import Stage, solve_bvp
from sasaki.errors import BVPConvergenceError
from sasaki.scenario import PAPER as PAPER_SCENARIO

pytest.importorskip("casadi")

ACT = {"C": PAPER_SCENARIO.C, "K": PAPER_SCENARIO.K}


def _data(T: float) -> dict:
    return dict(PAPER_SCENARIO.bvp_data(), T=T)


def _direct(d: dict) -> float:
    from sasaki.ocp import solve_min_command

    return solve_min_command(d["T"], d["R0"], d["RT"], d["Omega0"], d["OmegaT"], d["J"],
                             ACT["C"], ACT["K"], intervals=200).cost


def _cubic_ff(d: dict) -> tuple[object, float]:
    cubic = solve_bvp("cubic", **d, system=H.system("cubic"))
    return cubic, cubic.feedforward_cost(**ACT)


def _chosen(sol):
    (rec,) = [r for r in sol.stages if r.chosen]
    return rec


@pytest.mark.parametrize("T", [15.0, 20.0])
def test_long_horizons_return_the_direct_routes_optimum(T):
    """Newton finds a stationary curve 3.7x (T = 15) and 4.4x (T = 20) the minimum, above
    the cubic's feed-forward cost; the answer is the direct route's optimum."""
    d = _data(T)
    sol = solve_bvp("min_command", **d, **ACT, system=H.system("min_command"))
    ref = _direct(d)
    _, ff = _cubic_ff(d)
    assert abs(sol.cost - ref) <= 1e-6 * ref, (sol.cost, ref)
    assert sol.cost < ff
    assert sol.residual_history[-1] <= 1e-10
    rec = _chosen(sol)
    assert rec.stage is Stage.DIRECT and rec.ok and math.isclose(rec.cost, sol.cost,
                                                                  rel_tol=1e-12)


def test_a_non_minimal_stationary_curve_is_not_returned():
    """At T = 12 Newton from the cubic converges (|F| ~ 1e-14) to a stationary curve that
    costs 3.6x the optimum the direct route finds: that feasible optimum was seen, so the
    stationary curve is not the answer."""
    d = _data(12.0)
    cubic, ff = _cubic_ff(d)
    sol = solve_bvp("min_command", **d, **ACT, initial=cubic, system=H.system("min_command"))
    ref = _direct(d)
    assert abs(sol.cost - ref) <= 1e-6 * ref, (sol.cost, ref)
    newton = sol.stages[0]
    assert newton.stage is Stage.NEWTON and newton.ok and not newton.chosen
    assert newton.cost > 3.0 * ref  # the stationary curve Newton found
    assert _chosen(sol).stage is Stage.DIRECT
    # no curve the solve saw is cheaper than the answer: not Newton's, not the
    # cubic's feed-forward, not the direct route's own optimum
    assert sol.cost <= min(r.cost for r in sol.stages if r.ok) and sol.cost < ff


def test_the_cheaper_of_two_minima_wins_over_the_direct_route():
    """On the paper's data the flat guess on one segment converges to the long way round
    (0.2572), the direct route from the flat guess to the short way (0.6178): the
    cheaper one is returned, and its record is Newton's."""
    d = _data(PAPER_SCENARIO.T)
    sol = solve_bvp("min_command", **d, **ACT, segments=1, system=H.system("min_command"))
    by_stage = {r.stage: r for r in sol.stages}
    assert by_stage[Stage.DIRECT].ok and by_stage[Stage.NEWTON].ok
    assert by_stage[Stage.NEWTON].cost < 0.5 * by_stage[Stage.DIRECT].cost
    assert _chosen(sol).stage is Stage.NEWTON and sol.cost == by_stage[Stage.NEWTON].cost


def test_the_jet_problems_still_stop_at_their_first_solution():
    sol = solve_bvp("cubic", **_data(PAPER_SCENARIO.T), system=H.system("cubic"))
    (rec,) = sol.stages
    assert rec.stage is Stage.NEWTON and rec.chosen and math.isnan(rec.cost)


@pytest.mark.parametrize("shape", [(9,), (5, 12), (3, 10), (3, 9)])
def test_an_initial_curve_of_the_wrong_shape_is_named(shape):
    def curve(t):
        return np.zeros(shape if shape != (5, 12) else (len(t) + 2, 12))

    with pytest.raises(ValueError, match=r"initial\(t\) for 3 times must return states of "
                                         r"shape \(3, 9 \+ 3 k\)") as e:
        solve_bvp("min_command", **_data(2.0), **ACT, initial=curve)
    assert "\n" not in str(e.value) and "got shape" in str(e.value)
    assert not isinstance(e.value, BVPConvergenceError)
