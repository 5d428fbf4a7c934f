"""The closed-loop tracking systems on SE(3): plant, actuators, geometric tracking law.

``se3_tracking_system(name, nominal)`` builds, with a general symmetric metric
``I`` (6 x 6, :func:`~.metric.symbolic_metric`), the first-order system of a
fully actuated rigid body with first-order actuators, the true plant's own
metric ``Ip``, actuator ``C_p``, ``K_p`` and a constant disturbance wrench ``d``
(torque then force, body frame)::

    g' = g hat(xi),   Ip xi' = ad_xi^T Ip xi + w + d,   C_p w' + w = K_p M,

twists ``xi = (omega, v)`` in the body frame (:mod:`.instances`), under the
actuator feedback of the SO(3) loop (:mod:`sasaki.derive.tracking`), which
knows only the model ``I``, ``C``, ``K`` (``Ip = I``, ``C_p = C``, ``K_p = K``,
``d = 0`` is the loop without model error)::

    M = sat( (w + C w_d_dot - C k_tau e_w) / K ),   e_w = w - w_d,

with ``w_d`` the geometric tracking law of Bullo and Murray (1999, "Tracking
for fully actuated mechanical systems: a geometric framework", Automatica 35)
on the configuration error ``h = g^-1 g_d`` (rotation block ``Q = R^T R_d``,
translation ``q = R^T (p_d - p)``)::

    xi_d^b = Ad_h xi_d,   e_xi = xi - xi_d^b,
    w_d = -K_g e_g - K_xi e_xi - ad_xi^T I xi + I (Ad_h xi_d_dot - [xi, xi_d^b]),

``e_g = (e_R, e_p)``, Lee's attitude error ``e_R = vee(Q^T - Q) / 2`` (so on
rotations alone this is the SO(3) loop's ``lee_torque``) and the position
error in the body frame ``e_p = R^T (p - p_d) = -q``; ``K_g = diag(k_R, k_p)``,
``K_xi = diag(k_Omega, k_v)`` (3 each).  Since ``d/dt Ad_h xi_d = Ad_h xi_d_dot
- [xi, xi_d^b]``, ``w = w_d`` gives ``I e_xi' = -K_g e_g - K_xi e_xi``, and with
``e_p' = e_xi,v - e_omega x e_p`` the function ``V = 1/2 e_xi^T I e_xi + k_p/2
|e_p|^2 + k_R (3 - tr Q) / 2`` has ``V' = -e_xi^T K_xi e_xi``.

The nominal ``(g_d, W0..Wk)`` is integrated alongside (``xi_d = W0``, its
generated system :data:`sasaki.layouts.GROUP_NOMINAL_OF`), so ``xi_d_dot`` and
``xi_d_ddot`` are exact functions of the state; ``w_d_dot`` is the exact Lie
derivative of ``w_d`` along the closed loop as the controller models it
(``I xi' = ad_xi^T I xi + w``: :func:`~sasaki.derive.tracking._lie_derivative`, as
SO(3)'s model-error variant does); ``u = I^-1 w' + nabla_xi (I^-1 w)`` with the
plant's true ``w'``, and ``L2`` integrates ``|u|_I^2`` and ``|M|_I^2`` (the model's
metric, as on SO(3)).  The minimum-command nominal (``se3_min_command``) has
intermediates of its own, which come first.  Every product ``I b``, bracket and
``Ad_h`` is a named intermediate, so the expressions stay structured.
"""

from __future__ import annotations

import sympy as sp

from sasaki.layouts import GROUP_NOMINAL_OF, LAYOUTS, OUTPUTS, PARAMS, SIGNED_PARAMS

from ..first_order import FirstOrderSystem, Param
from ..functionals import eps_symbols
from ..so3 import cross
from ..tracking import _lie_derivative, attitude_error, closed_loop, saturate
from .instances import se3
from .metric import symbolic_metric

__all__ = ["SE3TrackingExprs", "se3_tracking_system", "se3_adjoint", "se3_inverse"]


def se3_inverse(g: sp.Matrix) -> sp.Matrix:
    """``g^-1 = [[R^T, -R^T p], [0, 1]]`` of ``g = [[R, p], [0, 1]]`` (no determinant)."""
    R, p = g[:3, :3], g[:3, 3]
    out = sp.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T * p
    return out


def se3_adjoint(h: sp.Matrix, xi: sp.Matrix) -> sp.Matrix:
    """``Ad_h xi = (Q omega, Q v + q x Q omega)`` for ``h = [[Q, q], [0, 1]]``."""
    Q, q = h[:3, :3], h[:3, 3]
    w = Q * xi[:3, 0]
    return sp.Matrix.vstack(w, Q * xi[3:, 0] + cross(q, w))


def _fields(name: str) -> dict[str, sp.Matrix]:
    """State symbols: the 16-entry group fields as 4 x 4 matrices, vectors as columns."""
    out = {}
    for f, size in LAYOUTS[name]:
        syms = sp.symbols(f"{f}_0:{size}", real=True)
        out[f] = sp.Matrix(4, 4, syms) if size == 16 else sp.Matrix(syms)
    return out


def _params(name: str, I: sp.Matrix, Iinv: sp.Matrix,  # noqa: E741
            plant: dict[str, sp.Symbol]) -> tuple[Param, ...]:
    """The loop's parameters: ``I``, ``Iinv`` as matrices, the plant's metric entries
    (``plant``: name -> symbol of :func:`~.metric.symbolic_metric`) as scalars."""
    out = []
    for p, shape in PARAMS[name]:
        if p in ("I", "Iinv"):
            syms = tuple(I if p == "I" else Iinv)
        elif p in eps_symbols:
            syms = (eps_symbols[p],)
        elif p in plant:
            syms = (plant[p],)
        elif p in SIGNED_PARAMS:  # the disturbance wrench
            syms = (sp.Symbol(p, real=True),)
        else:
            syms = (sp.Symbol(p, positive=True),)
        out.append(Param(p, tuple(shape), syms))
    return tuple(out)


def _top_rows(M: sp.Matrix) -> sp.Matrix:
    """The 12 entries of the top 3 rows of a 4 x 4 matrix (the bottom row is ``0 0 0 1``)."""
    return sp.Matrix(list(M[:3, :]))


class SE3TrackingExprs:
    """Every expression of one SE(3) closed loop, in the state and placeholders.

    Placeholders (symbols ``i_<name>_<k>``, :meth:`intermediates`, each reading
    the state and earlier ones): ``Ixi = I xi`` and its rate, ``xi_dot``, ``h`` and
    ``h_dot`` (the top 12 entries of ``g^-1 g_d`` and of its rate), ``IW0``,
    ``xi_d_dot``, ``I xi_d_dot``, ``xi_d_ddot``, ``xi_d_body = Ad_h xi_d``,
    ``xi_d_dot_body = Ad_h xi_d_dot`` and their rates, ``a_d = Ad_h xi_d_dot - [xi,
    xi_d_body]`` and its rate, ``w_d``, ``w_d_dot``, ``M_raw``, ``M``, ``w_dot`` (the
    plant's actuator), ``Ipxi = Ip xi``, ``xi_dot_p`` (the plant's twist rate),
    ``Iinv_w = I^-1 w``, ``u``.
    """

    def __init__(self, name: str, nominal: FirstOrderSystem):
        from ..tracking import _nominal_rhs

        if nominal.name != GROUP_NOMINAL_OF[name]:
            raise ValueError(f"{name} tracks {GROUP_NOMINAL_OF[name]}, not {nominal.name}")
        self.name = name
        self.algebra = al = se3()
        metric = symbolic_metric(6, "I")
        I, Iinv = sp.Matrix(metric.I), sp.Matrix(metric.Iinv)  # noqa: E741
        self.I = I
        self.fields = f = _fields(name)
        plant = symbolic_metric(6, "Ip")
        Ip, Ipinv = sp.Matrix(plant.I), sp.Matrix(plant.Iinv)
        self.params = _params(name, I, Iinv, {str(s): s for s in (*Ip, *Ipinv)})
        if tuple(nominal.params) != self.params[: len(nominal.params)]:
            raise AssertionError("the nominal's parameter symbols differ from the closed loop's")
        p = {q.name: q.symbols[0] for q in self.params if q.shape == ()}
        self.nominal_rhs = nrhs = _nominal_rhs(nominal, list(nominal.state[:16]), "g")
        self._defs: dict[str, sp.Matrix] = {}
        self._ph: dict[str, sp.Matrix] = {}
        g, xi, w, gd, W0 = f["g"], f["xi"], f["w"], f["gd"], f["W0"]
        ad, br = al.ad, al.bracket
        # I b products are named once; where I^-1 I b appears it is written b
        # (I and Iinv are passed as inverses, as J and Jinv are on SO(3))
        Ixi = self._vec("Ixi", I * xi)
        # I xi' = ad_xi^T I xi + w: the model's, which the controller differentiates along
        Ixi_dot = self._vec("Ixi_dot", ad(xi).T * Ixi + w)
        xi_dot = self._vec("xi_dot", Iinv * Ixi_dot)
        h = self._mat("h", se3_inverse(g) * gd)
        h_dot = self._mat("h_dot", h * al.hat(W0) - al.hat(xi) * h)
        # xi_d' = W1 - nabla_W0 W0 = W1 + I^-1 ad_W0^T I W0 (the nominal's, checked below)
        IW0 = self._vec("IW0", I * W0)
        adIW0 = self._vec("adIW0", ad(W0).T * IW0)
        xd1 = self._vec("xi_d_dot", f["W1"] + Iinv * adIW0)
        _check_equal(nominal, nrhs["W0"], xd1, self)
        Ixd1 = self._vec("Ixi_d_dot", I * f["W1"] + adIW0)
        # d/dt (I^-1 ad_W0^T I W0) = I^-1 (ad_{W0'}^T I W0 + ad_W0^T I W0')
        inner = self._vec("adIW0_dot", ad(xd1).T * IW0 + ad(W0).T * Ixd1)
        xd2 = self._vec("xi_d_ddot", nrhs["W1"] + Iinv * inner)
        h_rate = (sp.Matrix(list(h[:3, :])), sp.Matrix(list(h_dot[:3, :])))
        Wb = self._vec("xi_d_body", se3_adjoint(h, W0))
        Wdb = self._vec("xi_d_dot_body", se3_adjoint(h, xd1))
        Wb_dot = self._vec("xi_d_body_dot",
                           _lie_derivative(se3_adjoint(h, W0), [h_rate, (W0, xd1)]))
        Wdb_dot = self._vec("xi_d_dot_body_dot",
                            _lie_derivative(se3_adjoint(h, xd1), [h_rate, (xd1, xd2)]))
        # the body-frame acceleration of the reference, Ad_h xi_d_dot - [xi, xi_d^b]
        a_d = self._vec("a_d", Wdb - br(xi, Wb))
        a_d_dot = self._vec("a_d_dot", Wdb_dot - br(xi_dot, Wb) - br(xi, Wb_dot))
        self.e_g = sp.Matrix.vstack(attitude_error(h[:3, :3]), -h[:3, 3])
        self.e_xi = xi - Wb
        Kg = sp.diag(*([p["k_R"]] * 3 + [p["k_p"]] * 3))
        Kxi = sp.diag(*([p["k_Omega"]] * 3 + [p["k_v"]] * 3))
        w_d = -Kg * self.e_g - Kxi * self.e_xi - ad(xi).T * Ixi + I * a_d
        self.w_d = self._vec("w_d", w_d)
        # d w_d / dt along the closed-loop flow, w_d read as a function of
        # (h, xi, I xi, Ad_h xi_d, the reference's body acceleration)
        self.w_d_dot = self._vec("w_d_dot", _lie_derivative(
            w_d, [h_rate, (xi, xi_dot), (Ixi, Ixi_dot), (Wb, Wb_dot), (a_d, a_d_dot)]))
        self.e_w = w - self.w_d
        C, K, k_tau = p["C"], p["K"], p["k_tau"]
        self.M_raw = self._vec("M_raw", (w + C * self.w_d_dot - C * k_tau * self.e_w) / K)
        self.M = self._vec("M", saturate(self.M_raw, p["M_max"]))
        # the true plant: its own actuator, metric and a constant disturbance wrench d
        self.w_dot = self._vec("w_dot", (p["K_p"] * self.M - w) / p["C_p"])
        d = sp.Matrix([p[f"d_{k}"] for k in range(6)])
        Ipxi = self._vec("Ipxi", Ip * xi)
        self.xi_dot_p = self._vec("xi_dot_p", Ipinv * (ad(xi).T * Ipxi + w + d))
        # u = I^-1 w' + nabla_xi b, b = I^-1 w: nabla_xi b = ([xi, b] - I^-1 (ad_xi^T I b
        # + ad_b^T I xi)) / 2 with I b = w, so one I^-1 product for all of u
        b = self._vec("Iinv_w", Iinv * w)
        inner = self._vec("Iu", self.w_dot - (ad(xi).T * w + ad(b).T * Ixi) / 2)
        self.u = self._vec("u", Iinv * inner + br(xi, b) / 2)

    def _vec(self, key: str, expr: sp.Matrix) -> sp.Matrix:
        syms = sp.Matrix(sp.symbols(f"i_{key}_0:{len(expr)}", real=True))
        self._ph[key], self._defs[key] = syms, sp.Matrix(expr)
        return syms

    def _mat(self, key: str, M: sp.Matrix) -> sp.Matrix:
        """A 4 x 4 placeholder: its top 12 entries named, the bottom row ``0 0 0 1``."""
        top = self._vec(key, _top_rows(M))
        return sp.Matrix.vstack(sp.Matrix(3, 4, list(top)), sp.Matrix([[0, 0, 0, 1]]))

    def intermediates(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        """Ordered ``(placeholder entry, definition)``."""
        return tuple((s, e) for k in self._ph for s, e in zip(self._ph[k], self._defs[k]))

    def outputs(self) -> dict[str, sp.Matrix]:
        """The derived outputs of :data:`sasaki.layouts.OUTPUTS`, by name."""
        by_name = {"eg": self.e_g, "exi": self.e_xi, "ew": self.e_w, "w_d": self.w_d,
                   "w_d_dot": self.w_d_dot, "M": self.M, "M_raw": self.M_raw, "u": self.u}
        return {k: by_name[k] for k, _ in OUTPUTS[self.name]}

    def vector_rhs(self) -> dict[str, sp.Matrix]:
        """The rhs of every vector field (in the state and the placeholders)."""
        I, u, M = self.I, self.u, self.M  # noqa: E741
        L2 = sp.Matrix([(u.T * I * u)[0, 0], (M.T * I * M)[0, 0]])
        return {"xi": self.xi_dot_p, "w": self.w_dot, "L2": L2, **self.nominal_rhs}


def _check_equal(nominal: FirstOrderSystem, theirs: sp.Matrix, mine: sp.Matrix,
                 x: SE3TrackingExprs) -> None:
    """Raise unless the nominal's rhs of ``W0`` (through its intermediates) is
    ``mine`` (through the placeholders defined so far), exactly."""
    def expand(e, defs):
        for s, d in reversed(defs):
            e = e.xreplace({s: d})
        return sp.expand(e)

    ours = x.intermediates()
    diff = [expand(a, nominal.intermediates) - expand(b, ours) for a, b in zip(theirs, mine)]
    if any(sp.expand(d) != 0 for d in diff):
        raise AssertionError(f"{nominal.name}: its W0 rhs is not W1 - nabla_W0 W0")


def se3_tracking_system(name: str, nominal: FirstOrderSystem) -> FirstOrderSystem:
    """The generated SE(3) closed loop ``name`` (:data:`sasaki.layouts.GROUP_NOMINAL_OF`)
    with symbolic ``I``; ``nominal`` is its nominal's system (symbolic ``I``)."""
    x = SE3TrackingExprs(name, nominal)
    return closed_loop(
        x, nominal, x.algebra.hat, n_mat=16, source="sasaki.derive.lie.tracking", group="SE3",
        # the wrench's deep chain reads nearly all 64 entries and reaches only
        # the rows of w and L2: adjoints cost those 8 rows, forward the 64 entries
        jacobian="reverse",
        doc=("closed-loop pose tracking on SE(3) with first-order actuator dynamics, "
             "the Bullo-Murray geometric tracking wrench (Lee's attitude error) and "
             "saturated actuator feedback, the plant with its own metric, actuator and "
             f"constant disturbance wrench, nominal {GROUP_NOMINAL_OF[name]}"),
    )
