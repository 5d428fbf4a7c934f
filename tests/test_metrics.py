"""The runtime se(3) metrics (:mod:`sasaki.metrics`) against the derivation's exact ones."""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from sasaki import metrics, se3
from sasaki.errors import InputError

J = [[Fraction(3, 2), Fraction(1, 5), 0], [Fraction(1, 5), 2, Fraction(-1, 10)],
     [0, Fraction(-1, 10), Fraction(5, 2)]]
M = Fraction(7, 3)
C = [Fraction(1, 4), Fraction(-3, 10), Fraction(1, 2)]
J_A = [[Fraction(1, 10), 0, 0], [0, Fraction(1, 5), Fraction(1, 20)], [0, Fraction(1, 20), 1]]
M_A = [[Fraction(1, 2), 0, Fraction(1, 10)], [0, 3, 0], [Fraction(1, 10), 0, Fraction(9, 4)]]


def _f(a) -> np.ndarray:
    return np.array(a, dtype=float)


def _exact(metric) -> np.ndarray:
    return np.array(metric.I.tolist(), dtype=float)


@pytest.mark.parametrize("offset", [None, C])
def test_rigid_body_is_the_derivations(offset):
    from sasaki.derive.lie import metric as exact

    got = metrics.rigid_body(_f(J), float(M), None if offset is None else _f(offset))
    want = _exact(exact.rigid_body(J, M, offset=offset))
    assert np.abs(got - want).max() <= 1e-15 * np.abs(want).max()


def test_kirchhoff_is_the_derivations():
    from sasaki.derive.lie import metric as exact

    got = metrics.kirchhoff(_f(J), float(M), _f(J_A), _f(M_A))
    want = _exact(exact.kirchhoff(J, M, J_A, M_A))
    assert np.abs(got - want).max() <= 1e-15 * np.abs(want).max()


def test_offset_metric_is_the_right_translated_one():
    """Moving the reference point by ``c`` is the right translation by ``h = (I3, c)``:
    a curve ``g(t)`` of the centre of mass is ``g(t) h`` of the reference point, its
    twists ``Ad_{h^-1} xi``, so ``I_c = Ad_h^T I Ad_h`` (the same kinetic energy)."""
    h = np.eye(4)
    h[:3, 3] = _f(C)
    I0 = metrics.rigid_body(_f(J), float(M))
    Ic = metrics.rigid_body(_f(J), float(M), _f(C))
    Ad = se3.adjoint(h)
    assert np.abs(Ic - Ad.T @ I0 @ Ad).max() < 1e-14
    # and the energy of one motion agrees: xi_c = Ad_{h^-1} xi_cm
    xi_cm = np.array([0.3, -0.2, 0.5, 1.0, 0.4, -0.7])
    xi_c = se3.adjoint(se3.inverse(h)) @ xi_cm
    assert abs(xi_c @ Ic @ xi_c - xi_cm @ I0 @ xi_cm) < 1e-13


@pytest.mark.parametrize("call, match", [
    (lambda: metrics.rigid_body(np.eye(3), -1.0), "rigid_body: m"),
    (lambda: metrics.rigid_body(-np.eye(3), 1.0), "rigid_body: J"),
    (lambda: metrics.rigid_body(np.eye(3), 1.0, [0.0, 1.0]), "rigid_body: offset"),
    (lambda: metrics.kirchhoff(np.eye(3), 1.0, [[0, 1], [1, 0]], np.eye(3)), "kirchhoff: J_a"),
    (lambda: metrics.kirchhoff(np.eye(3), 1.0, np.zeros((3, 3)), [[0, 1, 0], [0, 0, 0],
                                                                  [0, 0, 0]]), "kirchhoff: M_a"),
    (lambda: metrics.kirchhoff(np.eye(3), 1.0, np.zeros((3, 3)), -2 * np.eye(3)),
     "positive definite"),
])
def test_bad_input_names_the_value(call, match):
    with pytest.raises(InputError, match=match):
        call()
