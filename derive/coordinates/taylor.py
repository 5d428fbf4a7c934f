"""Exact arithmetic for the coordinate derivation: Taylor jets and working precision.

:class:`TaylorJet` carries a truncated Taylor series along a curve together
with forward-mode partials, so that total time derivatives and partial
derivatives of a Lagrangian are evaluated exactly up to rounding.
:data:`PRECISIONS` names the working number types (float64, x87 extended,
mpmath); the helpers here convert to them and solve batched 3x3 systems in
any of them.
"""
from __future__ import annotations

import numpy as np

__all__ = ["TaylorJet", "MODULE", "PRECISIONS", "ode_jets"]



def _conv(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Truncated Cauchy product along axis -2 (the Taylor order)."""
    n = u.shape[-2]
    out = np.zeros(np.broadcast_shapes(u.shape, w.shape), dtype=np.result_type(u, w))
    for i in range(n):
        out[..., i:, :] += u[..., i : i + 1, :] * w[..., : n - i, :]
    return out


class TaylorJet:
    """A scalar along a curve: truncated Taylor series in t, with gradients.

    ``c`` has shape ``(1 + P, N + 1, S)``: row 0 holds the Taylor coefficients
    ``f_n = f^(n)(0)/n!`` of the value, rows ``1..P`` those of its partial
    derivatives with respect to P independent parameters (forward mode), for a
    batch of S points.  Arithmetic is exact up to rounding for every retained
    order, so sympy expressions lambdified with :data:`MODULE` evaluate on it.
    """

    __slots__ = ("c",)
    __array_ufunc__ = None  # numpy scalars defer to the reflected operators

    def __init__(self, c: np.ndarray):
        self.c = c

    # -- construction -----------------------------------------------------
    @classmethod
    def variable(cls, coeffs: np.ndarray, n_params: int = 0, param: int | None = None):
        """A series with coefficients ``coeffs`` (shape ``(N+1, S)``).

        With ``param = p`` its derivative with respect to parameter p is 1.
        """
        c = np.zeros((1 + n_params,) + coeffs.shape, dtype=coeffs.dtype)
        c[0] = coeffs
        if param is not None:
            c[1 + param, 0] = 1.0
        return cls(c)

    # -- helpers ----------------------------------------------------------
    def _lift(self, other) -> TaylorJet:
        if isinstance(other, TaylorJet):
            return other
        c = np.zeros_like(self.c)
        c[0, 0] = other
        return TaylorJet(c)

    @property
    def value(self) -> np.ndarray:
        """Taylor coefficients of the value, shape ``(N+1, S)``."""
        return self.c[0]

    @property
    def grad(self) -> np.ndarray:
        """Taylor coefficients of the partials, shape ``(P, N+1, S)``."""
        return self.c[1:]

    def derivative(self) -> TaylorJet:
        """``d/dt`` (the top coefficient becomes unknown and is set to 0)."""
        n = self.c.shape[1]
        c = np.zeros_like(self.c)
        c[:, :-1] = self.c[:, 1:] * np.arange(1, n)[None, :, None]
        return TaylorJet(c)

    # -- arithmetic -------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, TaylorJet):
            return TaylorJet(self.c + other.c)
        c = self.c.copy()
        c[0, 0] += other
        return TaylorJet(c)

    __radd__ = __add__

    def __neg__(self):
        return TaylorJet(-self.c)

    def __pos__(self):
        return self

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if not isinstance(other, TaylorJet):
            return TaylorJet(self.c * other)
        a, b = self.c, other.c
        val = _conv(a[:1], b[:1])
        grad = _conv(a[:1], b[1:]) + _conv(a[1:], b[:1])
        return TaylorJet(np.concatenate([val, grad]))

    __rmul__ = __mul__

    def reciprocal(self) -> TaylorJet:
        v = self.c[0]
        r = np.zeros_like(v)
        r[0] = 1 / v[0]  # an int numerator keeps Fractions exact
        for k in range(1, v.shape[0]):
            r[k] = -np.sum(v[1 : k + 1] * r[k - 1 :: -1][: k], axis=0) * r[0]
        grad = -_conv(_conv(r[None], r[None]), self.c[1:])
        return TaylorJet(np.concatenate([r[None], grad]))

    def __truediv__(self, other):
        if not isinstance(other, TaylorJet):
            return TaylorJet(self.c / other)
        return self * other.reciprocal()

    def __rtruediv__(self, other):
        return self.reciprocal() * other

    def __pow__(self, n):
        if int(n) != n:
            raise TypeError("TaylorJet supports integer powers only")
        n = int(n)
        if n < 0:
            return self.reciprocal() ** (-n)
        out, base = self._lift(1), self
        while n:
            if n & 1:
                out = out * base
            n >>= 1
            if n:
                base = base * base
        return out

    def sincos(self) -> tuple[TaylorJet, TaylorJet]:
        v = self.c[0]
        s, c = np.zeros_like(v), np.zeros_like(v)
        s[0], c[0] = _elementwise("sin", v[0]), _elementwise("cos", v[0])
        for k in range(1, v.shape[0]):
            j = np.arange(1, k + 1)[:, None]
            s[k] = np.sum(j * v[1 : k + 1] * c[k - 1 :: -1][:k], axis=0) / k
            c[k] = -np.sum(j * v[1 : k + 1] * s[k - 1 :: -1][:k], axis=0) / k
        gs = _conv(c[None], self.c[1:])
        gc = -_conv(s[None], self.c[1:])
        return (
            TaylorJet(np.concatenate([s[None], gs])),
            TaylorJet(np.concatenate([c[None], gc])),
        )


def _elementwise(name: str, *args):
    """``numpy.<name>``, or ``mpmath.<name>`` elementwise on object arrays."""
    arrs = [np.asarray(a) for a in args]
    if any(a.dtype == object for a in arrs):
        import mpmath

        fn = {"arctan2": mpmath.atan2}.get(name) or getattr(mpmath, name)
        return np.frompyfunc(fn, len(args), 1)(*arrs)
    return getattr(np, name)(*arrs)


def _sin(a):
    return a.sincos()[0] if isinstance(a, TaylorJet) else _elementwise("sin", a)


def _cos(a):
    return a.sincos()[1] if isinstance(a, TaylorJet) else _elementwise("cos", a)


#: lambdify namespace that evaluates sympy expressions on :class:`TaylorJet`.
MODULE = {"sin": _sin, "cos": _cos}


def _series(coeffs: np.ndarray, n_params: int = 0, param: int | None = None) -> TaylorJet:
    return TaylorJet.variable(np.asarray(coeffs), n_params, param)


def _factorial(m: int) -> int:
    out = 1
    for i in range(2, m + 1):
        out *= i
    return out


#: Working precisions: name -> numpy dtype.  ``longdouble`` is the x87 80-bit
#: format on x86-64 Linux (3 more digits than float64); ``mpmath`` uses object
#: arrays of ``mpmath.mpf`` at the current ``mpmath.mp.dps`` (slow, reference).
PRECISIONS = {"float64": np.float64, "longdouble": np.longdouble, "mpmath": object}


def _convert(a, precision: str) -> np.ndarray:
    """``a`` as an array of the working ``precision`` (exact from float64)."""
    try:
        dtype = PRECISIONS[precision]
    except KeyError:
        raise ValueError(
            f"unknown precision {precision!r}; expected one of {', '.join(PRECISIONS)}"
        ) from None
    a = np.asarray(a)
    if dtype is object:
        import mpmath

        conv = mpmath.mpf if a.dtype == object else (lambda v: mpmath.mpf(float(v)))
        out = np.empty(a.shape, dtype=object)
        for idx in np.ndindex(a.shape):
            out[idx] = conv(a[idx])
        return out
    return a.astype(dtype)


def _solve3(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``M x = b`` for a batch of 3x3 systems (Cramer's rule, any dtype).

    ``M`` has shape ``(S, 3, 3)``, ``b`` shape ``(S, 3)``.
    """
    def det(A):
        return (
            A[:, 0, 0] * (A[:, 1, 1] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 1])
            - A[:, 0, 1] * (A[:, 1, 0] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 0])
            + A[:, 0, 2] * (A[:, 1, 0] * A[:, 2, 1] - A[:, 1, 1] * A[:, 2, 0])
        )

    d = det(M)
    out = np.empty(b.shape, dtype=np.result_type(M, b))
    for j in range(3):
        Mj = M.copy()
        Mj[:, :, j] = b
        out[:, j] = det(Mj) / d
    return out


def ode_jets(f, y0, order: int) -> np.ndarray:
    """The derivatives ``y(0), y'(0), .., y^(order)(0)`` of the solution of ``y' = f(y)``.

    Parameters
    ----------
    f : callable
        ``f(y) -> list``: the right-hand side on a list of components, in
        plain arithmetic (a polynomial vector field compiled by
        :func:`sasaki.derive.exact.compile_exact`, or any lambdified
        expression); it is evaluated on :class:`TaylorJet` s.
    y0 : sequence
        The initial state, of any number type (``fractions.Fraction`` keeps
        everything exact).
    order : int
        The highest derivative wanted.

    Returns
    -------
    numpy.ndarray, shape ``(order + 1, n)``
        ``out[k] = y^(k)(0)``, in the number type of ``y0`` (object arrays
        for Fractions).

    Notes
    -----
    Order by order: the Taylor coefficient ``k`` of ``f(y(t))`` needs only
    ``y_0 .. y_k``, and ``y_{k+1} = f(y)_k / (k + 1)``; ``order``
    evaluations of ``f`` on truncated series, no approximation.
    """
    y0 = np.asarray(y0)
    n = y0.shape[0]
    coeffs = np.zeros((n, order + 1, 1), dtype=y0.dtype)
    coeffs[:, 0, 0] = y0
    for k in range(order):
        out = f([_series(coeffs[i]) for i in range(n)])
        for i, c in enumerate(out):
            ck = c.value[k, 0] if isinstance(c, TaylorJet) else (c if k == 0 else 0)
            coeffs[i, k + 1, 0] = ck / (k + 1)
    return np.stack([coeffs[:, k, 0] * _factorial(k) for k in range(order + 1)])


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``M x = b`` for a batch of n x n systems (any dtype of :data:`PRECISIONS`).

    ``M`` has shape ``(S, n, n)``, ``b`` shape ``(S, n)``.  Gaussian
    elimination with partial pivoting, written out because
    :func:`numpy.linalg.solve` takes neither ``longdouble`` nor mpmath.
    """
    A = np.array(M, copy=True)
    x = np.array(b, copy=True)
    S, n, _ = A.shape
    rows = np.arange(S)
    for c in range(n):
        mags = np.stack([_elementwise("fabs", A[:, r, c]) for r in range(c, n)], axis=1)
        piv = c + np.argmax(mags.astype(float), axis=1)
        A[rows, c], A[rows, piv] = A[rows, piv].copy(), A[rows, c].copy()
        x[rows, c], x[rows, piv] = x[rows, piv].copy(), x[rows, c].copy()
        for r in range(c + 1, n):
            f = A[:, r, c] / A[:, c, c]
            A[:, r, c:] -= f[:, None] * A[:, c, c:]
            x[:, r] -= f * x[:, c]
    for c in range(n - 1, -1, -1):
        x[:, c] = (x[:, c] - np.sum(A[:, c, c + 1 :] * x[:, c + 1 :], axis=1)) / A[:, c, c]
    return x


def _as_batch(a: np.ndarray, tail: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    lead = a.shape[: a.ndim - len(tail)]
    if a.shape[a.ndim - len(tail) :] != tail:
        raise ValueError(f"expected trailing shape {tail}, got {a.shape}")
    return a.reshape((-1,) + tail), lead
