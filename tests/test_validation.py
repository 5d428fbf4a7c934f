"""The one validation module: a table of bad inputs -> the message they must give,
good inputs returned normalised, and the public entry points giving the same messages.

Every expected fragment is written out here from the contract (name the value,
say what was expected, show what was got), not copied from a run.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from sasaki import validation as V

PAPER_J = np.diag([0.082, 0.0845, 0.1377])
ROT = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # pi/2 about z
NAN, INF = float("nan"), float("inf")

#: (function, arguments after the value, bad value, expected message fragment)
BAD = [
    (V.finite_scalar, ("x",), "a", "x must be a real number, got 'a'"),
    (V.finite_scalar, ("x",), None, "x must be a real number, got None"),
    (V.finite_scalar, ("x",), NAN, "x must be a finite real number, got nan"),
    (V.finite_scalar, ("x",), -INF, "x must be a finite real number, got -inf"),
    (V.positive, ("T",), 0.0, "T must be a finite number > 0, got 0.0"),
    (V.positive, ("T",), -1, "T must be a finite number > 0, got -1"),
    (V.positive, ("T",), INF, "T must be a finite number > 0, got inf"),
    (V.positive, ("T",), NAN, "T must be a finite number > 0, got nan"),
    (V.positive, ("T",), [1.0, 2.0], "T must be a real number, got [1.0, 2.0]"),
    (V.nonnegative, ("eps",), -0.1, "eps must be a finite number >= 0, got -0.1"),
    (V.nonnegative, ("eps",), NAN, "eps must be a finite number >= 0, got nan"),
    (V.nonnegative, ("eps",), "x", "eps must be a real number, got 'x'"),
    (V.integer, ("n", 1), 0, "n must be an integer >= 1, got 0"),
    (V.integer, ("n", 1), 2.5, "n must be an integer >= 1, got 2.5"),
    (V.integer, ("n", 1), True, "n must be an integer >= 1, got True"),
    (V.integer, ("n", 1), "3", "n must be an integer >= 1, got '3'"),
    (V.integer, ("n", 1), INF, "n must be an integer >= 1, got inf"),
    (V.integer, ("n", 1), NAN, "n must be an integer >= 1, got nan"),
    (V.vector3, ("Omega0",), [1.0, 2.0],
     "Omega0 must be a real 3-vector (shape (3,)), got shape (2,)"),
    (V.vector3, ("Omega0",), np.zeros((3, 1)), "got shape (3, 1)"),
    (V.vector3, ("Omega0",), 1.0, "Omega0 must be a real 3-vector (shape (3,)), got shape ()"),
    (V.vector3, ("Omega0",), ["a", 1, 2], "Omega0 must be a real 3-vector, got ['a', 1, 2]"),
    (V.vector3, ("Omega0",), [1.0, NAN, 0.0],
     "Omega0 must be a finite 3-vector, got [1.0, nan, 0.0]"),
    (V.nonzero_vector3, ("axis",), [0, 0, 0],
     "axis must be a nonzero 3-vector, got [0.0, 0.0, 0.0]"),
    (V.inertia, ("J",), None, "J (the 3x3 symmetric positive-definite inertia) is required"),
    (V.inertia, ("J",), np.eye(2), "J must be a real 3x3 matrix (shape (3, 3)), got shape (2, 2)"),
    (V.inertia, ("J",), [[1, 0, 0], [0, 1]],
     "J must be a real 3x3 matrix, got [[1, 0, 0], [0, 1]]"),
    (V.inertia, ("J",), np.diag([1.0, INF, 1.0]),
     "J must have finite entries, got [[1.0, 0.0, 0.0], [0.0, inf"),
    (V.inertia, ("J",), [[1, 0.2, 0], [0, 1, 0], [0, 0, 1]],
     "J must be symmetric, got max |J - J^T| = 0.2 (tolerance 1e-12 max |J|)"),
    (V.inertia, ("J",), np.diag([1.0, -1.0, 1.0]),
     "J must be positive definite, got eigenvalues [-1.0, 1.0, 1.0]"),
    (V.inertia, ("J",), np.diag([1.0, 0.0, 2.0]),
     "J must be positive definite, got eigenvalues [0.0, 1.0, 2.0]"),
    # leading minors 1, 1 > 0 but det < 0: the third pivot decides
    (V.inertia, ("Jb",), [[1, 0, 2], [0, 1, 0], [2, 0, 1]],
     "Jb must be positive definite, got eigenvalues [-1.0"),
    (V.rotation, ("R0",), 1.01 * np.eye(3),
     "R0 is not a rotation matrix: ||R^T R - I||_F = 3.481e-02, det = 1.030301; "
     "both must be within tol = 1e-09 of 0 and 1"),
    (V.rotation, ("R0",), np.diag([1.0, 1.0, -1.0]), "det = -1 (a reflection, not a rotation)"),
    (V.rotation, ("R0",), np.eye(2), "R0 must have shape (..., 3, 3); got shape (2, 2)"),
    (V.rotation, ("R0",), np.diag([1.0, NAN, 1.0]), "R0 has 1 non-finite entry (NaN or inf)"),
    (V.plain_numbers, ("k_tau",), True, "k_tau must be a real number, got True"),
    (V.plain_numbers, ("M_max",), "2.0", "M_max must be a real number, got '2.0'"),
    (V.plain_numbers, ("J",), [[1, 0, 0], [0, False, 0]],
     "J[1][1] must be a real number, got False"),
    (V.plain_numbers, ("v", "a real 3-vector"), "abc", "v must be a real 3-vector, got 'abc'"),
]


@pytest.mark.parametrize("fn, args, value, fragment", BAD,
                         ids=[f"{b[0].__name__}-{i}" for i, b in enumerate(BAD)])
def test_bad_inputs_name_the_value_and_the_expectation(fn, args, value, fragment):
    with pytest.raises(ValueError, match=re.escape(fragment)):
        fn(value, *args)


#: (function, arguments after the value, good value, expected result)
GOOD = [
    (V.finite_scalar, ("x",), np.float32(0.5), 0.5),
    (V.finite_scalar, ("x",), -3, -3.0),
    (V.nonnegative, ("eps",), 0, 0.0),
    (V.integer, ("n", 1), 400.0, 400),
    (V.integer, ("n", 0), np.int64(0), 0),
    (V.vector3, ("v",), (1, 2, 3), np.array([1.0, 2.0, 3.0])),
    (V.inertia, ("J",), PAPER_J.tolist(), PAPER_J),
    # asymmetry within 1e-12 relative is rounding: symmetrised
    (V.inertia, ("J",), np.array([[2.0, 1e-13, 0], [0, 2.0, 0], [0, 0, 2.0]]),
     np.array([[2.0, 5e-14, 0], [5e-14, 2.0, 0], [0, 0, 2.0]])),
    (V.rotation, ("R",), ROT.tolist(), ROT),
    (V.plain_numbers, ("J",), [[1, 0.5], [2, 3]], [[1, 0.5], [2, 3]]),
]


@pytest.mark.parametrize("fn, args, value, expected", GOOD,
                         ids=[f"{g[0].__name__}-{i}" for i, g in enumerate(GOOD)])
def test_good_inputs_pass_normalised(fn, args, value, expected):
    out = fn(value, *args)
    if isinstance(expected, np.ndarray):
        assert isinstance(out, np.ndarray) and out.dtype == np.float64
        np.testing.assert_array_equal(out, expected)
    else:
        assert type(out) is type(expected) and out == expected


def test_arrays_are_new_copies():
    # callers keep and mutate what they get back (solve_bvp scales R1, Omega)
    v, J = np.array([1.0, 2.0, 3.0]), PAPER_J.copy()
    assert V.vector3(v, "v") is not v and V.inertia(J) is not J


def test_inertia_agrees_with_numpy_cholesky():
    # The float-arithmetic pivots decide positive definiteness as numpy's
    # Cholesky does, down to a smallest eigenvalue of 1e-10 of the largest
    # (below ~1e-15 the decision is rounding, in either implementation).
    rng = np.random.default_rng(5)
    for _ in range(300):
        Q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        ev = rng.choice([-1.0, -1e-10, 1e-10, 1e-3, 1.0], size=3) * rng.uniform(0.5, 2, 3)
        A = (Q * ev) @ Q.T
        A = 0.5 * (A + A.T)
        try:
            np.linalg.cholesky(A)
            ok = True
        except np.linalg.LinAlgError:
            ok = False
        if ok:
            V.inertia(A)
        else:
            with pytest.raises(ValueError, match="must be positive definite"):
                V.inertia(A)


def test_state_checks_shape_finiteness_and_rotations():
    y = np.concatenate([ROT.ravel(), [1.0, 2.0, 3.0]])
    rot = [("R", 0)]
    out = V.state(y.tolist(), 12, rot)
    np.testing.assert_array_equal(out, y)
    assert out.flags.c_contiguous
    msg = "y0 must be a real vector of shape (12,), got shape (11,)"
    with pytest.raises(ValueError, match=re.escape(msg)):
        V.state(y[:11], 12, rot)
    bad = y.copy()
    bad[10] = NAN
    msg = "y0 must be finite, got non-finite entries at indices [10]"
    with pytest.raises(ValueError, match=re.escape(msg)):
        V.state(bad, 12, rot)
    bad = y.copy()
    bad[0] += 1e-6
    with pytest.raises(ValueError, match=re.escape("y0[R] is not a rotation matrix")):
        V.state(bad, 12, rot)
    V.state(bad, 12, rot, tol=1e-5)


def test_inverse_inertia():
    J = V.inertia(PAPER_J)
    np.testing.assert_array_equal(V.inverse_inertia(np.linalg.inv(J), J), np.linalg.inv(J))
    msg = "Jinv must be the inverse of J (max |J Jinv - I| <= 1e-09), got"
    with pytest.raises(ValueError, match=re.escape(msg)):
        V.inverse_inertia(np.eye(3), J)


# --------------------------------------------------------------------------
# the public entry points give these messages
# --------------------------------------------------------------------------

def _message(f, *args, **kwargs):
    with pytest.raises(ValueError) as e:
        f(*args, **kwargs)
    return str(e.value)


def test_system_scenario_and_validation_say_the_same():
    from sasaki import scenario
    from sasaki.dynamics import check_params

    bad_J = np.diag([1.0, -1.0, 1.0])
    direct = _message(V.inertia, bad_J)
    assert _message(check_params, "cubic_tension", {"J": bad_J, "eps": 0.1}) == direct
    doc = scenario.PAPER.to_dict()
    doc["vehicle"]["J"] = bad_J.tolist()
    assert _message(scenario._from_tables, doc, "f.toml") == "f.toml: vehicle." + direct
    assert (_message(check_params, "cubic_tension", {"J": PAPER_J, "eps": -1.0})
            == _message(V.nonnegative, -1.0, "eps"))


def test_integrate_uses_the_same_messages():
    from sasaki.dynamics import load_system
    from sasaki.integration import integrate_fixed

    s = load_system("cubic")
    y0 = np.concatenate([np.eye(3).ravel(), np.zeros(s.n - 9)])
    assert (_message(integrate_fixed, s, y0, -1.0, 10, J=PAPER_J)
            == _message(V.positive, -1.0, "T"))
    assert (_message(integrate_fixed, s, y0, 1.0, 0, J=PAPER_J)
            == _message(V.integer, 0, "n_steps", 1))
    y0[0] = 2.0
    assert "y0[R] is not a rotation matrix" in _message(integrate_fixed, s, y0, 1.0, 10, J=PAPER_J)


@pytest.mark.parametrize("t0, h, n_steps, fragment", [
    (0.0, float("nan"), 10, "h must be a finite real number, got nan"),
    (0.0, float("inf"), 3, "h must be a finite real number, got inf"),
    (0.0, 0.0, 3, "h must be a finite nonzero step"),
    (float("nan"), 0.01, 3, "t0 must be a finite real number"),
    (0.0, 0.01, 2.7, "n_steps must be an integer >= 0, got 2.7"),
    (0.0, 0.01, -1, "n_steps must be an integer >= 0, got -1"),
])
def test_system_step_arguments_are_checked(t0, h, n_steps, fragment):
    """h = nan once returned NaN arrays and n_steps = 2.7 ran 2 steps, silently."""
    from sasaki.dynamics import load_system

    s = load_system("cubic")
    y0 = np.concatenate([np.eye(3).ravel(), np.full(s.n - 9, 0.1)])
    for call in (s.integrate_fixed, s.integrate_fixed_sens):
        with pytest.raises(ValueError, match=re.escape(fragment)):
            call(y0, t0, h, n_steps, J=PAPER_J)


def test_a_float_pose_is_returned_new_with_its_last_row_exact():
    """A float64 (4, 4) pose: a new array, its last row exactly ``[0, 0, 0, 1]`` (a
    ``-0.0`` made ``0.0``, a last row within ``tol`` made exact), the one given
    untouched; a non-finite translation, a last row or a rotation block beyond ``tol``
    refused by name."""
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = ROT, [1.0, -2.0, 0.5]
    g[3, 0] = -0.0
    out = V.pose_like(g, "SE3", "g0")
    assert out is not g and np.array_equal(out, g)
    assert [math.copysign(1.0, x) for x in out[3]] == [1.0] * 4
    assert math.copysign(1.0, g[3, 0]) == -1.0
    near = g.copy()
    near[3, 3] = 1.0 + 1e-12
    assert V.pose_like(near, "SE3", "g0")[3].tolist() == [0.0, 0.0, 0.0, 1.0]
    for i, j, v, words in ((0, 3, NAN, "finite"), (3, 2, 1e-3, "last row"),
                           (0, 0, 1.0 + 1e-3, "rotation block")):
        bad = g.copy()
        bad[i, j] = v
        with pytest.raises(ValueError, match=words) as e:
            V.pose_like(bad, "SE3", "g0")
        assert "g0" in str(e.value)
