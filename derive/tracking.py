"""The closed-loop attitude tracking systems of the paper's "Rigid Body Actuation".

``tracking_system(name, nominal)`` builds, symbolically and with a general symmetric
``J``, the first-order system of the plant with first-order actuator
dynamics (paper, eq. ``effective_control_dynamics``)::

    Rdot = R hat(Omega),   J Omegadot = J Omega x Omega + tau,   C taudot + tau = K M,

under the actuator feedback of eq. ``control_design_M``::

    M = sat( (tau + C tau_d_dot - C k_tau e_tau) / K ),   e_tau = tau - tau_d,

with ``tau_d`` the geometric tracking torque of Lee, Leok and McClamroch
(2010) for the nominal ``(Rd, Omega_d)``, and ``sat`` the radial projection
onto the ball ``|M|_2 <= M_max``.  The nominal trajectory is integrated
alongside the plant with its own derived equations (:data:`NOMINAL_OF`), so
``Omega_d = W0``, ``Omega_d_dot`` and ``Omega_d_ddot`` are exact functions
of the state, and

* ``tau_d_dot`` is the exact Lie derivative of ``tau_d`` along the
  closed-loop vector field (chain rule on the state, never a difference
  quotient).  It does not depend on ``M``, because ``tau_d`` depends on
  ``tau`` only through ``Omegadot``, so there is no algebraic loop;
* ``u = J^-1 taudot + nabla_Omega (J^-1 tau)`` is the paper's proxy input of
  the triple integrator ``nabla^2_Rdot Rdot = R hat(u)``;
* ``L2`` integrates ``|u|_J^2`` and ``|M|_J^2``, so the cumulative weighted
  L2 norms come out of the integrator at its order, not from a quadrature of
  samples.

A model-error variant (``tracking_<nominal>_plant``, :data:`sasaki.layouts.PLANT_OF`)
gives the plant its own ``Jp``, ``C_p``, ``K_p`` and a disturbance torque
``d = d_c + a sin(w_d t)``, while the controller, the nominal and the norms
keep ``J``, ``C``, ``K``: the controller differentiates ``tau_d`` along its
model (``Omegadot = J^-1 (J Omega x Omega + tau)``, placeholder
``Omega_dot``), the plant moves with ``Omega_dot_p``.

State layout, parameters and output names: :mod:`sasaki.layouts`.
"""

from __future__ import annotations

import sympy as sp

from sasaki.layouts import LAYOUTS, NOMINAL_OF, OUTPUTS, PLANT_OF, ROTATIONS

from .first_order import FirstOrderSystem, param_symbols, state_symbols
from .so3 import Inertia, cross, hat, symbolic_inertia, vee

__all__ = ["tracking_system", "lee_torque", "saturate", "attitude_error", "closed_loop",
           "TrackingExprs"]


#: placeholders, each defined in terms of the state and earlier ones: vectors,
#: and the 3 x 3 ``Q = R^T R_d`` and its rate (see :class:`TrackingExprs`)
_PLACEHOLDERS = ("Omega_dot", "Q", "Q_dot", "Omega_d_dot", "Omega_d_ddot", "Omega_d_body",
                 "Omega_d_dot_body", "tau_d", "tau_d_dot", "M")
_MATRIX_PLACEHOLDERS = ("Q", "Q_dot")


def _lie_derivative(e: sp.Matrix, rates: list[tuple[sp.Matrix, sp.Matrix]]) -> sp.Matrix:
    """``sum_s (d e / d s) sdot`` over the entries ``s`` of each ``(symbols, rates)``."""
    pairs = [(s, v) for syms, vel in rates for s, v in zip(syms, vel)]
    return e.applyfunc(lambda x: sp.Add(*(sp.diff(x, s) * v for s, v in pairs)))


def lee_torque(
    inertia: Inertia,
    Q: sp.Matrix,
    Omega: sp.Matrix,
    Wb: sp.Matrix,
    Wdb: sp.Matrix,
    k_R: sp.Expr,
    k_Omega: sp.Expr,
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """``(tau_d, e_R, e_Omega)`` of Lee, Leok and McClamroch (2010), eq. (11)-(13),
    in ``Q = R^T R_d`` (so ``R_d^T R = Q^T``) and the nominal's velocity and
    acceleration in the body frame, ``Wb = Q Omega_d`` and ``Wdb = Q Omega_d_dot``.

    ``e_R = vee(Q^T - Q) / 2``, ``e_Omega = Omega - Wb`` and
    ``tau_d = -k_R e_R - k_Omega e_Omega + Omega x J Omega - J (hat(Omega) Wb - Wdb)``.
    """
    J = inertia.J
    e_R = attitude_error(Q)
    e_Omega = Omega - Wb
    tau_d = -k_R * e_R - k_Omega * e_Omega + cross(Omega, J * Omega) - J * (hat(Omega) * Wb - Wdb)
    return tau_d, e_R, e_Omega


def saturate(M: sp.Matrix, M_max: sp.Expr) -> sp.Matrix:
    """Radial projection of ``M`` onto ``|M|_2 <= M_max``.

    A ``Piecewise``, so that printers emit a branch and the exact Jacobian is
    the one of the active piece (the map is Lipschitz, not C^1, on the sphere).
    """
    norm = sp.sqrt((M.T * M)[0, 0])
    # M_max / max(M_max, |M|): every division is by a number >= M_max, and
    # norms are compared, not squares, so "no saturation" can be M_max =
    # DBL_MAX without an overflow in either branch (numpy evaluates both)
    return M * (M_max / sp.Piecewise((M_max, norm <= M_max), (norm, True)))


def attitude_error(Q: sp.Matrix) -> sp.Matrix:
    """Lee's attitude error ``e_R = vee(Q^T - Q) / 2`` of ``Q = R^T R_d``."""
    return vee(Q.T - Q) / 2


def _nominal_rhs(nominal: FirstOrderSystem, R: sp.Matrix, group_field: str = "R"
                 ) -> dict[str, sp.Matrix]:
    """The nominal's rhs of each vector field (its ``W`` jets), checked free of its
    group element ``R`` (the field ``group_field``)."""
    out = {}
    i = 0
    for field, size in nominal.layout:
        rows = sp.Matrix(nominal.rhs[i : i + size])
        i += size
        if field == group_field:
            continue
        if rows.free_symbols & set(R):
            raise AssertionError(
                f"nominal rhs of {field} depends on {group_field} (not left-invariant)")
        out[field] = rows
    return out


class TrackingExprs:
    """Every expression of one closed-loop system, in the state symbols.

    Attributes are column matrices in the state and the placeholder vectors
    ``Omega_dot``, ``Omega_d_dot``, ``Omega_d_ddot``, ``tau_d``,
    ``tau_d_dot`` and ``M`` (symbols ``i_<name>_<k>``, defined by
    :meth:`intermediates`): ``e_R``,
    ``e_Omega``, ``e_tau``, ``M_raw`` (before saturation), ``tau_dot``,
    ``u``; plus ``fields`` (state symbols per field),
    ``nominal_rhs`` (rhs of the nominal's ``W`` fields) and ``params``; all
    with the symbolic inertia of :func:`~.so3.symbolic_inertia`.
    """

    def __init__(self, name: str, nominal: FirstOrderSystem):
        inertia = symbolic_inertia()
        self.name, self.inertia = name, inertia
        layout = tuple(LAYOUTS[name])
        self.fields = f = state_symbols(layout)
        self.params = param_symbols(name, inertia)
        p = {q.name: q.symbols[0] for q in self.params if q.shape == ()}
        self.scalars = p

        if nominal.name != NOMINAL_OF[name]:
            raise ValueError(f"{name} tracks {NOMINAL_OF[name]}, not {nominal.name}")
        if nominal.params != param_symbols(NOMINAL_OF[name], inertia):
            raise AssertionError("the nominal's parameter symbols differ from the closed loop's")
        self.nominal_rhs = nominal_rhs = _nominal_rhs(nominal, f["R"])

        J, Jinv = inertia.J, inertia.Jinv
        R, Om, tau, Rd = f["R"], f["Omega"], f["tau"], f["Rd"]
        W0 = f["W0"]
        # Every quantity is built on placeholder vectors (Omegadot,
        # Omega_d_dot, Omega_d_ddot, tau_d, tau_d_dot, M), each defined once
        # (:meth:`intermediates`) and evaluated once by the generated code.
        # Substituting them instead would make trees whose size multiplies
        # with every chain-rule step (the cubic's closed loop took minutes to
        # CSE); the code generators differentiate through the definitions.
        ph = {k: sp.Matrix(sp.symbols(f"i_{k}_0:3", real=True)) for k in _PLACEHOLDERS}
        for k in _MATRIX_PLACEHOLDERS:
            ph[k] = sp.Matrix(3, 3, sp.symbols(f"i_{k}_0:9", real=True))
        self._ph = ph
        Q = ph["Q"]
        defs: dict[str, sp.Matrix] = {}
        defs["Omega_dot"] = Jinv * (cross(J * Om, Om) + tau)
        # tau_d reads R and Rd only through Q = R^T Rd, whose rate along the
        # flow is Q hat(W0) - hat(Omega) Q: differentiating in Q (and in Q W0,
        # Q Omega_d_dot below), not in the 18 entries of R and Rd, took the
        # cubic's closed-loop stage map from 2,166 to 1,254 operations
        defs["Q"] = R.T * Rd
        defs["Q_dot"] = Q * hat(W0) - hat(Om) * Q
        defs["Omega_d_dot"] = nominal_rhs["W0"]
        # Omega_d_ddot = d/dt Omega_d_dot along the nominal flow (it reads W0, W1)
        defs["Omega_d_ddot"] = _lie_derivative(
            nominal_rhs["W0"], [(f[k], nominal_rhs[k]) for k in ("W0", "W1")]
        )
        # the nominal's velocity and acceleration in the body frame, Q Omega_d and
        # Q Omega_d_dot, with their rates by the chain rule
        Wb, Wdb = ph["Omega_d_body"], ph["Omega_d_dot_body"]
        defs["Omega_d_body"] = Q * W0
        defs["Omega_d_dot_body"] = Q * ph["Omega_d_dot"]
        nominal_rates = [(Q, ph["Q_dot"]), (W0, ph["Omega_d_dot"]),
                         (ph["Omega_d_dot"], ph["Omega_d_ddot"])]
        tau_d, self.e_R, self.e_Omega = lee_torque(inertia, Q, Om, Wb, Wdb, p["k_R"], p["k_Omega"])
        defs["tau_d"] = tau_d
        # d tau_d / dt along the closed-loop flow, tau_d read as a function of
        # (Q, Omega, Q Omega_d, Q Omega_d_dot)
        defs["tau_d_dot"] = _lie_derivative(
            tau_d,
            [
                (Q, ph["Q_dot"]),
                (Om, ph["Omega_dot"]),
                (Wb, _lie_derivative(defs["Omega_d_body"], nominal_rates)),
                (Wdb, _lie_derivative(defs["Omega_d_dot_body"], nominal_rates)),
            ],
        )
        self.e_tau = tau - ph["tau_d"]
        C, K, k_tau = p["C"], p["K"], p["k_tau"]
        self.M_raw = (tau + C * ph["tau_d_dot"] - C * k_tau * self.e_tau) / K
        defs["M"] = saturate(self.M_raw, p["M_max"])
        self.tau_dot = (K * ph["M"] - tau) / C
        self.osc_rhs = None
        if name in PLANT_OF.values():
            self.tau_dot = self._plant(defs, ph, p, f)
        self.u = Jinv * self.tau_dot + inertia.nabla(Om, Jinv * tau)
        self._defs = defs
        for k in self._names:
            setattr(self, k, ph[k])

    @property
    def _names(self) -> tuple[str, ...]:
        return tuple(self._ph)

    def _plant(self, defs: dict, ph: dict, p: dict, f: dict) -> sp.Matrix:
        """The model-error plant: ``defs["Omega_dot_p"]`` and the oscillator's rhs
        (:attr:`osc_rhs`); returns the true actuator rate ``taudot``."""
        def sym(prefix: str) -> sp.Matrix:
            e = {ij: p[f"{prefix}_{ij}"] for ij in ("00", "01", "02", "11", "12", "22")}
            return sp.Matrix(3, 3, lambda i, j: e[f"{min(i, j)}{max(i, j)}"])

        Jp, Jpinv = sym("Jp"), sym("Jpinv")
        Om, tau = f["Omega"], f["tau"]
        s, c = f["osc"]
        d = sp.Matrix([p[f"d_{k}"] + p[f"a_{k}"] * s for k in "xyz"])
        ph["Omega_dot_p"] = sp.Matrix(sp.symbols("i_Omega_dot_p_0:3", real=True))
        defs["Omega_dot_p"] = Jpinv * (cross(Jp * Om, Om) + tau + d)
        self.osc_rhs = sp.Matrix([p["w_d"] * c, -p["w_d"] * s])
        return (p["K_p"] * ph["M"] - tau) / p["C_p"]

    def intermediates(self) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
        """Ordered ``(placeholder entry, definition)``: each definition reads the
        state and earlier placeholders only (see :attr:`FirstOrderSystem.intermediates`)."""
        return tuple(
            (s, e) for k in self._names for s, e in zip(self._ph[k], self._defs[k])
        )

    def outputs(self) -> dict[str, sp.Matrix]:
        """The derived outputs of :data:`sasaki.layouts.OUTPUTS`, by name."""
        by_name = {
            "eR": self.e_R,
            "eOmega": self.e_Omega,
            "etau": self.e_tau,
            "tau_d": self.tau_d,
            "tau_d_dot": self.tau_d_dot,
            "M": self.M,
            "M_raw": self.M_raw,
            "u": self.u,
        }
        return {k: by_name[k] for k, _ in OUTPUTS[self.name]}

    def vector_rhs(self) -> dict[str, sp.Matrix]:
        """The rhs of every vector field (in the state and the placeholders)."""
        J = self.inertia.J
        L2 = sp.Matrix([(self.u.T * J * self.u)[0, 0], (self.M.T * J * self.M)[0, 0]])
        out = {"Omega": self.Omega_dot, "tau": self.tau_dot, "L2": L2, **self.nominal_rhs}
        if self.osc_rhs is not None:  # the plant moves with its own inertia and disturbance
            out.update(Omega=self.Omega_dot_p, osc=self.osc_rhs)
        return out


def tracking_system(name: str, nominal: FirstOrderSystem) -> FirstOrderSystem:
    """The generated closed-loop system ``name`` with symbolic ``J``.

    ``nominal`` is the first-order system of the nominal trajectory
    (``NOMINAL_OF[name]``, symbolic ``J``), integrated alongside the plant.
    """
    x = TrackingExprs(name, nominal)
    return closed_loop(
        x, nominal, hat, n_mat=9,
        doc=(
            "closed-loop attitude tracking with first-order actuator dynamics, "
            "Lee-Leok-McClamroch torque and saturated actuator feedback, "
            f"nominal {NOMINAL_OF[name]}"
        ),
    )


def closed_loop(x, nominal: FirstOrderSystem, hat_map, n_mat: int, doc: str,
                source: str = "sasaki.derive.tracking", group: str = "SO3",
                jacobian: str | None = None) -> FirstOrderSystem:
    """The :class:`FirstOrderSystem` of the closed-loop expressions ``x``.

    ``x`` has ``name``, ``fields``, ``params``, :meth:`vector_rhs`, :meth:`outputs`
    and :meth:`intermediates` (:class:`TrackingExprs`, or the SE(3) loop's of
    :mod:`sasaki.derive.lie.tracking`); each group field (``n_mat`` entries, of
    :data:`sasaki.layouts.ROTATIONS`) moves as ``g hat_map(velocity)``.
    ``jacobian`` is the codegen's ``extra["named_jacobian"]`` (default: the
    nominal's, :func:`sasaki.derive.codegen.core.jacobian_named` if it has one).
    """
    name = x.name
    f = x.fields
    vec = x.vector_rhs()
    velocity = dict(ROTATIONS[name])
    rhs: list[sp.Expr] = []
    for field, size in LAYOUTS[name]:
        if size == n_mat and field in velocity:
            rhs.extend(list(f[field] * hat_map(f[velocity[field]])))
        else:
            rhs.extend(list(vec[field]))
    state = tuple(s for field, _ in LAYOUTS[name] for s in f[field])
    outs = x.outputs()
    return FirstOrderSystem(
        name=name,
        layout=tuple(LAYOUTS[name]),
        state=state,
        params=x.params,
        rhs=tuple(rhs),
        rotations=tuple((r, tuple(f[v])) for r, v in ROTATIONS[name]),
        label="eq. effective_control_dynamics with eq. control_design_M",
        doc=doc,
        extra={
            "source": source,
            # the nominal's own intermediates (min_command's chain) come first
            "intermediates": tuple(nominal.intermediates) + x.intermediates(),
            **({"named_jacobian": jacobian or True}
               if jacobian or nominal.extra.get("named_jacobian") else {}),
            "outputs": tuple((k, tuple(outs[k])) for k, _ in OUTPUTS[name]),
        },
        group=group,
    )
