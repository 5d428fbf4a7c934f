"""The flat (Euclidean) first guess of the shooting: the per-axis linear problem of each
functional in the log chart, solved in closed form (:func:`euclidean_guess`).

Exact for ``J = I`` and motion about one fixed axis; elsewhere a start for Newton
(:mod:`sasaki.bvp.shooting`).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["SingularFlatProblem", "euclidean_guess", "expm_small"]


class SingularFlatProblem(np.linalg.LinAlgError):
    """The flat problem's linear system has no finite least-squares solution either
    (:func:`_least_squares`; its exact zero pivots in floats come from a minimum command
    with T / C of tens, whose modes e^(t / C) swamp the others)."""


def _companion(spec, params):
    """The per-axis flat ODE ``x^(d) = sum_i c_i x^(i)`` of the problem: ``(d, c)``."""
    if spec.order == 0:
        return 2, [0.0, 0.0]  # the geodesic: x'' = 0
    if spec.order == 2:
        return 4, [0.0, 0.0, params.get("eps", 0.0) ** 2, 0.0]  # x^(4) = eps^2 x^(2)
    if spec.commands:
        # L = 1/2 (x^(3) + x^(2) / C)^2 per axis: x^(6) = x^(4) / C^2
        return 6, [0.0, 0.0, 0.0, 0.0, params["C"] ** -2, 0.0]
    # x^(6) = eps2^2 x^(4) - eps1^2 x^(2)
    return 6, [0.0, 0.0, -params["eps1"] ** 2, 0.0, params["eps2"] ** 2, 0.0]


def _flow(d, c, t):
    """``exp(A t)`` of the companion matrix ``A`` of ``(d, c)``, as nested lists.

    Without tension (``c = 0``) ``A`` is nilpotent and the flow is the exact
    polynomial ``E_ij = t^(j-i) / (j-i)!``; otherwise :func:`expm_small`.
    """
    if not any(c):
        return [[t ** (k - i) / math.factorial(k - i) if k >= i else 0.0 for k in range(d)]
                for i in range(d)]
    A = np.zeros((d, d))
    A[np.arange(d - 1), np.arange(1, d)] = 1.0
    A[d - 1] = c
    with np.errstate(over="ignore", invalid="ignore"):  # huge tensions: a non-finite guess
        return expm_small(A * t).tolist()


#: :func:`expm_small` scales ``A`` to ``|X|_1 <= 1/8`` and sums Taylor to this degree:
#: the remainder is below ``(1/8)^11 / 11! ~ 4e-18``, under one rounding of the result
_EXPM_DEGREE = 10


def expm_small(A: np.ndarray) -> np.ndarray:
    """``exp(A)`` of a small square matrix: scaling and squaring of a Taylor polynomial.

    Not ``scipy.linalg.expm``: its LAPACK and BLAS calls wake OpenBLAS's thread
    pool, and on a loaded machine (a sweep, ``pytest -n 2``) one call of it took
    ~10 ms against 0.1 ms alone, more than a whole solve.  This uses only
    numpy's small products, which stay on the calling thread.

    Parameters
    ----------
    A : ndarray, shape=[d, d]

    Returns
    -------
    ndarray, shape=[d, d]
        ``exp(A)`` (tests/test_bvp.py compares it with ``scipy.linalg.expm``);
        non-finite when ``A`` is, or when its exponential overflows.
    """
    d = A.shape[0]
    norm = float(np.abs(A).sum(axis=0).max())
    s = max(0, math.ceil(math.log2(8.0 * norm))) if 0.0 < norm < math.inf else 0
    X = A * 2.0**-s
    E = np.eye(d) + X / _EXPM_DEGREE
    diag = E.reshape(-1)[:: d + 1]  # a view: Horner's "+ I" in place
    for k in range(_EXPM_DEGREE - 1, 0, -1):  # I + X/1 (I + X/2 (I + ... X/10))
        E = X @ E
        E *= 1.0 / k
        diag = E.reshape(-1)[:: d + 1]
        diag += 1.0
    for _ in range(s):
        E = E @ E
    return E


def _matmul(A, B):
    """Small nested-list product of ``A (d x d)`` and ``B (d x 3)`` (the guess's products;
    ``B (d x k)`` for the twists of another group)."""
    if len(B[0]) != 3:
        return [[sum(a * b[q] for a, b in zip(row, B)) for q in range(len(B[0]))]
                for row in A]
    out = []
    for row in A:
        x = y = z = 0.0
        for a, b in zip(row, B):
            x += a * b[0]
            y += a * b[1]
            z += a * b[2]
        out.append([x, y, z])
    return out


def _solve_small(A, B):
    """``A^{-1} B`` for a small nested-list ``A`` (partial pivoting); where elimination
    meets an exact zero pivot, the least-squares solution (:func:`_least_squares`)."""
    k = len(A)
    M = [list(A[i]) + list(B[i]) for i in range(k)]
    for j in range(k):
        p = max(range(j, k), key=lambda i: abs(M[i][j]))
        M[j], M[p] = M[p], M[j]
        if M[j][j] == 0.0:
            return _least_squares(A, B)
        for i in range(j + 1, k):
            f = M[i][j] / M[j][j]
            if f:
                M[i] = [a - f * b for a, b in zip(M[i], M[j])]
    X = [None] * k
    for i in range(k - 1, -1, -1):
        row = M[i][k:]
        for j in range(i + 1, k):
            row = [r - M[i][j] * x for r, x in zip(row, X[j])]
        X[i] = [r / M[i][i] for r in row]
    return X


def _least_squares(A, B):
    """The least-squares ``X`` of ``A X = B`` (nested lists), a guess where ``A`` is
    singular in floats: a minimum command with T / C of tens, whose flat modes
    e^(t / C) swamp the others in the end rows (SE(3) battery seed 2024 #12 at
    C = 0.267 s, T / C = 36, and a ``se3-claim`` point at T / C = 40 met an exact zero
    pivot; the guess is only a start for Newton).  Raises
    :class:`SingularFlatProblem` if even that is not finite."""
    A, B = np.asarray(A, float), np.asarray(B, float)
    # each condition its own weight: unscaled, the rows with e^(T / C) in them decide
    # alone and the start's conditions x(0) = 0, x'(0) = Omega0 are lost
    w = 1.0 / np.maximum(np.abs(A).max(axis=1), np.finfo(float).tiny)
    X = np.linalg.lstsq(A * w[:, None], B * w[:, None], rcond=None)[0]
    if not np.isfinite(X).all():
        raise SingularFlatProblem("singular flat boundary-value problem")
    return X.tolist()


def euclidean_guess(spec, params, T, X, Om0, Om1, jets0, jetsT, times):
    """Jets ``W0..W_order`` at ``times`` of the flat problem ``R = R0 exp(hat(x))``.

    ``x`` solves the linear Euclidean ODE of the problem (per axis) with
    ``x(0) = 0``, ``x(T) = X``, ``x'(0) = Omega0``, ``x'(T) = J_r(X)^{-1} Omega1``
    and the extra jet conditions (``W_k ~ x^(k+1)``; the geodesic, ``spec.order = 0``:
    only ``x(0) = 0``, ``x(T) = X``).  Exact for ``J = I`` and motion about one fixed
    axis.  On SE(3) and SE(2) the same in the group's log chart (``x`` a twist,
    ``J_r`` the group's; ``spec.G``).  ``times`` are the shooting nodes (equally
    spaced from 0), or any increasing times.  Returns
    ``(x (m, d), jets (m, order+1, d))``.

    In float arithmetic on nested lists: these are 4x4 / 6x6 problems, where
    each numpy call costs more than the whole product.
    """
    d, c = _companion(spec, params)
    E = _flow(d, c, T)
    if "M" in jets0 or "M" in jetsT:
        Z0 = _mixed_start(spec.G, d, E, params["C"], X, Om0, Om1, jets0, jetsT)
        return _guess_jets(spec, d, c, T, E, Z0, times)
    known = {0: [0.0] * spec.dim, 1: [float(v) for v in Om0]}
    for f, v in jets0.items():
        known[int(f[1:]) + 1] = [float(a) for a in v]
    endc = {0: [float(v) for v in X],
            1: (spec.G.right_jacobian_inv1(X) @ np.asarray(Om1, float)).tolist()}
    for f, v in jetsT.items():
        endc[int(f[1:]) + 1] = [float(a) for a in v]
    if spec.order == 0:  # the geodesic: its velocities are the unknowns
        del known[1], endc[1]
    unk = [i for i in range(d) if i not in known]
    rows = sorted(endc)
    # E[rows] (Z0_known + Z0_unknown) = endc, for the unknown rows of Z0
    rhs = [[endc[r][q] - sum(E[r][i] * known[i][q] for i in known) for q in range(spec.dim)]
           for r in rows]
    sol = _solve_small([[E[r][i] for i in unk] for r in rows], rhs)
    Z0 = [known[i] if i in known else sol[unk.index(i)] for i in range(d)]
    return _guess_jets(spec, d, c, T, E, Z0, times)


def _mixed_start(G, d, E, C, X, Om0, Om1, jets0, jetsT):
    """``Z0`` of a flat problem whose jet conditions may include the minimum-command
    natural condition ``"M"``: ``x^(3) + x^(2) / C = 0`` (``M = 0``) at that end.
    Besides them: ``x(0) = 0``, ``x'(0) = Omega0``, ``x(T) = X``,
    ``x'(T) = J_r(X)^-1 Omega1`` (``J_r`` of the group ``G``)."""
    lam = 1.0 / C
    e = [[1.0 if i == k else 0.0 for i in range(d)] for k in range(d)]
    rows = [e[0], e[1], E[0], E[1]]
    rhs = [[0.0] * len(X), [float(v) for v in Om0], [float(v) for v in X],
           (G.right_jacobian_inv1(X) @ np.asarray(Om1, float)).tolist()]
    for base, jets in ((e, jets0), (E, jetsT)):
        for f, v in jets.items():
            if f == "M":
                rows.append([a + lam * b for a, b in zip(base[3], base[2])])
            else:
                rows.append(list(base[int(f[1:]) + 1]))
            rhs.append([float(a) for a in v])
    return _solve_small(rows, rhs)


def _guess_jets(spec, d, c, T, E, Z0, times):
    """``(x, jets)`` at ``times`` of the flat solution with initial jets ``Z0`` (d x 3);
    ``E`` is its flow over ``T``."""
    tl = [float(t) for t in times]
    m = len(tl)
    h = tl[1] if m > 1 else 0.0
    uniform = m > 1 and tl[0] == 0.0 and all(
        abs(b - a - h) <= 1e-14 * max(1.0, abs(b)) for a, b in zip(tl, tl[1:])
    )
    if uniform:  # the shooting nodes: powers of one step's flow
        Eh = E if m == 2 and tl[1] == T else _flow(d, c, h)
        Zt = [Z0]
        for _ in range(1, m):
            Zt.append(_matmul(Eh, Zt[-1]))
    else:
        Zt = [_matmul(_flow(d, c, t), Z0) for t in tl]
    Zt = np.array(Zt)  # (m, d, 3)
    x = Zt[:, 0]
    jets = Zt[:, 1 : spec.order + 2].copy()
    G = spec.G
    for i in range(m):  # W0 = J_r(x) x'
        jets[i, 0] = G.right_jacobian1(x[i]) @ jets[i, 0]
    return x, jets
