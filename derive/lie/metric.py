"""Inner products on a Lie algebra: the left-invariant metrics, exactly.

A :class:`Metric` is a symmetric positive-definite matrix ``I`` (the
paper's inertia ``J`` on so(3); ``𝕀`` on se(3)) with its inverse ``Iinv``
kept as a separate matrix, so that a symbolic metric stays polynomial in its
entries, as :class:`sasaki.derive.so3.Inertia` does for ``J``.
``<a, b>_I = a^T I b``.

Entries are exact: integers, rationals (``fractions.Fraction``, strings such
as ``"1/10"``) or sympy symbols.  Floats are refused, since the derivation
decides identities exactly.  A numeric matrix is checked symmetric and
positive definite (Sylvester: every leading minor > 0); a symbolic one is
checked symmetric, and its values when substituted (:meth:`Metric.substitute`).

The named se(3) metrics (twists ``(omega, v)``, rotation first, body frame,
:mod:`sasaki.derive.lie.instances`):

* :func:`rigid_body` ``(J, m)``: ``diag(J, m I3)``, the kinetic energy about
  the centre of mass; with ``offset=c`` the same body's kinetic energy in the
  twists of a reference point at ``c`` from the centre of mass;
* :func:`kirchhoff` ``(J, m, J_a, M_a)``: ``diag(J + J_a, m I3 + M_a)``, a
  body in an ideal fluid with added inertia ``J_a`` and added mass ``M_a``.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations_with_replacement

import sympy as sp

from sasaki.derive.lie.instances import se3
from sasaki.errors import InputError

__all__ = [
    "Metric",
    "spd",
    "identity_metric",
    "symbolic_metric",
    "rigid_body",
    "kirchhoff",
    "exact_matrix",
]


@dataclass(frozen=True)
class Metric:
    """A left-invariant metric: the inner product ``I`` on the algebra and ``I^-1``.

    Attributes
    ----------
    I : sympy.ImmutableMatrix, shape (d, d)
        Symmetric positive definite; ``<a, b> = a^T I b``.
    Iinv : sympy.ImmutableMatrix, shape (d, d)
        Its inverse (separate symbols for a symbolic metric).
    name : str
        The name used in messages.
    """

    I: sp.ImmutableMatrix  # noqa: E741 -- the paper's name for the inertia operator
    Iinv: sp.ImmutableMatrix
    name: str = "I"

    @property
    def dim(self) -> int:
        """The dimension d of the algebra the metric lives on."""
        return int(self.I.shape[0])

    @property
    def is_numeric(self) -> bool:
        """True for a concrete (rational) metric."""
        return not (self.I.free_symbols or self.Iinv.free_symbols)

    def inner(self, a: sp.Matrix, b: sp.Matrix) -> sp.Expr:
        """``<a, b>_I = a^T I b``."""
        return (a.T * self.I * b)[0, 0]

    def substitute(self, value: object) -> dict[sp.Symbol, sp.Expr]:
        """The substitution sending the symbols of ``I`` and ``Iinv`` to ``value`` and its inverse.

        Parameters
        ----------
        value : (d, d) array_like
            An exact symmetric positive-definite matrix (validated).
        """
        concrete = spd(value, name=f"value of {self.name}")
        sub: dict[sp.Symbol, sp.Expr] = {}
        for M, V in ((self.I, concrete.I), (self.Iinv, concrete.Iinv)):
            for i in range(self.dim):
                for j in range(self.dim):
                    if isinstance(M[i, j], sp.Symbol):
                        sub[M[i, j]] = V[i, j]
        return sub


def exact_matrix(M: object, name: str) -> sp.Matrix:
    """``M`` as a sympy matrix of exact entries; an :class:`InputError` for floats."""
    try:
        out = sp.Matrix(M).applyfunc(sp.sympify)
    except (TypeError, ValueError, sp.SympifyError) as e:
        raise InputError(f"{name} must be a matrix of exact numbers or symbols, got {M!r}") from e
    floats = [e for e in out if e.atoms(sp.Float)]
    if floats:
        raise InputError(
            f"{name} has the float entry {floats[0]}; give exact entries "
            "(integers, fractions.Fraction, sympy.Rational or strings such as '1/10')"
        )
    complex_ = [e for e in out if e.is_real is False]
    if complex_:
        raise InputError(f"{name} has the non-real entry {complex_[0]}; give real entries")
    return out


def _check_symmetric(M: sp.Matrix, name: str) -> None:
    """Exact symmetry of a square matrix."""
    if not M.is_square:
        raise InputError(f"{name} must be square, got shape {M.shape}")
    for i, j in combinations_with_replacement(range(M.rows), 2):
        if sp.expand(M[i, j] - M[j, i]) != 0:
            raise InputError(
                f"{name} must be symmetric: entry ({i}, {j}) is {M[i, j]} but ({j}, {i}) is "
                f"{M[j, i]} in {M.tolist()}"
            )


def _check_spd(M: sp.Matrix, name: str) -> None:
    """Exact symmetry, and positive definiteness when ``M`` is numeric (Sylvester)."""
    _check_symmetric(M, name)
    if M.free_symbols:
        return
    for k in range(1, M.rows + 1):
        minor = M[:k, :k].det()
        if not minor > 0:
            raise InputError(
                f"{name} must be positive definite: its leading {k}x{k} minor is {minor} "
                f"in {M.tolist()}; give a symmetric positive-definite matrix"
            )


def spd(I: object, *, name: str = "I", Iinv: object = None) -> Metric:  # noqa: E741
    """The metric of any exact symmetric positive-definite matrix.

    Parameters
    ----------
    I : (d, d) array_like
        Exact entries (integers, rationals, symbols).
    name : str, optional
        The name used in messages.
    Iinv : (d, d) array_like, optional
        Its inverse; by default computed exactly.

    Raises
    ------
    InputError
        If ``I`` is not square, has a float entry, is not symmetric, is
        numeric and not positive definite, or ``Iinv`` is not its inverse.
    """
    M = exact_matrix(I, name)
    _check_spd(M, name)
    if Iinv is None:
        Minv = M.inv()
    else:
        Minv = exact_matrix(Iinv, f"inverse of {name}")
        _check_symmetric(Minv, f"inverse of {name}")
        # A symbolic pair (separate symbols) is an inverse only once substituted.
        numeric = not (M.free_symbols or Minv.free_symbols)
        if Minv.shape != M.shape or numeric and M * Minv != sp.eye(M.rows):
            raise InputError(f"the inverse given for {name} is not its inverse: {Minv.tolist()}")
    return Metric(sp.ImmutableMatrix(M), sp.ImmutableMatrix(Minv), name)


def identity_metric(d: int) -> Metric:
    """The metric ``I = I_d`` (bi-invariant on so(3), not on se(3))."""
    if not isinstance(d, int) or d < 1:
        raise InputError(f"identity_metric: the dimension must be a positive integer, got {d!r}")
    return Metric(sp.ImmutableMatrix(sp.eye(d)), sp.ImmutableMatrix(sp.eye(d)), "identity")


def _symmetric(name: str, d: int) -> sp.Matrix:
    s = {(i, j): sp.Symbol(f"{name}_{i}{j}", real=True) for i in range(d) for j in range(i, d)}
    return sp.Matrix(d, d, lambda i, j: s[(min(i, j), max(i, j))])


def symbolic_metric(d: int, name: str = "I") -> Metric:
    """A general symmetric metric: symbols ``{name}_ij`` and ``{name}inv_ij`` (i <= j).

    With ``d = 3, name = "J"`` these are the symbols of
    :func:`sasaki.derive.so3.symbolic_inertia`.
    """
    return Metric(
        sp.ImmutableMatrix(_symmetric(name, d)), sp.ImmutableMatrix(_symmetric(f"{name}inv", d)),
        name,
    )


def _mass(m: object, name: str = "m") -> sp.Expr:
    mass = exact_matrix([[m]], name)[0, 0]
    if not mass.free_symbols and not mass > 0:
        raise InputError(f"{name} must be a positive mass, got {mass}")
    return mass


def _centre_of_mass_map(c: sp.Matrix) -> sp.Matrix:
    """``T`` with ``(omega, v_cm) = T (omega, v)``: the twist of the centre of mass.

    The centre of mass sits at ``-c`` from the reference point, in the body
    frame; a body point ``r`` moves at ``(hat(xi) (r, 1))[:3] = v + omega x r``.
    """
    algebra = se3()
    xi = algebra.vector("xi")
    v_cm = (algebra.hat(xi) * sp.Matrix([*(-c), 1]))[:3, 0]
    return sp.Matrix([*xi[:3], *v_cm]).jacobian(xi)


def rigid_body(J: object, m: object, *, offset: object = None, Jinv: object = None) -> Metric:
    """The kinetic-energy metric of a rigid body on se(3), twists ``(omega, v)``.

    Parameters
    ----------
    J : (3, 3) array_like
        The inertia about the centre of mass, body axes (kg m^2); exact.
    m : number or symbol
        The mass (kg), positive.
    offset : (3,) array_like, optional
        ``c``: the reference point whose twists the metric measures, at ``c``
        from the centre of mass in the body frame (m).  ``None``: the centre
        of mass itself, ``I = diag(J, m I3)``.  Otherwise ``I = T^T diag(J,
        m I3) T``, ``T`` the map from the reference point's twist to the
        centre of mass's (:func:`_centre_of_mass_map`).
    Jinv : (3, 3) array_like, optional
        ``J``'s inverse, for a symbolic ``J`` (default: computed).

    Raises
    ------
    InputError
        If ``J`` is not exact symmetric positive definite, ``m`` not positive
        or ``offset`` not an exact 3-vector.
    """
    inertia = spd(J, name="rigid_body: J", Iinv=Jinv)
    mass = _mass(m, "rigid_body: m")
    I_cm = sp.diag(inertia.I, mass * sp.eye(3))
    Iinv_cm = sp.diag(inertia.Iinv, sp.eye(3) / mass)
    if offset is None:
        return Metric(sp.ImmutableMatrix(I_cm), sp.ImmutableMatrix(Iinv_cm), "rigid_body")
    c = exact_matrix(offset, "rigid_body: offset")
    if c.shape not in ((3, 1), (1, 3)):
        raise InputError(f"rigid_body: offset must be a 3-vector, got shape {c.shape}")
    T = _centre_of_mass_map(c.reshape(3, 1))
    Tinv = T.inv()
    I = (T.T * I_cm * T).applyfunc(sp.expand)  # noqa: E741
    Iinv = (Tinv * Iinv_cm * Tinv.T).applyfunc(sp.expand)
    return Metric(sp.ImmutableMatrix(I), sp.ImmutableMatrix(Iinv), "rigid_body offset")


def kirchhoff(J: object, m: object, J_a: object, M_a: object) -> Metric:
    """A rigid body in an ideal fluid: ``I = diag(J + J_a, m I3 + M_a)`` on se(3).

    Parameters
    ----------
    J : (3, 3) array_like
        The body's inertia about its centre of mass (kg m^2); exact SPD.
    m : number or symbol
        The body's mass (kg), positive.
    J_a : (3, 3) array_like
        The added inertia of the fluid, body axes (kg m^2); exact symmetric.
    M_a : (3, 3) array_like
        The added mass, body axes (kg), anisotropic in general; exact symmetric.

    Raises
    ------
    InputError
        If a block is not exact symmetric (``J`` positive definite), ``m`` is
        not positive, or the total is not positive definite.
    """
    body = spd(J, name="kirchhoff: J")
    mass = _mass(m, "kirchhoff: m")
    blocks = []
    for value, name in ((J_a, "kirchhoff: J_a"), (M_a, "kirchhoff: M_a")):
        M = exact_matrix(value, name)
        if M.shape != (3, 3):
            raise InputError(f"{name} must be 3x3, got shape {M.shape}")
        _check_symmetric(M, name)  # an added mass need not be definite on its own
        blocks.append(M)
    rot = spd(body.I + blocks[0], name="kirchhoff: J + J_a")
    trans = spd(mass * sp.eye(3) + blocks[1], name="kirchhoff: m I3 + M_a")
    return Metric(
        sp.ImmutableMatrix(sp.diag(rot.I, trans.I)),
        sp.ImmutableMatrix(sp.diag(rot.Iinv, trans.Iinv)),
        "kirchhoff",
    )

