"""Rotations and physical quantities out of every solution, and the one solution writer.

Independent routes: the angular acceleration against central differences of
the angular velocity along a solved curve; the torque and the command against
their formulas with the connection written out by hand (tests/_bvp_helpers.py);
along a minimum-command solution the plant ``C taudot + tau = K M`` by
differences of the torque, the natural condition ``M = 0`` at free ends and its
cost ``1/2 int |M|_J^2`` by an independent quadrature.
"""
from __future__ import annotations

import json

import _bvp_helpers as H
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import sasaki
from sasaki import so3
from sasaki.errors import InputError
from sasaki.scenario import PAPER

J = np.diag([0.6, 1.4, 2.5])  # far from isotropic: nabla_W0 W0 is not small
RT = so3.exp(np.array([0.9, -0.5, 0.7]))
W0_0, W0_T = np.array([0.8, -0.4, 0.3]), np.array([-0.5, 0.6, 0.2])
ACT = {"C": PAPER.C, "K": PAPER.K}


@pytest.fixture(scope="module")
def curves():
    bvp = sasaki.solve_bvp("cubic", 3.0, np.eye(3), RT, W0_0, W0_T, J=J, time_limit=None)
    spline = sasaki.solve_spline("cubic_tension", [0.0, 1.0, 2.5],
                                 [np.eye(3), so3.exp(np.array([0.3, 0.4, -0.2])), RT],
                                 J=J, eps=0.7, Omega0=W0_0, time_limit=None)
    y0 = np.concatenate([np.eye(3).ravel(), W0_0, [0.2, -0.3, 0.1], [0.0, 0.1, 0.0]])
    traj = sasaki.integrate("cubic", y0, 2.0, n_steps=64, method="rk8", J=J)
    return {"bvp": bvp, "spline": spline, "trajectory": traj}


def _times(obj, m=7):
    t0, t1 = (obj.t0, obj.t1) if hasattr(obj, "t0") else (obj.t[0], obj.t[-1])
    return np.linspace(t0 + 0.05, t1 - 0.05, m)


@pytest.mark.parametrize("kind", ["bvp", "spline", "trajectory"])
def test_angular_acceleration_is_the_derivative_of_the_angular_velocity(kind, curves):
    sol = curves[kind]
    t, h = _times(sol), 1e-4
    if kind == "spline":  # away from the knot at t = 1, where W2 may jump
        t = t[np.abs(t - 1.0) > 2 * h]
    fd = (sol.angular_velocity(t + h) - sol.angular_velocity(t - h)) / (2 * h)
    acc = sol.angular_acceleration(t)
    assert acc.shape == (t.size, 3)
    assert np.abs(acc - fd).max() < 1e-6 * np.abs(acc).max()
    # the connection term matters: W1 alone is not the derivative
    assert np.abs(sol.field("W1", t) - fd).max() > 1e-3 * np.abs(acc).max()


@pytest.mark.parametrize("kind", ["bvp", "spline", "trajectory"])
def test_torque_and_command_are_their_formulas(kind, curves):
    sol = curves[kind]
    t = _times(sol)
    W0, W1, W2 = (sol.field(f"W{k}", t) for k in range(3))
    Jinv = np.linalg.inv(J)
    np.testing.assert_allclose(sol.torque(t), W1 @ J.T, rtol=1e-14, atol=1e-14)
    C, K = 0.4, 2.5
    by_hand = (C * (W2 - H.nabla(J, Jinv, W0, W1)) + W1) @ J.T / K
    M = sol.command(t, C=C, K=K)
    np.testing.assert_allclose(M, by_hand, rtol=1e-12, atol=1e-12 * np.abs(by_hand).max())
    assert np.array_equal(M, sasaki.command.command(J, C, K, W0, W1, W2))
    assert sol.torque(float(t[0])).shape == (3,)


@pytest.mark.parametrize("kind", ["bvp", "spline", "trajectory"])
def test_rotation_is_the_attitude(kind, curves):
    sol = curves[kind]
    t = _times(sol)
    rot = sol.rotation(t)
    assert isinstance(rot, Rotation) and len(rot) == t.size
    np.testing.assert_allclose(rot.as_matrix(), sol.R(t), rtol=0, atol=1e-14)
    one = sol.rotation(float(t[2]))
    assert one.single and np.allclose(one.as_matrix(), sol.R(float(t[2])), atol=1e-14)
    with pytest.raises(InputError, match="1-d array"):
        sol.rotation(t.reshape(1, -1))


def test_a_command_needs_an_actuator_where_the_curve_has_none(curves):
    with pytest.raises(InputError, match="needs the actuator's C"):
        curves["bvp"].command(1.0)


@pytest.fixture(scope="module")
def min_command():
    d = PAPER.bvp_data()
    return {p: sasaki.solve_bvp(p, **d, **ACT, system=H.system("min_command"))
            for p in ("min_command", "min_command_clamped")}


def test_min_command_solution_flies_its_plant(min_command):
    """``C taudot + tau = K M`` along the optimum, by differences of ``sol.torque``."""
    sol = min_command["min_command"]
    t, h = np.linspace(0.1, sol.T - 0.1, 9), 1e-4
    taud = (sol.torque(t + h) - sol.torque(t - h)) / (2 * h)
    M = sol.command(t)  # the actuator it was solved for
    assert np.array_equal(M, sol.command(t, C=ACT["C"], K=ACT["K"]))
    lhs = ACT["C"] * taud + sol.torque(t)
    assert np.abs(lhs - ACT["K"] * M).max() < 1e-6 * np.abs(ACT["K"] * M).max()


def test_min_command_end_conditions_in_physical_quantities(min_command):
    free, clamped = min_command["min_command"], min_command["min_command_clamped"]
    ends = np.array([0.0, free.T])
    Mmax = np.abs(free.command(np.linspace(0.0, free.T, 201))).max()
    assert np.abs(free.command(ends)).max() < 1e-9 * Mmax  # free torque: no command
    assert np.abs(clamped.torque(ends)).max() < 1e-10  # clamped at rest: tau = 0


def test_min_command_cost_is_half_the_integral_of_the_command(min_command):
    sol = min_command["min_command"]
    x, w = np.polynomial.legendre.leggauss(6)
    edges = np.linspace(0.0, sol.T, 301)
    half = 0.5 * np.diff(edges)
    t = ((edges[:-1] + edges[1:]) / 2)[:, None] + half[:, None] * x
    M = sol.command(t.ravel())
    dens = np.einsum("mi,ij,mj->m", M, PAPER.J, M).reshape(t.shape)
    integral = float(np.sum(half[:, None] * w * dens))
    assert abs(sol.cost - 0.5 * integral) < 1e-9 * sol.cost


# ---------------------------------------------------------------------------
# One writer: the same metadata for both kinds, and a round trip
# ---------------------------------------------------------------------------
def _meta(path):
    with np.load(path, allow_pickle=False) as z:
        return json.loads(str(z["meta"])), set(z.files)


def test_both_solutions_are_written_with_the_same_metadata(curves, tmp_path):
    a = curves["bvp"].save(tmp_path / "two_point")
    b = curves["spline"].save(tmp_path / "spline.npz")
    (ma, fa), (mb, fb) = _meta(a), _meta(b)
    assert set(ma) == set(mb)
    assert mb["method"] == "rk8" and mb["backend"] == curves["spline"].info["backend"]
    assert len(mb["stages"]) == len(curves["spline"].stages) > 0
    assert mb["kind"] == "sasaki.SplineSolution" and ma["kind"] == "sasaki.BVPSolution"
    assert {"t", "states", "residual_history", "J", "data_RT", "data_OmegaT"} <= fa & fb
    assert {"knots", "waypoints", "starts", "finals"} <= fb - fa


@pytest.mark.parametrize("kind", ["bvp", "spline"])
def test_a_saved_solution_reads_back(kind, curves, tmp_path):
    sol = curves[kind]
    back = type(sol).load(sol.save(tmp_path / kind))
    assert type(back) is type(sol)
    assert np.array_equal(back.trajectory.states, sol.trajectory.states)
    assert back.trajectory.method == sol.trajectory.method
    assert [r.to_json() for r in back.stages] == [r.to_json() for r in sol.stages]
    assert back.info["backend"] == sol.info["backend"]
    assert back.info["versions_saved"]["sasaki"] == sasaki.__version__
    t = _times(sol)
    for q in ("angular_velocity", "angular_acceleration", "torque"):
        assert np.array_equal(getattr(back, q)(t), getattr(sol, q)(t)), q
    assert back.cost == sol.cost
    assert np.array_equal(back.data["RT"], sol.data["RT"])


def test_a_file_with_the_earlier_data_names_reads_back(curves, tmp_path):
    path = curves["bvp"].save(tmp_path / "new.npz")
    with np.load(path, allow_pickle=False) as z:
        arrays = {{"data_RT": "data_R1", "data_OmegaT": "data_Omega1"}.get(k, k): z[k]
                  for k in z.files}
    np.savez(tmp_path / "old.npz", **arrays)
    back = sasaki.bvp.load_solution(tmp_path / "old.npz")
    assert np.array_equal(back.data["RT"], RT) and np.array_equal(back.data["OmegaT"], W0_T)
    assert "R1" not in back.data


def test_a_closed_loop_trajectory_does_not_mix_the_plant_and_the_nominal():
    from sasaki import layouts
    from sasaki.quantities import jets_of

    name = "tracking_cubic"
    with pytest.raises(InputError, match="closed loop.*field\\('Omega'\\)"):
        jets_of(np.zeros(layouts.state_size(name)), layouts.slices(name), 1, name)
    name = "sasaki_tso3"  # no jets at all
    with pytest.raises(InputError, match="has no field W0"):
        jets_of(np.zeros(layouts.state_size(name)), layouts.slices(name), 1, name)
