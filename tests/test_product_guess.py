"""The product first guess's evaluation (:mod:`sasaki.bvp.product`) reads the numbers it
always read, with less work: the rotation's states at its own step times off the
trajectory, the position's start solved once per curve and the exponentials at the
ends not recomputed.  Each is compared bit for bit with the plain evaluation."""
from __future__ import annotations

import numpy as np
import pytest

import sasaki
from sasaki.bvp import product
from sasaki.bvp.flat import expm_small


@pytest.fixture(scope="module")
def so3_cubic():
    return sasaki.solve_bvp("cubic", 3.0, np.eye(3), [0.4, -0.3, 1.1], [0.2, 0.0, -0.1],
                            [0.0, 0.3, 0.1], J=np.diag([1.0, 2.0, 3.0]), segments=2)


def test_states_at_step_times_are_the_trajectorys_own(so3_cubic):
    """At the trajectory's step times (the segment node repeated, and both ends) the
    states are its stored rows, exactly ``traj(t)``; off them, or out of range, the
    trajectory's own call."""
    traj = so3_cubic.trajectory
    assert len(traj.t) > 4 and np.any(np.diff(traj.t) == 0.0)  # a repeated node
    t = np.concatenate([traj.t[:3], [traj.t[-1]], traj.t[np.diff(traj.t, append=0) == 0]])
    got = product._states_at(traj, t)
    assert np.array_equal(got, traj(t))
    mid = 0.5 * (traj.t[1] + traj.t[2])
    off = np.array([0.0, mid, traj.t[-1]])
    assert np.array_equal(product._states_at(traj, off), traj(off))
    with pytest.raises(ValueError, match="outside the trajectory's range"):
        product._states_at(traj, np.array([traj.t[-1] + 1.0]))


@pytest.mark.parametrize("name, params", [("cubic", {}), ("cubic_tension", {"eps": 1.7}),
                                          ("quintic_tension", {"eps1": 0.8, "eps2": 1.3})])
def test_euclidean_jets_are_the_per_time_exponentials(name, params):
    """``euclidean_jets`` at ``0``, ``T`` and between equals ``expm_small(A t) z(0)`` of
    every time, bit for bit (the end values not recomputed), and the stacked variant
    agrees to rounding."""
    rng = np.random.default_rng(5)
    T = 2.5
    N = {"cubic": 2, "cubic_tension": 2, "quintic_tension": 3}[name]
    k0 = {j: rng.normal(size=3) for j in range(N)}
    kT = {j: rng.normal(size=3) for j in range(N)}
    t = np.array([0.0, T / 3.0, 0.5 * T, T])
    A, E, z0 = product._euclidean_start(name, params, T, k0, kT)
    want = np.array([expm_small(A * s) @ z0 for s in t])
    got = product.euclidean_jets(name, params, T, k0, kT, t)
    assert np.array_equal(got, want)
    assert np.array_equal(E, expm_small(A * T))
    # the start meets the data at both ends
    for j in range(N):
        assert np.abs(got[0, j] - k0[j]).max() <= 1e-12
        assert np.abs(got[-1, j] - kT[j]).max() <= 1e-9
    stacked = product.euclidean_jets(name, params, T, k0, kT, t, stacked=True)
    assert np.abs(stacked - want).max() <= 1e-12 * max(1.0, np.abs(want).max())


def test_offset_of_a_block_diagonal_metric_is_zero_and_of_a_coupled_one_unchanged():
    """No coupling block: ``c = 0`` without a solve; a coupling block whose skew part is
    zero still gives 0, a general one its skew part."""
    I = np.diag([1.0, 2.0, 3.0, 10.0, 10.0, 10.0])  # noqa: E741
    assert np.array_equal(product.offset(I), np.zeros(3))
    sym = I.copy()
    sym[3:, :3] = sym[:3, 3:] = np.diag([0.1, 0.2, 0.3])  # symmetric I_tt^-1 I_tr
    assert np.abs(product.offset(sym)).max() == 0.0
    c = np.array([0.3, -0.2, 0.5])
    S = np.eye(6)
    S[3:, :3] = sasaki.so3.hat(c)
    assert np.abs(product.offset(S.T @ I @ S) - c).max() <= 1e-14


@pytest.mark.parametrize("name, params, known", [
    ("cubic", {}, (0, 1)), ("quintic_tension", {"eps1": 0.8, "eps2": 1.3}, (0, 1, 2)),
    ("natural_quintic_tension", {"eps1": 0.4, "eps2": 0.9}, (0, 1, 3))])
def test_euclidean_start_solves_the_end_rows_bit_for_bit(name, params, known):
    """The start ``z(0)`` (the end rows' blocks kept per family and horizon) is the plain
    solve of the end rows of ``expm(A T)``, bit for bit, on a second call too."""
    rng = np.random.default_rng(11)
    T = 1.7
    k0 = {j: rng.normal(size=3) for j in known}
    kT = {j: rng.normal(size=3) for j in known}
    for _ in range(2):
        A, E, z0 = product._euclidean_start(name, params, T, k0, kT)
        assert np.array_equal(E, expm_small(A * T))
        unk = [j for j in range(len(A)) if j not in known]
        want = np.zeros_like(z0)
        want[list(known)] = np.array([k0[j] for j in known])
        rows, cols = list(known), list(known)
        rhs = np.array([kT[j] for j in known]) - E[rows][:, cols] @ want[cols]
        want[unk] = np.linalg.solve(E[rows][:, unk], rhs)
        assert np.array_equal(z0, want)


@pytest.mark.parametrize("name, kw", [
    ("cubic", {}), ("cubic_tension", {"eps": 0.9}),
    ("quintic_tension", {"eps1": 0.5, "eps2": 0.7, "W1_0": np.array([0.1, 0.0, -0.2]),
                         "W1_T": np.array([0.0, 0.3, 0.1])})])
def test_the_rotations_solve_is_solve_bvps_bit_for_bit(name, kw):
    """The product guess's rotation solve (its data blocks of a validated SE(3) solve's,
    not checked again) returns :func:`sasaki.solve_bvp`'s solution bit for bit, with an
    inertia symmetric only to rounding (a decoupled frame's block) symmetrised alike."""
    from sasaki.bvp.solve import _rotation_solve

    rng = np.random.default_rng(3)
    g0, g1 = sasaki.se3.exp(rng.normal(size=6)), sasaki.se3.exp(rng.normal(size=6))
    w0, w1 = 0.5 * rng.normal(size=6), 0.5 * rng.normal(size=6)
    J = np.array([[1.0, 0.1, 0.0], [0.1, 2.0, 0.2], [0.0, 0.2, 3.0]])
    J[0, 1] += 1e-15  # within the symmetry tolerance: symmetrised by both
    args = (name, 2.0, g0[:3, :3], g1[:3, :3], w0[:3], w1[:3])
    got = _rotation_solve(*args, J=J, time_limit=20.0, **kw)
    want = sasaki.solve_bvp(*args, J=J, time_limit=20.0, **kw)
    assert np.array_equal(got.trajectory.states, want.trajectory.states)
    assert np.array_equal(got.trajectory.t, want.trajectory.t)
    assert (got.iterations, got.residual_history) == (want.iterations, want.residual_history)
    assert [r.stage for r in got.stages] == [r.stage for r in want.stages]


def test_states_at_many_step_times_read_the_same_rows(so3_cubic):
    """More step times than the float lookup takes: the same stored rows, and the same
    as a few at a time."""
    traj = so3_cubic.trajectory
    t = np.concatenate([traj.t, traj.t[::-1]])
    assert t.size > product._FEW
    got = product._states_at(traj, t)
    assert np.array_equal(got, traj(t))
    parts = [product._states_at(traj, t[i : i + 4]) for i in range(0, t.size, 4)]
    assert np.array_equal(got, np.concatenate(parts))
