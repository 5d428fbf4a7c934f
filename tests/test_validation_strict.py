"""Values that only ``float()`` makes numbers are refused by name, everywhere.

A string (``"2.0"``), a boolean (``True``, ``np.True_``, a boolean array), a
complex number or array (numpy drops the imaginary part with only a
``ComplexWarning``) and an object array holding any of them mean nothing as a
horizon, an inertia, a rate or a rotation.  Each is one ``ValueError`` line that
names the argument; the numbers a TOML file gives (Python ``int``/``float``) and
numpy's real scalars and arrays still pass.
"""
from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import pytest

from sasaki import so3, solve_bvp
from sasaki import validation as V
from sasaki.spline import solve_spline

ROT = so3.exp([0.3, 0.0, 0.0])

NOT_NUMBERS = [
    ("2.0", "a string"), (b"2", "a string"), (True, "a boolean"), (np.True_, "a boolean"),
    (2 + 0j, "a complex number"), (np.complex128(2.0), "a complex number"),
]


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    # a ComplexWarning (numpy dropping an imaginary part) must never be the only sign
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


@pytest.mark.parametrize("fn, args", [(V.finite_scalar, ("T",)), (V.positive, ("T",)),
                                      (V.nonnegative, ("T",))])
@pytest.mark.parametrize("value, why", NOT_NUMBERS)
def test_scalars_refuse_what_float_would_parse(fn, args, value, why):
    with pytest.raises(ValueError) as e:
        fn(value, *args)
    msg = str(e.value)
    assert msg.startswith("T must be a real number, got ") and why in msg and "\n" not in msg


@pytest.mark.parametrize("value", ["3", b"3", 3 + 0j, np.complex128(3.0), True, np.True_])
def test_integers_refuse_strings_complex_and_booleans(value):
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        V.integer(value, "n", 1)


ARRAYS = [
    (np.array([1.0, 0.0, 0.0]) + 0j, "a complex number"),
    ([1.0, 1j, 0.0], "a complex number"),
    (["1.0", "0", "0"], "a string"),
    (np.array(["1", "0", "0"]), "a string"),
    ([True, 0.0, 0.0], "a boolean"),  # np.array would make it 1.0
    (np.array([True, False, False]), "a boolean"),
    (np.array([1.0, "0", 0.0], dtype=object), "a string"),
    (np.array([1.0, np.True_, 0.0], dtype=object), "a boolean"),
]


@pytest.mark.parametrize("value, why", ARRAYS)
def test_vectors_refuse_non_real_entries(value, why):
    with pytest.raises(ValueError) as e:
        V.vector3(value, "Omega0")
    msg = str(e.value)
    assert msg.startswith("Omega0 must be a real 3-vector, got ") and why in msg
    assert "\n" not in msg


@pytest.mark.parametrize("value, why", [
    (np.eye(3) + 0j, "a complex number"), (np.eye(3).astype(bool), "a boolean"),
    (np.eye(3).astype(str), "a string"), ([[1, 0, 0], [0, True, 0], [0, 0, 1]], "a boolean"),
])
def test_matrices_and_rotations_refuse_non_real_entries(value, why):
    for fn, name in ((V.inertia, "J"), (V.rotation, "R0"), (V.rotation_like, "R0")):
        with pytest.raises(ValueError) as e:
            fn(value, name)
        assert str(e.value).startswith(f"{name} must be") and why in str(e.value), fn
        assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match=r"^R must be .*" + why):
        V.rotations_like([value, value], "R")
    with pytest.raises(ValueError, match=r"^y0 must be a real vector"):
        flat = ([x for row in value for x in row] if isinstance(value, list)
                else list(np.asarray(value).ravel()))
        V.state(flat + [1, 2, 3], 12, [("R", 0)])


def test_quaternions_of_strings_or_complex_are_refused():
    for q in (["1", "0", "0", "0"], [1 + 0j, 0, 0, 0], [True, False, False, False]):
        with pytest.raises(ValueError, match="Quaternion q must be real numbers"):
            so3.Quaternion(q, "wxyz")


def test_real_numbers_of_every_kind_still_pass():
    assert V.positive(np.float32(2.5), "T") == 2.5
    assert V.positive(np.int64(2), "T") == 2.0
    assert V.positive(np.array(2.5), "T") == 2.5
    assert V.positive(Fraction(5, 2), "T") == 2.5
    assert V.integer(np.int32(4), "n", 1) == 4
    np.testing.assert_array_equal(V.vector3(np.array([1, 2, 3], dtype=object), "v"), [1, 2, 3])
    np.testing.assert_array_equal(V.vector3(np.arange(3, dtype=np.int8), "v"), [0, 1, 2])
    np.testing.assert_array_equal(V.inertia([[2, 0, 0], [0, 2, 0], [0, 0, 2.0]]), 2 * np.eye(3))
    np.testing.assert_array_equal(V.rotation_like(ROT.tolist(), "R"), ROT)


def _bvp(**change):
    kw = dict(problem="cubic", T=2.0, R0=np.eye(3), RT=ROT, Omega0=np.zeros(3),
              OmegaT=np.zeros(3), J=np.eye(3))
    kw.update(change)
    return solve_bvp(**kw)


@pytest.mark.parametrize("change, name", [
    (dict(T=True), "T"), (dict(T=np.True_), "T"), (dict(T="2.0"), "T"),
    (dict(T=2.0 + 0j), "T"), (dict(J=np.eye(3) + 0j), "J"),
    (dict(Omega0=np.array([0.1, 0.0, 0.0]) + 1e-3j), "Omega0"),
    (dict(RT=ROT + 0j), "RT"), (dict(RT=["0.3", "0", "0"]), "RT"),
    (dict(OmegaT=np.array([0, "0", 0], dtype=object)), "OmegaT"),
])
def test_solve_bvp_refuses_them_before_any_work(change, name):
    with pytest.raises(ValueError) as e:
        _bvp(**change)
    assert str(e.value).startswith(f"{name} must be") and "\n" not in str(e.value)


@pytest.mark.parametrize("change, name", [
    (dict(times=["0", "1", "2.0"]), "times"), (dict(times=[False, True, 2.0]), "times"),
    (dict(times=np.array([0, 1 + 0j, 2])), "times"), (dict(J=np.eye(3) + 0j), "J"),
    (dict(rotations=np.array([np.eye(3), ROT, ROT]) + 0j), "rotations"),
    (dict(rotations=[["0.1", "0", "0"], [0, 0, 0], [0, 0, 0.2]]), "rotations"),
    (dict(Omega0=[True, 0, 0]), "Omega0"), (dict(eps=True, problem="cubic_tension"), "eps"),
    (dict(velocities=np.array([[0, 0, 0]] * 3) + 0j), "velocities"),
])
def test_solve_spline_refuses_them_before_any_work(change, name):
    kw = dict(problem="cubic", times=[0.0, 1.0, 2.0], rotations=np.array([np.eye(3), ROT, ROT]),
              J=np.eye(3))
    kw.update(change)
    with pytest.raises(ValueError) as e:
        solve_spline(**kw)
    assert str(e.value).startswith(f"{name} must be") and "\n" not in str(e.value)


def test_integrate_refuses_a_boolean_horizon():
    from sasaki import integrate
    from sasaki.dynamics import load_system

    s = load_system("cubic")
    y0 = np.concatenate([np.eye(3).ravel(), np.zeros(s.n - 9)])
    with pytest.raises(ValueError, match=r"^T must be a real number, got True"):
        integrate(s, y0, True, J=np.eye(3))


def test_toml_numbers_still_load():
    """A scenario's numbers arrive as Python ints and floats: the paper's (ints in J's
    zeros, floats elsewhere) load and validate as before."""
    from sasaki import scenario

    doc = scenario.PAPER.to_dict()
    doc["vehicle"]["J"] = [[1, 0, 0], [0, 2, 0], [0, 0, 3]]
    sc = scenario._from_tables(doc, "f.toml")
    np.testing.assert_array_equal(sc.bvp_data()["J"], np.diag([1.0, 2.0, 3.0]))
