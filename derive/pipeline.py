"""From functionals to Euler-Lagrange equations to explicit first-order systems.

``derive(name, inertia_key)`` runs the engine of :mod:`sasaki.derive.engine`
on the functional ``name`` of :mod:`sasaki.derive.functionals` and returns a
:class:`Derivation`: the Euler-Lagrange equations (one per variation), the
boundary coefficients, the solved top jets and the first-order rhs in the
state variables of :mod:`sasaki.layouts`.

The inertia is one of

* ``"symbolic"``: general symmetric ``J`` with independent ``Jinv`` symbols;
* ``"identity"``: the bi-invariant metric;
* ``"rational0"``, ``"rational1"``, ...: fixed full (non-diagonal) rational
  SPD matrices, for which every expression is a short expanded polynomial.

:func:`normal_forms` rewrites the derived equations covariantly
(:mod:`sasaki.derive.normal_form`), fitting on one rational inertia and
verifying exactly on the others, on ``J = I``, and on the symbolic
derivation where it is cheap.  The first-order systems handed to the code
generators are built from these verified normal forms with symbolic J.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from functools import cache

import sympy as sp

from sasaki.layouts import LAYOUTS, NOMINAL_OF, SYSTEM_NAMES, VARIATIONAL_SYSTEMS, VELOCITY_FIELD

from .engine import Solved, Variational, solve_top_jets
from .exact import algebra_of, random_spd
from .first_order import FirstOrderSystem, build_system, state_symbols
from .functionals import FUNCTIONALS, Functional, eps_symbols
from .jets import JetSpace
from .normal_form import Atom, NormalForm, exact_target, fit, library
from .so3 import Inertia, identity_inertia, rational_inertia, symbolic_inertia
from .timings import counted, phase

__all__ = [
    "Derivation",
    "derive",
    "inertia_of",
    "normal_forms",
    "first_order_system",
    "all_systems",
    "functional_of",
    "atoms_of",
    "RATIONAL_KEYS",
]

RATIONAL_KEYS = ("rational0", "rational1", "rational2")

#: Time-rescaling weights (see :mod:`sasaki.derive.normal_form`).
FIELD_WEIGHTS = {"eta": 0, "zeta": 0, "Omega": 1, "Lambda": 1, "Upsilon": 1}
EPS_WEIGHTS = {"eps": 1, "eps1": 2, "eps2": 1}
FIELD_LATEX = {
    "eta": r"\eta",
    "zeta": r"\zeta",
    "Omega": r"\Omega",
    "Lambda": r"\Lambda",
    "Upsilon": r"\Upsilon",
}


def field_weight(f: str) -> int:
    return int(f[1:]) + 1 if f.startswith("W") else FIELD_WEIGHTS[f]


def field_latex(f: str) -> str:
    return rf"\Omega^{{({f[1:]})}}" if f.startswith("W") else FIELD_LATEX[f]


@cache
def inertia_of(key: str) -> Inertia:
    """The inertia named ``key`` (see module docstring)."""
    if key == "symbolic":
        return symbolic_inertia()
    if key == "identity":
        return identity_inertia()
    if key == RATIONAL_KEYS[0]:
        # J = A^T A with A unit upper triangular: full, SPD, det 1, so Jinv is an
        # integer matrix too and the normal-form fit runs on small integers.
        A = sp.Matrix([[1, 2, -1], [0, 1, 3], [0, 0, 1]])
        return rational_inertia(A.T * A)
    if key in RATIONAL_KEYS:
        J = random_spd(random.Random(1000 + RATIONAL_KEYS.index(key)))
        return rational_inertia(
            sp.Matrix(3, 3, lambda i, j: sp.Rational(J[i][j].numerator, J[i][j].denominator))
        )
    raise ValueError(f"unknown inertia {key!r}")


@dataclass
class Derivation:
    functional: Functional
    inertia_key: str
    space: JetSpace
    variational: Variational
    euler_lagrange: dict[str, sp.Matrix]
    solved: Solved
    state_fields: dict[str, sp.Matrix]  # layout field -> state symbols
    jet_to_state: dict[sp.Symbol, sp.Expr]
    vector_rhs: dict[str, sp.Matrix]  # layout field -> rhs in state symbols

    def top(self, base: str) -> sp.Matrix:
        """The solved top jet of ``base``, in state variables."""
        k = self.functional.tops[base]
        v = self.space.bases[base][k]
        return sp.Matrix([self.solved.solution[s] for s in v]).xreplace(self.jet_to_state)

    def covariant_derivative(self, f: str) -> sp.Matrix:
        """``D_t f = f' + nabla_Omega f`` for state field ``f``, in state variables."""
        omega = self.state_fields[VELOCITY_FIELD[self.functional.name]]
        return self.vector_rhs[f] + self.space.inertia.nabla(omega, self.state_fields[f])


def functional_of(system: str) -> tuple[Functional, dict]:
    """The functional behind ``system`` and the substitution of its special case.

    For a tracking system: the functional of its nominal (whose normal forms
    its closed loop is built from).
    """
    if system in NOMINAL_OF:
        return functional_of(NOMINAL_OF[system])
    if system in FUNCTIONALS:
        return FUNCTIONALS[system], {}
    for f in FUNCTIONALS.values():
        if f.special and system in f.special:
            return f, f.special[system]
    raise ValueError(f"unknown system {system!r}; expected one of {', '.join(SYSTEM_NAMES)}")


def _jet_to_state(
    space: JetSpace, state_exprs: dict[str, sp.Matrix], fields: dict[str, sp.Matrix]
) -> dict[sp.Symbol, sp.Expr]:
    """Invert the state map: express every jet used by the state in state symbols.

    Each state expression must be one new jet plus terms in jets already
    mapped (so ``Upsilon = zeta_1 + 1/2 R(eta, Omega) eta`` gives
    ``zeta_1 = Upsilon - 1/2 R(eta, Omega) eta``); this is checked.
    """
    jet_syms = {s for b in space.bases.values() for v in b.jets for s in v}
    mapping: dict[sp.Symbol, sp.Expr] = {}
    pending = dict(state_exprs)
    while pending:
        for f, expr in list(pending.items()):
            new = {s for s in expr.free_symbols if s in jet_syms and s not in mapping}
            vecs = {tuple(v) for b in space.bases.values() for v in b.jets if set(v) & new}
            if len(vecs) != 1:
                continue
            (jet,) = vecs
            if new != set(jet):
                continue
            jet = sp.Matrix(jet)
            if expr.jacobian(list(jet)) != sp.eye(3):
                raise ValueError(f"state field {f} is not jet + lower terms")
            lower = (expr - jet).xreplace(mapping)
            inv = fields[f] - lower
            for i in range(3):
                mapping[jet[i]] = inv[i]
            del pending[f]
            break
        else:
            raise ValueError(f"cannot invert the state map for {sorted(pending)}")
    return mapping


@cache
@counted("derivation")
def derive(name: str, inertia_key: str = "rational0") -> Derivation:
    """Derive functional ``name`` (a key of FUNCTIONALS) for the inertia ``inertia_key``."""
    fn = FUNCTIONALS[name]
    inertia = inertia_of(inertia_key)
    space = fn.space(inertia)
    var = Variational(space, fn.lagrangian(space), list(fn.fields), True, fn.variation_order)
    el = var.all_euler_lagrange()
    eq_names = {"xi": "W", **{f"w{f}": f for f in fn.fields}}
    tops = {b: space.bases[b][k] for b, k in fn.tops.items()}
    solved = solve_top_jets(el, eq_names, tops, inertia, canonical=space.canonical,
                            metric=fn.top_metric(inertia))
    layout = tuple(LAYOUTS[fn.name])
    fields = state_symbols(layout)
    state_exprs = fn.state(space)
    j2s = _jet_to_state(space, state_exprs, fields)
    all_jets = {s for b in space.bases.values() for v in b.jets for s in v}
    state_syms = {s for M in fields.values() for s in M}
    if space.expand:
        # substitute jets -> state inside a polynomial ring: expanded, short, fast
        ring = sp.polys.rings.ring(
            sorted(all_jets | state_syms | space.params, key=sp.default_sort_key), sp.QQ
        )[0]
        sub = [(ring(j), ring(e)) for j, e in sorted(j2s.items(), key=lambda x: x[0].name)]

        def to_state(m: sp.Matrix) -> sp.Matrix:
            return m.applyfunc(lambda e: ring(e).compose(sub).as_expr())
    else:

        def to_state(m: sp.Matrix) -> sp.Matrix:
            return m.xreplace(j2s)

    vector_rhs = {}
    for f, expr in state_exprs.items():
        d = to_state(space.canonical(space.D(expr).xreplace(solved.solution)))
        leftover = (d.free_symbols & all_jets) - state_syms
        if leftover:
            raise AssertionError(f"rhs of {f} still has jets {sorted(map(str, leftover))}")
        vector_rhs[f] = d
    return Derivation(fn, inertia_key, space, var, el, solved, fields, j2s, vector_rhs)


def atoms_of(name: str) -> list[Atom]:
    """The state fields of functional ``name`` as normal-form atoms."""
    fields = state_symbols(tuple(LAYOUTS[name]))
    return [
        Atom(f, field_latex(f), field_weight(f), tuple(fields[f]))
        for f, size in LAYOUTS[name]
        if size == 3
    ]


_SEEDED: dict[str, dict[str, NormalForm]] = {}


def seed_normal_forms(nfs: dict[str, dict[str, NormalForm]]) -> None:
    """Install normal forms computed (and verified) in another process."""
    _SEEDED.update(nfs)


#: Inertias on which each functional's normal forms are verified, besides the
#: fit's own.  E^(2) is the costliest derivation, so it gets one full rational
#: J and J = I; the others get two.
VERIFY_WITH = {"sasaki_t2so3": ("rational1", "identity")}


def _structured(name: str):
    """``(system builder, verifier)`` of a functional without normal forms."""
    from . import min_command

    return {"min_command": (min_command.min_command_system, min_command.verify)}[name]


def normal_forms(name: str) -> dict[str, NormalForm]:
    """Verified covariant normal form of ``D_t f`` for each state field of ``name``.

    A functional with ``normal_form=False`` has none: its structured form
    (:func:`_structured`) is verified against the engine instead, and the
    result is empty.
    """
    if name in _SEEDED:
        return _SEEDED[name]
    if not FUNCTIONALS[name].normal_form:
        _structured(name)[1](derive)
        _SEEDED[name] = {}
        return _SEEDED[name]
    _SEEDED[name] = _normal_forms(name, VERIFY_WITH.get(name, RATIONAL_KEYS[1:] + ("identity",)))
    return _SEEDED[name]


def _normal_forms(name: str, verify_with: tuple[str, ...]) -> dict[str, NormalForm]:
    fn = FUNCTIONALS[name]
    atoms = atoms_of(name)
    eps_w = {eps_symbols[p]: EPS_WEIGHTS[p] for p in fn.params}
    fit_key = RATIONAL_KEYS[0]
    d0 = derive(name, fit_key)
    out: dict[str, NormalForm] = {}
    for k, f in enumerate(a.name for a in atoms):
        terms = library(atoms, field_weight(f) + 1, eps_w)
        target, syms = exact_target(d0.covariant_derivative(f))
        alg = algebra_of(d0.space.inertia, random.Random(0))
        with phase("fit"):
            out[f] = fit(target, syms, terms, alg=alg, seed=17 + k)
    for key in verify_with:
        verify_normal_forms(name, out, key)
    return out


@counted("verify")
def verify_normal_forms(name: str, nfs: dict[str, NormalForm], key: str, points: int = 6) -> None:
    """Raise unless every normal form equals the derivation for inertia ``key``, exactly."""
    from .normal_form import check

    d = derive(name, key)
    for k, (f, nf) in enumerate(nfs.items()):
        target, syms = exact_target(d.covariant_derivative(f))
        check(nf, target, syms, d.space.inertia, seed=101 + k, points=points)


@counted("first_order")
def first_order_system(system: str, identity: bool = False) -> FirstOrderSystem:
    """The explicit first-order system ``system`` (a name of :data:`SYSTEM_NAMES`).

    Built from the verified normal forms with symbolic J (or J = I):
    ``f' = D_t f - nabla_Omega f``.  A tracking system (symbolic J only) is
    built by :func:`sasaki.derive.tracking.tracking_system`.
    """
    if system in NOMINAL_OF:
        if identity:
            raise ValueError(f"{system} is built with symbolic J only")
        from .tracking import tracking_system

        return tracking_system(system, first_order_system(NOMINAL_OF[system]))
    fn, special = functional_of(system)
    inertia = inertia_of("identity" if identity else "symbolic")
    if not fn.normal_form:
        return _structured(fn.name)[0](inertia)
    nfs = normal_forms(fn.name)
    fields = state_symbols(tuple(LAYOUTS[system]))
    omega = fields[VELOCITY_FIELD[system]]
    rhs = {}
    for f, nf in nfs.items():
        rhs[f] = nf.substitute(special).build(inertia) - inertia.nabla(omega, fields[f])
    return build_system(system, inertia, rhs, fields, fn.label, fn.doc)


def all_systems(identity: bool = False) -> list[FirstOrderSystem]:
    """Every variational system (:data:`sasaki.layouts.VARIATIONAL_SYSTEMS`), in order."""
    return [first_order_system(n, identity) for n in VARIATIONAL_SYSTEMS]
