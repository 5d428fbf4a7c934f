"""One cost convention, 1/2 int |M|_J^2, and J-norms labelled with their units.

The feed-forward cost of a nominal and the minimum-command functional are
both ``1/2 int_0^T M^T J M dt``: checked here against a quadrature of the
command written out from :func:`sasaki.command.command`, not against the
solver's own quadrature.  A J-norm ``(v^T J v)^(1/2)`` is not in the unit of
``v``: the figures' labels carry the factor ``(kg m^2)^(1/2)``.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from sasaki import solve_bvp
from sasaki.command import command
from sasaki.plot import JNORM_UNITS, metric_label
from sasaki.scenario import PAPER


def _half_integral_of_M(sol, C: float, K: float) -> float:
    """1/2 int |M|_J^2 dt by the trapezoid rule on 20001 samples of the curve."""
    J = np.asarray(PAPER.J, float)
    t = np.linspace(0.0, PAPER.T, 20001)
    Y = sol(t)
    M = command(J, C, K, *(Y[:, 9 + 3 * k: 12 + 3 * k] for k in range(3)))
    return 0.5 * trapezoid(np.einsum("mi,ij,mj->m", M, J, M), t)


def test_the_feedforward_cost_is_half_the_integral():
    sol = solve_bvp("cubic", **PAPER.bvp_data("cubic"))
    half = _half_integral_of_M(sol, PAPER.C, PAPER.K)
    assert sol.feedforward_cost(PAPER.C, PAPER.K) == pytest.approx(half, rel=1e-6)
    assert not sol.feedforward_cost(PAPER.C, PAPER.K) == pytest.approx(2 * half, rel=1e-2)


def test_the_minimum_command_cost_is_half_the_integral():
    sol = solve_bvp("min_command", **PAPER.bvp_data("min_command"))
    half = _half_integral_of_M(sol, PAPER.C, PAPER.K)
    assert sol.cost == pytest.approx(half, rel=1e-6)
    assert sol.feedforward_cost(PAPER.C, PAPER.K) == pytest.approx(sol.cost, rel=1e-9)


def test_a_jnorm_label_carries_the_square_root_of_the_inertia_unit():
    sqrt_j = r"(kg m$^2$)$^{1/2}$"
    assert all(unit.endswith(sqrt_j) for unit in JNORM_UNITS.values())
    assert metric_label("max_etau_J") == f"max_etau_J (N m {sqrt_j})"
    assert metric_label("final_eR_J") == f"final_eR_J ({sqrt_j})"
    assert metric_label("M_L2_J") == f"M_L2_J (N m s$^{{1/2}}$ {sqrt_j})"
    assert metric_label("u_L2_J").startswith("u_L2_J (rad/s$^{5/2}$ ")
    assert metric_label("seconds") == "seconds"  # not a J-norm: no unit invented
