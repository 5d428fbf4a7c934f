"""Cubics, quintics and minimum-command curves in coordinates: an independent check of the engine.

This module derives the Euler-Lagrange equations of

* the cubic in tension, paper eq. ``cubic_in_tension_variational_principle``,
  ``L = eps^2 |q'|^2 + |nabla_q' q'|^2`` (``cubic``: ``eps = 0``), and
* the quintic in tension, paper eq. ``quintic_in_tension_variational_principle``,
  ``L = eps1^2 |q'|^2 + eps2^2 |nabla_q' q'|^2 + |nabla^2_q' q'|^2``
  (``quintic``: ``eps1 = eps2 = 0``),

and of the minimum-command functional ``min_command``
(:mod:`sasaki.derive.functionals`), ``L = 1/2 mu^T J mu``,
``mu = taudot + tau / C``, ``tau = J Omegadot - (J Omega) x Omega``
(:mod:`.command`: ``Omega = E(x) x'`` and its total time derivatives in the
jets, then plain vector algebra; order 3 in ``x`` like the quintic),
a second way, with nothing from the reduced engine (:mod:`sasaki.derive.engine`,
:mod:`sasaki.derive.jets`, :mod:`sasaki.derive.so3`): plain Riemannian
geometry in a chart of SO(3).

Chart
    ZYX Euler angles ``x = (psi, theta, phi)``,
    ``R(x) = Rz(psi) Ry(theta) Rx(phi)``, regular for ``cos(theta) != 0``.
    ``E(x)`` is read off symbolically from ``hat(E(x) x') = R^T dR/dt``, so
    the body angular velocity (:mod:`sasaki.layouts`) is ``Omega = E(x) x'``.
Metric and connection
    The left-invariant metric of inertia ``J`` in the chart is
    ``g(x) = E(x)^T J E(x)``, with inverse ``E^{-1} J^{-1} E^{-T}``.  The
    Christoffel symbols are computed from ``g`` symbolically,
    ``Gamma^i_jk = 1/2 g^il (d_j g_lk + d_k g_lj - d_l g_jk)``, and so are
    their first derivatives ``d_l Gamma^i_jk``.
Lagrangian
    In the jet variables ``X_m = x^(m)`` the covariant jets are
    ``V_0 = X_1``, ``V_1 = nabla_q' q' = X_2 + Gamma(X_1, X_1)`` and
    ``V_2 = nabla^2_q' q' = D V_1 + Gamma(X_1, V_1)`` with the total derivative
    ``D V_1 = X_3 + (d_l Gamma X_1^l)(X_1, X_1) + Gamma(X_2, X_1) + Gamma(X_1, X_2)``,
    and ``L = sum_m w_m g(V_m, V_m)`` with the weights of the functional.
Euler-Lagrange operator
    ``EL_i = sum_m (-d/dt)^m dL/dx_i^(m)``, the operator of
    :func:`sympy.calculus.euler.euler_equations`.  Done symbolically it is far
    too large (the cubic alone takes minutes and ~2.5e5 operations per
    component), so it is applied *exactly in arithmetic*: the partials
    ``dL/dX_m`` are forward-mode derivatives and the total derivatives
    ``(d/dt)^m`` are Taylor coefficients along the curve (truncated power
    series), both carried by :class:`TaylorJet`.  No step is approximate: the
    result is the EL expression evaluated at a jet, up to rounding.  The
    operator is checked against ``euler_equations`` itself on small
    Lagrangians of orders 2 and 3 (``tests/test_coordinates.py``).  The EL
    equation of order ``2k`` is affine in ``x^(2k)``; its evaluations at
    ``x^(2k) = 0, e_1, e_2, e_3`` give it, it is solved for ``x^(2k)``, and
    Newton steps on the (exactly affine) residual remove the rounding that
    the probed slope inherits from the large constant term.
Precision
    The coordinate jets of a trivialised state grow fast (``x^(6)`` ~ 1e5
    for ``|W_k|`` ~ 1) and the EL terms cancel heavily, so the default
    working precision is ``numpy.longdouble`` (x87 extended on x86-64 Linux,
    3 more digits than float64); ``"float64"`` and ``"mpmath"`` (reference,
    slow) are available, see :data:`PRECISIONS`.
Trivialised jets
    ``W_k = Omega^(k) = (R^T nabla^k_Rdot Rdot)^vee`` (:mod:`sasaki.layouts`)
    are computed along the coordinate curve either by the recursion
    ``W_0 = E(x) x'``, ``W_{k+1} = dW_k/dt + nabla^{so(3)}_{W_0} W_k`` with the
    body connection of the paper's section "Rigid Body Actuation"
    (:func:`nabla_so3`, written out here), or from the coordinate covariant
    derivative, ``W_k = E(x) (D_t^k x')``, ``(D_t V)^i = V'^i + Gamma^i_jk x'^j V^k``.
    Both are triangular (``W_k = E(x) x^(k+1) + lower``), so a trivialised
    state ``(R, W_0, .., W_n)`` is mapped to ``(x, .., x^(n+1))`` exactly
    (:func:`coordinate_jets`), and back (:func:`trivialised_jets`).

:func:`coordinate_top_derivative` returns ``x^(2k)`` as a function of the
lower coordinate jets; :func:`trivialised_top_derivative` composes it with
the jet maps into ``dW_n/dt`` at a trivialised state (``n = 2`` for cubics,
``4`` for quintics and ``min_command``), which ``tests/test_coordinates.py`` compares with the
engine's first-order systems.

SE(3)
    The same route on SE(3) (:mod:`.se3_chart`, :mod:`.se3_route`): the chart
    ``(psi, theta, phi, p)``, the body twist ``xi = A(q) q'`` with
    ``A = blockdiag(E(x), R(x)^T)``, the metric ``g = A^T I A`` of any SPD
    6x6 ``I``, its Christoffel symbols by the Koszul formula, the geodesic,
    cubic, cubic in tension, quintic and quintic in tension as
    ``L = sum_m w_m |D_t^m q'|^2``, their Euler-Lagrange equations in six
    coordinates, and the jet maps ``W_m = A(q) D_t^m q'``
    (:func:`~.se3_route.se3_rhs`: ``dW_k/dt`` at a state of ``se3_<name>``).

Modules: :mod:`.taylor` (Taylor-jet arithmetic, working precisions),
:mod:`.euler_chart` (the chart, metric and Christoffel symbols),
:mod:`.command` (the minimum-command Lagrangian),
:mod:`.jet_maps` (coordinate jets <-> ``W_k``), :mod:`.lagrangian` (the
Lagrangians, the Euler-Lagrange operator and the solved top jet),
:mod:`.se3_chart` and :mod:`.se3_route` (SE(3)).
"""
from .command import body_velocity_jets, command_jets, min_command_lagrangian
from .euler_chart import Chart, chart, euler_zyx, euler_zyx_angles
from .jet_maps import coordinate_jets, nabla_so3, trivialised_jets
from .lagrangian import (
    COORDINATE_FUNCTIONALS,
    CoordinateFunctional,
    coordinate_lagrangian,
    coordinate_top_derivative,
    covariant_jets,
    euler_lagrange,
    trivialised_top_derivative,
)
from .taylor import MODULE, PRECISIONS, TaylorJet

__all__ = [
    "COORDINATE_FUNCTIONALS",
    "TaylorJet",
    "MODULE",
    "CoordinateFunctional",
    "Chart",
    "chart",
    "euler_zyx",
    "euler_zyx_angles",
    "nabla_so3",
    "PRECISIONS",
    "covariant_jets",
    "trivialised_jets",
    "coordinate_jets",
    "coordinate_lagrangian",
    "euler_lagrange",
    "coordinate_top_derivative",
    "trivialised_top_derivative",
    "body_velocity_jets",
    "command_jets",
    "min_command_lagrangian",
]
