"""State layouts and parameter signatures of every first-order system.

This module is the single definition of the layouts; the derivation
(``sasaki.derive``), the code generators, the generated code and the runtime
all read them from here.  It depends on nothing but the standard library, so
the runtime can import it without sympy.

Conventions (defined once here, cited everywhere else)
-------------------------------------------------------
hat map
    ``hat([x, y, z]) = [[0, -z, y], [z, 0, -x], [-y, x, 0]]`` (the paper's
    display after the Sasaki metric on TSO(3)); ``vee`` is its inverse.
left trivialisation
    A vector ``V`` at ``R`` in SO(3) is stored by its body components
    ``v = (R^T V)^vee``.  So ``Omega = (R^T Rdot)^vee``, ``eta = (R^T v)^vee``.
metric
    The left-invariant metric of a symmetric positive-definite inertia ``J``:
    ``<a, b>_J = a^T J b``; ``J = I`` is the bi-invariant case.
jets
    ``W_k = Omega^(k) = (R^T nabla^k_Rdot Rdot)^vee`` for ``k = 0..4`` (paper,
    definition before eq. ``quintics_in_tension_left-invariant``), so
    ``W0 = Omega`` and ``W_{k+1} = dW_k/dt + nabla_{W0} W_k``.
TSO(3) variables
    ``eta = (R^T v)^vee`` and ``Lambda = (R^T nabla_Rdot v)^vee`` (paper,
    section "The Geometry of the Tangent Bundle").
T^(2)SO(3) variables
    With ``F_{1,1}(Gamma) = (q, v, y)``: ``eta = (R^T v)^vee`` and
    ``zeta = (R^T y)^vee``, i.e. ``y = R zeta^``.  The paper's text writes
    ``y = 1/2 R zeta^``; the paper check (``generated/paper_check.md``)
    shows that the printed T^(2)SO(3) geodesic system follows ``y = R zeta^``,
    so that is the identification used throughout.  Then
    ``Lambda = (R^T K_1(Gamma'))^vee = D_t eta`` and
    ``Upsilon = (R^T K_2(Gamma'))^vee = D_t zeta + 1/2 R(eta, Omega) eta``.
storage
    ``R`` is stored as its 9 entries in row-major order, each other field as
    a 3-vector, concatenated in the order listed below.
tracking (closed loop of the paper's section "Rigid Body Actuation")
    ``R``, ``Omega``, ``tau``: the plant's attitude, body angular velocity
    and actuator torque (``Rdot = R hat(Omega)``, ``J Omegadot = J Omega x
    Omega + tau``, ``C taudot + tau = K M``); ``L2 = (int |u|_J^2, int
    |M|_J^2)``, the running integrals of the squared J-norms of the proxy
    input and the actuator command; ``Rd`` and ``W0..Wk``: the nominal
    trajectory (``Omega_d = W0``), integrated alongside the plant.  The
    derived outputs (:data:`OUTPUTS`) are the Lee-Leok-McClamroch errors
    ``eR = 1/2 (Rd^T R - R^T Rd)^vee``, ``eOmega = Omega - R^T Rd Omega_d``,
    ``etau = tau - tau_d``, the desired torque ``tau_d`` and its exact time
    derivative ``tau_d_dot`` along the closed-loop flow, the (saturated)
    actuator command ``M``, the command before saturation ``M_raw`` (its
    norm crossing ``M_max`` is the switching event) and the proxy input
    ``u = J^-1 taudot + nabla_Omega (J^-1 tau)``.
group systems (``se3_<family>``, ``se2_<family>``, :data:`GROUP_OF`)
    The same jets on another matrix Lie group G with a left-invariant
    metric ``<a, b>_I = a^T I b`` (``I`` symmetric positive definite,
    d x d): ``g`` is the group element's matrix (row-major, ``n_mat``
    entries, :data:`GROUP_SIZES`), ``g' = g hat(W0)``, and ``W0..Wk`` are
    d-vectors in the basis of ``sasaki.derive.lie.instances`` (body frame;
    SE(3): twists ``(omega, v)``, rotation first; SE(2): ``(omega, v_x,
    v_y)``), ``W_{k+1} = dW_k/dt + nabla_{W0} W_k`` with the connection of
    ``I``.  The families are those of SO(3), plus ``geodesic`` (critical
    points of ``1/2 int |W0|_I^2``: ``W0' = -nabla_{W0} W0``, the
    Euler-Poincare equation).  Parameters ``I`` and ``Iinv`` (both passed,
    as ``J`` and ``Jinv`` are), then the tensions.
tracking on SE(3) (``se3_tracking_<nominal>``, :data:`GROUP_NOMINAL_OF`)
    The closed loop of the same actuator on SE(3): ``g``, ``xi``, ``w``: the
    plant's pose, body twist and actuator wrench (``g' = g hat(xi)``,
    ``Ip xi' = ad_xi^T Ip xi + w + d``, ``C_p w' + w = K_p M``: the true plant's
    own metric, actuator and constant disturbance wrench, :data:`SE3_PLANT_PARAMS`,
    while the controller assumes ``I``, ``C``, ``K``, ``d = 0``); ``L2 = (int |u|_I^2,
    int |M|_I^2)``; ``gd`` and ``W0..Wk``: the nominal (``xi_d = W0``; for
    ``se3_min_command`` its ``W0..W4``).
    Outputs: ``eg = (e_R, e_p)`` on ``h = g^-1 gd`` (``e_R = vee(Q^T - Q) / 2``
    with ``Q`` the rotation block of ``h``, ``e_p = R^T (p - p_d)``), ``exi = xi
    - Ad_h xi_d``, ``ew = w - w_d``, the desired wrench ``w_d`` and its exact
    derivative ``w_d_dot``, ``M``, ``M_raw`` and ``u = I^-1 w' + nabla_xi (I^-1 w)``.
tracking with model error (``tracking_<nominal>_plant``, :data:`PLANT_OF`)
    The same closed loop, but the plant has its own inertia ``Jp`` (passed
    as its 6 entries ``Jp_ij``, ``i <= j``, and its inverse's ``Jpinv_ij``),
    actuator ``C_p``, ``K_p`` and a disturbance torque
    ``d(t) = (d_x, d_y, d_z) + (a_x, a_y, a_z) sin(w_d t)``:
    ``Jp Omegadot = Jp Omega x Omega + tau + d``, ``C_p taudot + tau = K_p M``.
    The controller, the nominal and every norm keep ``J``, ``C``, ``K``: the
    controller's ``tau_d_dot`` uses its model's ``Omegadot = J^-1 (J Omega x
    Omega + tau)``.  The extra field ``osc = (sin w_d t, cos w_d t)`` (starts
    at ``(0, 1)``) carries the disturbance's phase, so the system stays
    autonomous.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "Layout",
    "LAYOUTS",
    "PARAMS",
    "VELOCITY_FIELD",
    "ROTATIONS",
    "OUTPUTS",
    "NOMINAL_OF",
    "PLANT_OF",
    "PLANT_PARAMS",
    "SE3_PLANT_PARAMS",
    "SIGNED_PARAMS",
    "SYSTEM_NAMES",
    "VARIATIONAL_SYSTEMS",
    "TRACKING_SYSTEMS",
    "GROUP_OF",
    "GROUP_SIZES",
    "GROUP_SYSTEMS",
    "GROUP_COMMAND_SYSTEMS",
    "GROUP_FAMILIES",
    "GROUP_NOMINAL_OF",
    "GROUP_TRACKING_SYSTEMS",
    "group_layout",
    "group_params",
    "layout",
    "slices",
    "state_size",
]

#: field name -> size, in storage order, for every system.
LAYOUTS: Mapping[str, tuple[tuple[str, int], ...]] = {
    "sasaki_tso3": (("R", 9), ("eta", 3), ("Omega", 3), ("Lambda", 3)),
    "sasaki_t2so3": (
        ("R", 9),
        ("eta", 3),
        ("zeta", 3),
        ("Omega", 3),
        ("Lambda", 3),
        ("Upsilon", 3),
    ),
    "cubic": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3)),
    "cubic_tension": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3)),
    "quintic": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3), ("W3", 3), ("W4", 3)),
    "quintic_tension": (
        ("R", 9),
        ("W0", 3),
        ("W1", 3),
        ("W2", 3),
        ("W3", 3),
        ("W4", 3),
    ),
    "min_command": (("R", 9), ("W0", 3), ("W1", 3), ("W2", 3), ("W3", 3), ("W4", 3)),
}


#: The nominal (variational) system whose trajectory each tracking system
#: follows; its fields ``W0..Wk`` are the tracking system's, its ``R`` is ``Rd``.
NOMINAL_OF: Mapping[str, str] = {
    "tracking_cubic": "cubic",
    "tracking_quintic_tension": "quintic_tension",
    "tracking_min_command": "min_command",
}

#: The model-error variant of each tracking system (see "tracking with model
#: error" above): tracking system -> its variant with a plant of its own.
PLANT_OF: Mapping[str, str] = {t: f"{t}_plant" for t in NOMINAL_OF}
NOMINAL_OF = {**NOMINAL_OF, **{v: NOMINAL_OF[t] for t, v in PLANT_OF.items()}}

#: actuator C, K; gains k_R, k_Omega, k_tau; saturation radius M_max of |M|_2
_TRACKING = (
    ("C", ()),
    ("K", ()),
    ("k_R", ()),
    ("k_Omega", ()),
    ("k_tau", ()),
    ("M_max", ()),
)
#: the closed loop's own fields (see "tracking" above), then the nominal's W0..Wk
_PLANT = (("R", 9), ("Omega", 3), ("tau", 3), ("L2", 2), ("Rd", 9))
LAYOUTS = {
    **LAYOUTS,
    **{t: _PLANT + tuple(f for f in LAYOUTS[n] if f[0] != "R") for t, n in NOMINAL_OF.items()
       if t not in PLANT_OF.values()},
}
LAYOUTS = {**LAYOUTS, **{v: LAYOUTS[t] + (("osc", 2),) for t, v in PLANT_OF.items()}}

#: Runtime parameters of every system: name -> shape.  ``J`` and its inverse
#: ``Jinv`` are both passed, so the generated code never inverts a matrix.
_INERTIA = (("J", (3, 3)), ("Jinv", (3, 3)))
PARAMS: Mapping[str, tuple[tuple[str, tuple[int, ...]], ...]] = {
    "sasaki_tso3": _INERTIA,
    "sasaki_t2so3": _INERTIA,
    "cubic": _INERTIA,
    "cubic_tension": _INERTIA + (("eps", ()),),
    "quintic": _INERTIA,
    "quintic_tension": _INERTIA + (("eps1", ()), ("eps2", ())),
    # the actuator's time constant; its gain K only scales the cost (see
    # sasaki.derive.functionals, min_command)
    "min_command": _INERTIA + (("C", ()),),
}
# a parameter the nominal already has (min_command's C: the same actuator) is not repeated
PARAMS = {
    **PARAMS,
    **{
        t: PARAMS[n] + tuple(p for p in _TRACKING if p[0] not in dict(PARAMS[n]))
        for t, n in NOMINAL_OF.items()
    },
}

#: The plant's own parameters in the model-error variants (all scalars, so the
#: generated C keeps its J, Jinv + scalars signature): inertia entries
#: ``Jp_ij`` and ``Jpinv_ij`` (i <= j), actuator ``C_p``, ``K_p``, constant
#: disturbance ``d_*`` (N m), sinusoid amplitude ``a_*`` (N m) and angular
#: frequency ``w_d`` (rad/s).
_SYM = ("00", "01", "02", "11", "12", "22")
PLANT_PARAMS: tuple[str, ...] = (
    *(f"Jp_{ij}" for ij in _SYM), *(f"Jpinv_{ij}" for ij in _SYM), "C_p", "K_p",
    "d_x", "d_y", "d_z", "a_x", "a_y", "a_z", "w_d",
)
PARAMS = {**PARAMS, **{v: PARAMS[t] + tuple((p, ()) for p in PLANT_PARAMS)
                       for t, v in PLANT_OF.items()}}
#: Scalar parameters that may be negative (every other scalar is >= 0).
SIGNED_PARAMS: frozenset[str] = frozenset(
    [f"Jp_{ij}" for ij in ("01", "02", "12")] + [f"Jpinv_{ij}" for ij in ("01", "02", "12")]
    + ["d_x", "d_y", "d_z", "a_x", "a_y", "a_z"]
)

#: The field that is the body angular velocity, Rdot = R hat(field), of the
#: variational systems (one rotation each).
VELOCITY_FIELD: Mapping[str, str] = {
    "sasaki_tso3": "Omega",
    "sasaki_t2so3": "Omega",
    "cubic": "W0",
    "cubic_tension": "W0",
    "quintic": "W0",
    "quintic_tension": "W0",
    "min_command": "W0",
}

#: Every rotation field of every system with the field that is its body
#: angular velocity: ``Rdot = R hat(velocity)``.
ROTATIONS: Mapping[str, tuple[tuple[str, str], ...]] = {
    **{name: (("R", v),) for name, v in VELOCITY_FIELD.items()},
    **{t: (("R", "Omega"), ("Rd", "W0")) for t in NOMINAL_OF},
}

#: Derived output vectors of the tracking systems (see "tracking" above), in
#: storage order: name -> size.
_TRACKING_OUTPUTS = (
    ("eR", 3),
    ("eOmega", 3),
    ("etau", 3),
    ("tau_d", 3),
    ("tau_d_dot", 3),
    ("M", 3),
    ("M_raw", 3),
    ("u", 3),
)
OUTPUTS: Mapping[str, tuple[tuple[str, int], ...]] = {t: _TRACKING_OUTPUTS for t in NOMINAL_OF}

#: The sizes of each configuration group: name -> (dim of the algebra d, entries
#: n_mat of an element's matrix).
GROUP_SIZES: Mapping[str, tuple[int, int]] = {"SO3": (3, 9), "SE3": (6, 16), "SE2": (3, 9)}
#: The families of the group systems: family -> highest stored jet k (W0..Wk)
#: and its tension parameters.
GROUP_FAMILIES: Mapping[str, tuple[int, tuple[str, ...]]] = {
    "geodesic": (0, ()),
    "cubic": (2, ()),
    "cubic_tension": (2, ("eps",)),
    "quintic": (4, ()),
    "quintic_tension": (4, ("eps1", "eps2")),
}
_GROUP_PREFIX = {"SE3": "se3", "SE2": "se2"}
#: The variational systems on the groups other than SO(3), in order:
#: ``se3_geodesic``, ``se3_cubic``, ..., ``se2_quintic_tension``.
GROUP_SYSTEMS: tuple[str, ...] = tuple(
    f"{pre}_{fam}" for pre in _GROUP_PREFIX.values() for fam in GROUP_FAMILIES
)


def group_layout(family: str, dim: int, n_mat: int) -> tuple[tuple[str, int], ...]:
    """The state layout of ``family`` (:data:`GROUP_FAMILIES`) on a group of algebra
    dimension ``dim`` whose elements have ``n_mat`` matrix entries: ``g``, ``W0..Wk``."""
    k = GROUP_FAMILIES[family][0]
    return (("g", n_mat),) + tuple((f"W{j}", dim) for j in range(k + 1))


def group_params(family: str, dim: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The parameters of ``family`` on a group of algebra dimension ``dim``: ``I``,
    ``Iinv`` (``(dim, dim)``), then the family's tensions."""
    return ((("I", (dim, dim)), ("Iinv", (dim, dim)))
            + tuple((e, ()) for e in GROUP_FAMILIES[family][1]))


for _g, _pre in _GROUP_PREFIX.items():
    _d, _nmat = GROUP_SIZES[_g]
    for _fam in GROUP_FAMILIES:
        _name = f"{_pre}_{_fam}"
        LAYOUTS = {**LAYOUTS, _name: group_layout(_fam, _d, _nmat)}
        PARAMS = {**PARAMS, _name: group_params(_fam, _d)}
        VELOCITY_FIELD = {**VELOCITY_FIELD, _name: "W0"}
        ROTATIONS = {**ROTATIONS, _name: (("g", "W0"),)}
def _command_layout(dim: int, n_mat: int) -> tuple[tuple[str, int], ...]:
    """The layout of a group's minimum-command system: ``g``, ``W0..W4``."""
    return (("g", n_mat),) + tuple((f"W{j}", dim) for j in range(5))


def _command_params(dim: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The parameters of a group's minimum-command system: ``I``, ``Iinv``, ``C``."""
    return group_params("geodesic", dim) + (("C", ()),)


_NOMINAL_SIGNATURE = {**{n: (LAYOUTS[n], PARAMS[n]) for n in GROUP_SYSTEMS},
                      "se3_min_command": (_command_layout(6, 16), _command_params(6))}
#: The closed loops on SE(3) (``sasaki.derive.lie.tracking``; see "tracking on
#: SE(3)" above): system -> the group system it tracks.  Kept apart from
#: :data:`NOMINAL_OF`, whose systems are SO(3)'s.
GROUP_NOMINAL_OF: Mapping[str, str] = {
    "se3_tracking_cubic": "se3_cubic",
    "se3_tracking_quintic_tension": "se3_quintic_tension",
    "se3_tracking_min_command": "se3_min_command",
}
#: the SE(3) closed loop's actuator, gains (attitude k_R, k_Omega; position k_p,
#: k_v; actuator k_tau) and saturation radius of |M|_2
_SE3_TRACKING = (("C", ()), ("K", ()), ("k_R", ()), ("k_Omega", ()), ("k_p", ()), ("k_v", ()),
                 ("k_tau", ()), ("M_max", ()))
_SE3_TRACKING_OUTPUTS = (("eg", 6), ("exi", 6), ("ew", 6), ("w_d", 6), ("w_d_dot", 6),
                         ("M", 6), ("M_raw", 6), ("u", 6))
#: the true plant of every SE(3) closed loop (see "tracking on SE(3)" above), all
#: scalars so the generated C keeps its I, Iinv + scalars signature: the metric's
#: entries ``Ip_ij`` and its inverse's ``Ipinv_ij`` (i <= j, row-major over the upper
#: triangle), actuator ``C_p``, ``K_p``, constant disturbance wrench ``d_0..d_5``
#: (torque N m, then force N, body frame)
_SE3_UPPER = tuple(f"{i}{j}" for i in range(6) for j in range(i, 6))
SE3_PLANT_PARAMS: tuple[str, ...] = (
    *(f"Ip_{ij}" for ij in _SE3_UPPER), *(f"Ipinv_{ij}" for ij in _SE3_UPPER), "C_p", "K_p",
    *(f"d_{k}" for k in range(6)),
)
SIGNED_PARAMS = SIGNED_PARAMS | frozenset(
    [f"Ip_{ij}" for ij in _SE3_UPPER if ij[0] != ij[1]]
    + [f"Ipinv_{ij}" for ij in _SE3_UPPER if ij[0] != ij[1]] + [f"d_{k}" for k in range(6)])
for _t, _n in GROUP_NOMINAL_OF.items():
    _lay, _par = _NOMINAL_SIGNATURE[_n]
    LAYOUTS = {**LAYOUTS, _t: (("g", 16), ("xi", 6), ("w", 6), ("L2", 2), ("gd", 16))
               + _lay[1:]}
    # a parameter the nominal already has (min_command's C) is not repeated
    PARAMS = {**PARAMS, _t: _par + tuple(p for p in _SE3_TRACKING if p[0] not in dict(_par))
              + tuple((p, ()) for p in SE3_PLANT_PARAMS)}
    ROTATIONS = {**ROTATIONS, _t: (("g", "xi"), ("gd", "W0"))}
    OUTPUTS = {**OUTPUTS, _t: _SE3_TRACKING_OUTPUTS}
#: The closed-loop tracking systems on SE(3), in order.
GROUP_TRACKING_SYSTEMS: tuple[str, ...] = tuple(GROUP_NOMINAL_OF)

#: The minimum-command systems on the groups other than SO(3)
#: (``sasaki.derive.min_command``): the jets ``W0..W4`` of ``min_command`` on the
#: group, parameters ``I``, ``Iinv`` and the actuator time constant ``C``.  Kept out of
#: :data:`GROUP_SYSTEMS` (the spline families, whose normal forms are SO(3)'s).
GROUP_COMMAND_SYSTEMS: tuple[str, ...] = tuple(f"{pre}_min_command"
                                               for pre in _GROUP_PREFIX.values())
for _g, _pre in _GROUP_PREFIX.items():
    _d, _nmat = GROUP_SIZES[_g]
    _name = f"{_pre}_min_command"
    LAYOUTS = {**LAYOUTS, _name: _command_layout(_d, _nmat)}
    PARAMS = {**PARAMS, _name: _command_params(_d)}
    VELOCITY_FIELD = {**VELOCITY_FIELD, _name: "W0"}
    ROTATIONS = {**ROTATIONS, _name: (("g", "W0"),)}
#: The configuration group of every system: name -> a key of :data:`GROUP_SIZES`
#: (``sasaki.group.group_of`` turns it into a :class:`sasaki.group.Group`).
GROUP_OF: Mapping[str, str] = {
    name: next((g for g, pre in _GROUP_PREFIX.items() if name.startswith(pre + "_")), "SO3")
    for name in LAYOUTS
}

#: Every system with generated code: the SO(3) systems, then :data:`GROUP_SYSTEMS`.
SYSTEM_NAMES: tuple[str, ...] = tuple(LAYOUTS)
#: Systems derived from a functional of the paper (``sasaki.derive.functionals``)
#: on SO(3); the other groups' are :data:`GROUP_SYSTEMS`.
VARIATIONAL_SYSTEMS: tuple[str, ...] = tuple(n for n in VELOCITY_FIELD if GROUP_OF[n] == "SO3")
#: Closed-loop tracking systems (``sasaki.derive.tracking``).
TRACKING_SYSTEMS: tuple[str, ...] = tuple(NOMINAL_OF)


@dataclass(frozen=True)
class Layout:
    """A state layout: ordered ``(field, size)`` pairs."""

    name: str
    fields: tuple[tuple[str, int], ...]

    @property
    def size(self) -> int:
        return sum(n for _, n in self.fields)

    def slices(self) -> dict[str, slice]:
        out, i = {}, 0
        for f, n in self.fields:
            out[f] = slice(i, i + n)
            i += n
        return out


def layout(name: str) -> Layout:
    """Return the :class:`Layout` of system ``name`` (one of ``SYSTEM_NAMES``)."""
    try:
        return Layout(name, tuple(LAYOUTS[name]))
    except KeyError:
        raise ValueError(
            f"unknown system {name!r}; expected one of {', '.join(SYSTEM_NAMES)}"
        ) from None


def slices(name: str) -> dict[str, slice]:
    """Field name -> slice into the flat state of system ``name``."""
    return layout(name).slices()


def state_size(name: str) -> int:
    """Length of the flat state vector of system ``name``."""
    return layout(name).size
