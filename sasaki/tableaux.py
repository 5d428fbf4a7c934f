"""Coefficients of the fixed-step Lie-group integrators, defined once.

``DOP853``: the 12-stage, order-8 explicit Runge--Kutta method of Dormand and
Prince (Hairer, Norsett and Wanner, *Solving Ordinary Differential Equations I*,
2nd ed., sec. II.10; the 8th-order solution of ``dop853.f``, without its error
estimators and dense output).  Applied by Munthe-Kaas's method with the exact
``dexp^{-1}`` of SO(3) it keeps order 8 on the group (RKMK8, see
``templates/c/kernels/rkmk.h`` and :mod:`sasaki.backends.rkmk`).

``gauss_legendre(order)``: the nodes and weights of the Gauss--Legendre rule on
``[0, 1]``, the stages of the Gauss collocation methods
(:mod:`sasaki.ocp.collocation`) and the quadrature of
:meth:`sasaki.integration.Trajectory.quad`.

``DOPRI5``: the 7-stage Dormand--Prince 5(4) pair with its error weights and
dense output (the same matrices as scipy's ``RK45``), the adaptive RKMK of
:func:`sasaki.integration.integrate_adaptive`.

``CF4``: the fourth-order commutator-free Lie-group method of Celledoni,
Marthinsen and Owren (*Commutator-free Lie group methods*, FGCS 19 (2003)
341--352), used by :mod:`sasaki.backends.cf4` and
:func:`sasaki.integration.cf4_step` (the C kernel
``templates/c/kernels/cf4.h`` states the scheme and writes the same
numbers).  Its vector parts are the classical RK4 tableau, :attr:`CF4.rk`.

The C kernel's DOP853 tableau is printed from this module by ``make derive``;
``tests/test_tableaux.py`` checks every order condition up to order 8 (the
200 rooted trees) and that one of order 9 fails, the classical conditions of
CF4's RK4 up to order 4, and CF4's order 4 on SO(3).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["Tableau", "EmbeddedTableau", "CommutatorFree", "DOP853", "DOPRI5", "CF4",
           "gauss_legendre"]


class Tableau:
    """An explicit tableau: ``a`` (s, s) strictly lower triangular, ``b`` (s,), ``c = a @ 1``."""

    def __init__(self, name: str, order: int, a, b):
        self.name = name
        self.order = order
        self.a = np.array(a, dtype=float)
        self.b = np.array(b, dtype=float)
        self.c = self.a.sum(axis=1)
        self.stages = self.b.size
        if self.a.shape != (self.stages, self.stages) or np.triu(self.a).any():
            raise ValueError(
                f"{name}: a must be strictly lower triangular ({self.stages}, {self.stages})"
            )


class EmbeddedTableau(Tableau):
    """A tableau with an embedded error estimate and a dense output.

    ``error`` (s,) is ``b - bhat``; ``dense`` (s, q) gives the continuous
    extension ``y(t_n + th h) = y_n + h sum_j K_j (dense[j] . (th, th^2, ..., th^q))``.
    """

    def __init__(self, name: str, order: int, a, b, error, dense):
        super().__init__(name, order, a, b)
        self.error = np.array(error, dtype=float)
        self.dense = np.array(dense, dtype=float)
        if self.error.shape != (self.stages,) or self.dense.shape[0] != self.stages:
            raise ValueError(
                f"{name}: error needs shape ({self.stages},), dense ({self.stages}, q)"
            )


# rows of a (the strictly lower part), then b; 17 significant digits
_DOP853_A = [
    [],
    [0.05260015195876773],
    [0.0197250569845379, 0.0591751709536137],
    [0.02958758547680685, 0.0, 0.08876275643042054],
    [0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792],
    [0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242],
    [0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125],
    [
        0.03709200011850479,
        0.0,
        0.0,
        0.17038392571223998,
        0.10726203044637328,
        -0.015319437748624402,
        0.008273789163814023,
    ],
    [
        0.6241109587160757,
        0.0,
        0.0,
        -3.3608926294469414,
        -0.868219346841726,
        27.59209969944671,
        20.154067550477894,
        -43.48988418106996,
    ],
    [
        0.47766253643826434,
        0.0,
        0.0,
        -2.4881146199716677,
        -0.590290826836843,
        21.230051448181193,
        15.279233632882423,
        -33.28821096898486,
        -0.020331201708508627,
    ],
    [
        -0.9371424300859873,
        0.0,
        0.0,
        5.186372428844064,
        1.0914373489967295,
        -8.149787010746927,
        -18.52006565999696,
        22.739487099350505,
        2.4936055526796523,
        -3.0467644718982196,
    ],
    [
        2.273310147516538,
        0.0,
        0.0,
        -10.53449546673725,
        -2.0008720582248625,
        -17.9589318631188,
        27.94888452941996,
        -2.8589982771350235,
        -8.87285693353063,
        12.360567175794303,
        0.6433927460157636,
    ],
]
_DOP853_B = [
    0.054293734116568765,
    0.0,
    0.0,
    0.0,
    0.0,
    4.450312892752409,
    1.8915178993145003,
    -5.801203960010585,
    0.3111643669578199,
    -0.1521609496625161,
    0.20136540080403034,
    0.04471061572777259,
]


def _lower(rows):
    s = len(rows)
    a = np.zeros((s, s))
    for i, r in enumerate(rows):
        a[i, : len(r)] = r
    return a


DOP853 = Tableau("DOP853", 8, _lower(_DOP853_A), _DOP853_B)

# Dormand and Prince (1980); the dense-output matrix is Shampine's, as in
# Hairer, Norsett and Wanner and scipy's RK45.
DOPRI5 = EmbeddedTableau(
    "DOPRI5",
    5,
    _lower(
        [
            [],
            [1 / 5],
            [3 / 40, 9 / 40],
            [44 / 45, -56 / 15, 32 / 9],
            [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
            [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
            [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
        ]
    ),
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0],
    error=[-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40],
    dense=[
        [1.0, -2.8535800653862835, 3.0717434641059005, -1.1270175653862835],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 4.023133379230305, -6.249321565289, 2.675424484351598],
        [0.0, -3.7324019615885042, 10.068970589843675, -5.685526961588504],
        [0.0, 2.5548038301849423, -6.399112377351017, 3.5219323679207912],
        [0.0, -1.3744241142186024, 3.272657752246729, -1.7672812570757455],
        [0.0, 1.3824689317781436, -3.764937863556287, 2.382468931778144],
    ],
)


class CommutatorFree:
    """A commutator-free Lie-group method for ``Rdot = R hat(w(y))``, ``vdot = k(y)``.

    Stage ``i`` (``i = 1 .. s-1``; stage 0 is the step's start ``(R, v)``)::

        R_i = R_base exp(h sum_j alpha_ij w_j),   v_i = v + h sum_j rk.a[i, j] k_j

    with ``(base, alpha_i) = stages[i - 1]``, and the step::

        R' = R exp(h beta^(1) . w) exp(h beta^(2) . w) ...,   v' = v + h rk.b . k

    with ``output = (beta^(1), beta^(2), ...)`` (products act on the right,
    leftmost factor first).  ``rk`` is the underlying Runge--Kutta method: the
    exponents of a stage, followed back through its bases, sum to its row of
    ``rk.a``, and the output exponents sum to ``rk.b``.
    """

    def __init__(self, name: str, order: int, stages, output, rk: Tableau):
        self.name = name
        self.order = order
        self.stages = tuple((int(base), np.array(alpha, dtype=float)) for base, alpha in stages)
        self.output = tuple(np.array(beta, dtype=float) for beta in output)
        self.rk = rk
        if len(self.stages) != rk.stages - 1 or any(
            not 0 <= base < i for i, (base, _) in enumerate(self.stages, 1)
        ):
            raise ValueError(f"{name}: stage i needs a base stage in 0..i-1, for i = 1..s-1")


CF4 = CommutatorFree(
    "CF4",
    4,
    stages=[
        (0, (0.5, 0.0, 0.0, 0.0)),
        (0, (0.0, 0.5, 0.0, 0.0)),
        (1, (-0.5, 0.0, 1.0, 0.0)),  # R_4 = R_2 exp(h (w_3 - w_1 / 2))
    ],
    output=[
        (3 / 12, 2 / 12, 2 / 12, -1 / 12),
        (-1 / 12, 2 / 12, 2 / 12, 3 / 12),
    ],
    rk=Tableau(
        "RK4",
        4,
        [[0.0] * 4, [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
        [1 / 6, 1 / 3, 1 / 3, 1 / 6],
    ),
)


@functools.lru_cache(maxsize=16)
def gauss_legendre(order: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``order``-point Gauss--Legendre rule on ``[0, 1]``.

    Parameters
    ----------
    order : int
        The number of nodes, ``>= 1`` (exact for polynomials of degree ``2 order - 1``).

    Returns
    -------
    x, w : ndarray, shape=[order]
        Nodes in ``(0, 1)``, increasing, and weights summing to 1 (numpy's rule on
        ``[-1, 1]`` mapped: ``(x + 1) / 2``, ``w / 2``); read-only, computed once per order.
    """
    x, w = np.polynomial.legendre.leggauss(int(order))
    x, w = 0.5 * (x + 1.0), 0.5 * w
    x.flags.writeable = w.flags.writeable = False
    return x, w
