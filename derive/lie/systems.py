"""The variational systems on SE(3) and SE(2): derived, verified, built.

For each group system of :data:`sasaki.layouts.GROUP_SYSTEMS`
(``<group>_<family>``) this module

* derives the family's functional on the group with the jet engine
  (:mod:`sasaki.derive.engine` through
  :class:`~sasaki.derive.lie.adapter.LieJetGeometry`): ``cubic`` is
  ``cubic_tension`` at ``eps = 0``, ``quintic`` is ``quintic_tension`` at
  ``eps1 = eps2 = 0``, ``geodesic`` is
  :data:`sasaki.derive.functionals.GROUP_FUNCTIONALS` ``["geodesic"]``;
* verifies, exactly, that the covariant normal form of the family on SO(3)
  (:func:`sasaki.derive.pipeline.normal_forms`; ``D_t W_0 = 0`` for the
  geodesic) is the engine's solved top jet ``D_t W_k`` on the group, at
  random rational points, for every metric of :data:`VERIFY_METRICS`
  (:func:`verify`; a mismatch raises);
* builds the first-order system with symbolic ``I``, ``Iinv``
  (:func:`group_system`): ``g' = g hat(W_0)``, ``W_j' = W_{j+1} -
  nabla_{W_0} W_j`` below the top and ``W_k' = NF - nabla_{W_0} W_k``.  It
  is *structured*: every bracket, every product ``I b`` and every
  ``nabla`` (as ``2 nabla``, halved where it is read) is a vector of
  intermediate symbols (``extra["intermediates"]``), so the curvature is
  never expanded in the ``d (d + 1)`` metric symbols, and it takes the
  shortcuts a hand-written code would (:meth:`_Chain.nabla`; the baseline
  ``benchmarks/handwritten/se3_cubic.c``).
  :func:`check_system` evaluates it exactly against the engine.
"""

from __future__ import annotations

import functools
import random
from fractions import Fraction

import sympy as sp

from sasaki.layouts import GROUP_FAMILIES, GROUP_SIZES, LAYOUTS, group_layout, group_params

from ..engine import Variational, solve_top_jets
from ..first_order import FirstOrderSystem, Param
from ..functionals import FUNCTIONALS, GROUP_FUNCTIONALS, Functional, eps_symbols
from ..timings import counted
from .adapter import LieJetGeometry
from .algebra import LieAlgebra
from .connection import LeftInvariant
from .instances import ALGEBRAS
from .metric import Metric, kirchhoff, spd, symbolic_metric

__all__ = [
    "FAMILY_FUNCTIONAL",
    "VERIFY_METRICS",
    "group_functional",
    "family_normal_form",
    "engine_top",
    "verify",
    "group_system",
    "algebra_system",
    "check_built",
    "check_system",
    "rational_metric",
    "verified_forms",
    "engine",
    "split",
    "GroupChain",
    "group_fields",
]

R = sp.Rational

_PREFIX = {"SE3": "se3", "SE2": "se2"}

#: family -> (the functional it is a case of, the parameters it sets to zero)
FAMILY_FUNCTIONAL: dict[str, tuple[str, tuple[str, ...]]] = {
    "geodesic": ("geodesic", ()),
    "cubic": ("cubic_tension", ("eps",)),
    "cubic_tension": ("cubic_tension", ()),
    "quintic": ("quintic_tension", ("eps1", "eps2")),
    "quintic_tension": ("quintic_tension", ()),
}

#: One normal-form term: ``(coefficient, kind, atom names, eps monomial)`` with
#: ``kind`` in {"atom", "R", "dR"} (as :class:`sasaki.derive.normal_form.Term`).
Term = tuple[Fraction, str, tuple[str, ...], tuple[tuple[str, int], ...]]


#: A group as these functions take it: a key of :data:`ALGEBRAS` (``"SE3"``) or an
#: algebra of its own (:class:`LieAlgebra`, a user's group by its matrix basis)
GroupLike = str | LieAlgebra


def _algebra(group: GroupLike) -> LieAlgebra:
    """The algebra of ``group``: a named instance, or ``group`` itself."""
    return group if isinstance(group, LieAlgebra) else ALGEBRAS[group]()


def _prefix(group: GroupLike) -> str:
    """The prefix of ``group``'s system names (``"se3"``; an algebra's own name)."""
    return group.name if isinstance(group, LieAlgebra) else _PREFIX[group]


def split(system: str) -> tuple[str, str]:
    """``"se3_cubic"`` -> ``("SE3", "cubic")``."""
    pre, fam = system.split("_", 1)
    group = {v: k for k, v in _PREFIX.items()}[pre]
    return group, fam


def group_functional(family: str) -> Functional:
    """The functional of ``family`` (its tensions unset: see :data:`FAMILY_FUNCTIONAL`)."""
    name = FAMILY_FUNCTIONAL[family][0]
    return GROUP_FUNCTIONALS[name] if name in GROUP_FUNCTIONALS else FUNCTIONALS[name]


def family_normal_form(family: str, nfs: dict | None = None) -> list[Term]:
    """The SO(3) normal form of ``D_t W_k`` (top field) for ``family``, as plain terms.

    ``nfs`` are the normal forms of the family's functional
    (:func:`sasaki.derive.pipeline.normal_forms`), computed if not given.
    The geodesic's is ``D_t W_0 = 0``.  A special case drops the terms whose
    tension it sets to zero.
    """
    fname, zero = FAMILY_FUNCTIONAL[family]
    if fname == "geodesic":
        return []
    if nfs is None:
        from ..pipeline import normal_forms

        nfs = normal_forms(fname)
    k = GROUP_FAMILIES[family][0]
    out: list[Term] = []
    for c, t in nfs[f"W{k}"].terms:
        eps = tuple((s.name, p) for s, p in t.eps)
        if any(n in zero for n, _ in eps):
            continue
        out.append((c, t.kind, tuple(a.name for a in t.atoms), eps))
    return out


class _Ops:
    """``nabla``, the bracket, ``R`` and ``nabla R`` from a connection and a bracket."""

    def __init__(self, nabla, bracket):
        self.nabla, self.bracket = nabla, bracket

    def curvature(self, x, y, z):
        n = self.nabla
        return n(x, n(y, z)) - n(y, n(x, z)) - n(self.bracket(x, y), z)

    def nabla_curvature(self, d, a, b, c):
        n, Rc = self.nabla, self.curvature
        return (n(d, Rc(a, b, c)) - Rc(n(d, a), b, c) - Rc(a, n(d, b), c)
                - Rc(a, b, n(d, c)))

    def term(self, kind: str, v: list):
        if kind == "atom":
            return v[0]
        if kind == "R":
            return self.curvature(*v)
        return self.nabla_curvature(*v)

    def normal_form(self, terms: list[Term], W: dict, eps: dict, dim: int) -> sp.Matrix:
        out = sp.zeros(dim, 1)
        for c, kind, atoms, mono in terms:
            f = sp.Rational(c.numerator, c.denominator)
            for n, p in mono:
                f *= eps[n] ** p
            out += f * self.term(kind, [W[a] for a in atoms])
        return out


class _Lin:
    """``plain + (B - I^-1 A) / 2``: a linear combination of vectors and of
    ``nabla`` left open (``nabla_x y = ([x, y] - I^-1 (ad_x^T I y + ad_y^T I x)) / 2``),
    so that one ``I^-1`` product serves every outer ``nabla`` of a normal form."""

    def __init__(self, plain: sp.Matrix, B: sp.Matrix, A: sp.Matrix):
        self.plain, self.B, self.A = plain, B, A

    def __add__(self, o: _Lin) -> _Lin:
        return _Lin(self.plain + o.plain, self.B + o.B, self.A + o.A)

    def __sub__(self, o: _Lin) -> _Lin:
        return _Lin(self.plain - o.plain, self.B - o.B, self.A - o.A)

    def __rmul__(self, f) -> _Lin:
        return _Lin(f * self.plain, f * self.B, f * self.A)


def _open_normal_form(chain: _Chain, terms: list[Term], W: dict, eps: dict, dim: int) -> _Lin:
    """:meth:`_Ops.normal_form` on ``chain`` with the outer ``nabla`` of each
    curvature left open (:class:`_Lin`); the inner ones are named as usual."""
    ops = _Ops(chain.nabla, chain.bracket)
    z = sp.zeros(dim, 1)
    out = _Lin(z, z, z)
    for c, kind, atoms, mono in terms:
        f = sp.Rational(c.numerator, c.denominator)
        for n, p in mono:
            f *= eps[n] ** p
        v = [W[a] for a in atoms]
        if kind == "R":
            x, y, w = v
            op = chain.open_nabla
            term = op(x, chain.nabla(y, w)) - op(y, chain.nabla(x, w)) - op(chain.bracket(x, y), w)
        else:
            term = _Lin(ops.term(kind, v), z, z)
        out = out + f * term
    return out


def rational_metric(group: GroupLike, which: str) -> Metric:
    """A fixed rational metric on ``group``: ``"spd"`` (a random full SPD, seeded),
    ``"kirchhoff"`` (SE(3): a coupled body in a fluid with full anisotropic added
    mass) or ``"spd2"`` (a second random full SPD, for the tests)."""
    if isinstance(group, LieAlgebra):
        d, seed = group.dim, group.name
    else:
        d, seed = GROUP_SIZES[group][0], group
    rng = random.Random(f"{seed}-{which}")
    if which == "kirchhoff":
        J = _full_spd(rng, 3)
        J_a = _full_spd(rng, 3) / 7
        M_a = _full_spd(rng, 3) / 5
        return kirchhoff(J, R(5, 2), J_a, M_a)
    return spd(_full_spd(rng, d), name=f"{seed} {which}")


def _full_spd(rng: random.Random, d: int) -> sp.Matrix:
    """A rational SPD matrix with no zero entry, ``A A^T + I``."""
    while True:
        A = sp.Matrix(d, d, lambda i, j: R(rng.randint(-6, 6), rng.randint(1, 4)))
        M = A * A.T + sp.eye(d)
        if all(x != 0 for x in M):
            return M


#: The rational metrics each group's normal forms are verified on.
VERIFY_METRICS: dict[str, tuple[str, ...]] = {"SE3": ("spd", "kirchhoff"), "SE2": ("spd", "spd3")}


def engine_top(group: GroupLike, family: str, metric: Metric):
    """The engine's derivation on ``group``: ``(jets W_0..W_k, top D_t W_k)``.

    ``D_t W_k = W_{k+1}`` is the solved top jet (``space.W[k + 1]``), in the
    jets ``W_0..W_k`` and the tensions.
    """
    jets, top = _engine(group, FAMILY_FUNCTIONAL[family][0], metric)[:2]
    zero = {eps_symbols[n]: 0 for n in FAMILY_FUNCTIONAL[family][1]}
    return list(jets), top.xreplace(zero)


@functools.cache
@counted("derivation")
def _engine(group: GroupLike, functional: str, metric: Metric):
    """The solved top jet of ``functional`` on ``group`` (shared by its special cases)."""
    fn = GROUP_FUNCTIONALS.get(functional) or FUNCTIONALS[functional]
    geometry = LieJetGeometry(LeftInvariant(_algebra(group), metric))
    space = fn.space(geometry)
    var = Variational(space, fn.lagrangian(space), [], True, fn.variation_order)
    el = var.euler_lagrange("xi")
    k = fn.tops["W"]
    top = space.bases["W"][k]
    # the top block is c I, or I^3 for the minimum command (Functional.top_metric)
    solved = solve_top_jets({"xi": el}, {"xi": "W"}, {"W": top}, geometry,
                            canonical=space.canonical, metric=fn.top_metric(geometry))
    jets = tuple(sp.ImmutableMatrix(space.W[j]) for j in range(k))
    return jets, sp.ImmutableMatrix([solved.solution[s] for s in top]), var, space


def engine(group: GroupLike, functional: str, metric: Metric):
    """The engine's derivation of ``functional`` on ``group`` for ``metric`` (cached):
    ``(jets W_0..W_(k-1), solved top jet W_k, the Variational, its JetSpace)``."""
    return _engine(group, functional, metric)


def _rational_point(rng: random.Random, syms) -> dict:
    out = {}
    for s in syms:
        if s.name.startswith("eps"):
            out[s] = R(rng.randint(1, 9), rng.randint(1, 5))
        else:
            out[s] = R(rng.randint(-20, 20), rng.randint(1, 9))
    return out


def _exact_ops(left: LeftInvariant) -> _Ops:
    return _Ops(left.nabla, left.algebra.bracket)


@counted("verify")
def verify(group: GroupLike, family: str, terms: list[Term], metrics=None, points: int = 4,
           seed: int = 0) -> int:
    """Raise unless ``terms`` equal the engine's ``D_t W_k`` on ``group``, exactly.

    Evaluated at ``points`` random rational points (jets and tensions) for
    each metric (names for :func:`rational_metric`, default
    :data:`VERIFY_METRICS`, or :class:`Metric` objects).  Returns the number
    of points checked.
    """
    checked = 0
    algebra = _algebra(group)
    d = algebra.dim
    for which in metrics or VERIFY_METRICS[group]:
        metric = which if isinstance(which, Metric) else rational_metric(group, which)
        W, top = engine_top(group, family, metric)
        ops = _exact_ops(LeftInvariant(algebra, metric))
        syms = sorted(top.free_symbols | {s for w in W for s in w}
                      | set(eps_symbols.values()), key=sp.default_sort_key)
        rng = random.Random(f"{seed} {group} {family} {metric.name}")
        for _ in range(points):
            pt = _rational_point(rng, syms)
            Wv = {f"W{j}": sp.Matrix(w).xreplace(pt) for j, w in enumerate(W)}
            epsv = {n: pt[s] for n, s in eps_symbols.items()}
            mine = ops.normal_form(terms, Wv, epsv, d)
            engine = top.xreplace(pt)
            if list(mine) != list(engine):
                raise ValueError(
                    f"{_prefix(group)}_{family}: the SO(3) normal form differs from the "
                    f"engine's derivation on {algebra.name} for metric {metric.name!r}: "
                    f"{list(mine)} != {list(engine)}")
            checked += 1
    return checked


class _Chain:
    """Ordered intermediates: brackets, ``I b`` and ``nabla`` as named vectors, memoised."""

    def __init__(self, algebra: LieAlgebra, metric: Metric):
        self.algebra, self.metric = algebra, metric
        self.defs: list[tuple[sp.Symbol, sp.Expr]] = []
        self.memo: dict = {}

    def vec(self, name: str, expr: sp.Matrix) -> sp.Matrix:
        syms = sp.symbols(f"{name}_0:{len(expr)}", real=True)
        self.defs.extend(zip(syms, expr))
        return sp.Matrix(syms)

    def _once(self, key, name: str, make) -> sp.Matrix:
        if key not in self.memo:
            self.memo[key] = self.vec(f"{name}{len(self.memo)}", make())
        return self.memo[key]

    def times_I(self, x: sp.Matrix) -> sp.Matrix:
        return self._once(("I", tuple(x)), "_Ib", lambda: self.metric.I * x)

    def bracket(self, x: sp.Matrix, y: sp.Matrix) -> sp.Matrix:
        # [y, x] = -[x, y]: the one already named, negated
        swapped = self.memo.get(("br", tuple(y), tuple(x)))
        if swapped is not None:
            return -swapped
        return self._once(("br", tuple(x), tuple(y)), "_br", lambda: self.algebra.bracket(x, y))

    def nabla(self, x: sp.Matrix, y: sp.Matrix) -> sp.Matrix:
        """``nabla_x y`` as named vectors, in as few operations as the structure allows.

        ``nabla_x x = -I^-1 ad_x^T I x`` (the bracket vanishes, and no factor
        2 then 1/2); ``nabla_x y = nabla_y x + [x, y]`` (torsion free) when
        ``nabla_y x`` is already named, which saves its ``I^-1`` product.
        """
        ad = self.algebra.ad
        if tuple(x) == tuple(y):
            inner = self._once(("ad*", tuple(x), tuple(x)), "_adI",
                               lambda: ad(x).T * self.times_I(x))
            return self._once(("nab", tuple(x), tuple(x)), "_nab",
                              lambda: -(self.metric.Iinv * inner))
        swapped = self.memo.get(("nab", tuple(y), tuple(x)))
        if swapped is not None:
            return self._once(("nab", tuple(x), tuple(y)), "_nab",
                              lambda: swapped + self.bracket(x, y))

        def make():
            # ad_x^T I y + ad_y^T I x, then I^-1 of it: each a short vector of its own
            inner = self._once(("ad*", tuple(x), tuple(y)), "_adI", lambda: (
                ad(x).T * self.times_I(y) + ad(y).T * self.times_I(x)))
            # twice nabla named, halved where it is read: 6 products, not 12
            twice = self.bracket(x, y) - self.metric.Iinv * inner
            return self.vec(f"_2nab{len(self.memo)}", twice) / 2

        key = ("nab", tuple(x), tuple(y))
        if key not in self.memo:
            self.memo[key] = make()
        return self.memo[key]

    def open_nabla(self, x: sp.Matrix, y: sp.Matrix) -> _Lin:
        """``nabla_x y`` left open (:class:`_Lin`), or named if it can be had
        without an ``I^-1`` product of its own."""
        z = sp.zeros(len(x), 1)
        if any(k in self.memo for k in (("nab", tuple(x), tuple(y)), ("nab", tuple(y), tuple(x)))):
            return _Lin(self.nabla(x, y), z, z)
        ad = self.algebra.ad
        if tuple(x) == tuple(y):
            inner = self._once(("ad*", tuple(x), tuple(x)), "_adI",
                               lambda: ad(x).T * self.times_I(x))
            return _Lin(z, z, 2 * inner)
        inner = self._once(("ad*", tuple(x), tuple(y)), "_adI", lambda: (
            ad(x).T * self.times_I(y) + ad(y).T * self.times_I(x)))
        return _Lin(z, self.bracket(x, y), inner)

    def close(self, v: _Lin, name: str) -> sp.Matrix:
        """The vector ``v`` stands for: its ``A`` summed into ``_adIs``, then one
        ``I^-1`` product, twice the open part named ``_2<name>`` and halved."""
        if v.A == sp.zeros(*v.A.shape) and v.B == sp.zeros(*v.B.shape):
            return v.plain
        A = self.vec("_adIs", v.A)
        return v.plain + self.vec(f"_2{name}", v.B - self.metric.Iinv * A) / 2


#: The structured chain of a group system, for the systems built outside this module
#: (:mod:`sasaki.derive.min_command`).
GroupChain = _Chain


def _params(family: str, metric: Metric) -> tuple[Param, ...]:
    out = []
    for name, shape in group_params(family, metric.I.shape[0]):
        if name == "I":
            syms = tuple(metric.I)
        elif name == "Iinv":
            syms = tuple(metric.Iinv)
        else:
            syms = (eps_symbols[name],)
        out.append(Param(name, tuple(shape), syms))
    return tuple(out)


def group_fields(system: str, layout=None) -> dict[str, sp.Matrix]:
    """State symbols: ``g`` as its ``n x n`` matrix ``g_0..``, each ``W_j`` a column
    (``layout`` default that of ``system`` in :data:`sasaki.layouts.LAYOUTS`)."""
    out = {}
    for f, size in layout or LAYOUTS[system]:
        syms = sp.symbols(f"{f}_0:{size}", real=True)
        if f == "g":
            n = int(round(size ** 0.5))
            out[f] = sp.Matrix(n, n, syms)
        else:
            out[f] = sp.Matrix(syms)
    return out


@counted("first_order")
def group_system(system: str, terms: list[Term] | None = None,
                 metric: Metric | None = None) -> FirstOrderSystem:
    """The first-order system ``system`` (a name of :data:`sasaki.layouts.GROUP_SYSTEMS`).

    ``terms`` is the normal form of its top ``D_t W_k`` (default: the family's,
    :func:`family_normal_form`, as verified by :func:`verify`).  With symbolic
    ``I``, ``Iinv`` (:func:`~sasaki.derive.lie.metric.symbolic_metric`) unless
    ``metric`` is given.  :func:`algebra_system` on the group's algebra.
    """
    group, family = split(system)
    return algebra_system(system, ALGEBRAS[group](), family, terms, metric, group=group)


def algebra_system(name: str, algebra: LieAlgebra, family: str,
                   terms: list[Term] | None = None, metric: Metric | None = None, *,
                   group: str | None = None,
                   source: str = "sasaki.derive.lie.systems") -> FirstOrderSystem:
    """The first-order system of ``family`` on the matrix Lie algebra ``algebra``.

    Parameters
    ----------
    name : str
        The system's name (``"se3_cubic"``, a user's ``"heis3_cubic"``).
    algebra : LieAlgebra
        With a matrix basis (its ``n x n`` matrices: the state's ``g`` has
        ``n * n`` entries, :func:`sasaki.layouts.group_layout`).
    family : str
        A key of :data:`sasaki.layouts.GROUP_FAMILIES`.
    terms, metric
        As :func:`group_system`.
    group : str, optional
        ``FirstOrderSystem.group`` (default ``algebra.name``).
    source : str, optional
        The module named in the generated files' header.

    Returns
    -------
    FirstOrderSystem
        ``extra["algebra"]`` is ``algebra`` (the code generators' basis
        matrices ``E_c`` and sizes for a group outside
        :data:`sasaki.layouts.GROUP_SIZES`).
    """
    d = algebra.dim
    k = GROUP_FAMILIES[family][0]
    n_mat = len(algebra.hat(sp.zeros(d, 1)))
    layout = group_layout(family, d, n_mat)
    metric = metric or symbolic_metric(d, "I")
    chain = _Chain(algebra, metric)
    fields = group_fields(name, layout)
    W = {f"W{j}": fields[f"W{j}"] for j in range(k + 1)}
    if terms is None:
        terms = family_normal_form(family)
    # the top's outer nablas and the last row's stay open: one I^-1 product for all
    top = _open_normal_form(chain, terms, W, dict(eps_symbols), d)
    rhs: list[sp.Expr] = list(fields["g"] * algebra.hat(W["W0"]))
    for j in range(k):
        rhs.extend(list(W[f"W{j + 1}"] - chain.nabla(W["W0"], W[f"W{j}"])))
    rhs.extend(list(chain.close(top - chain.open_nabla(W["W0"], W[f"W{k}"]), "top")))
    fn = group_functional(family)
    state = tuple(s for f, _ in layout for s in fields[f])
    group = group or algebra.name
    return FirstOrderSystem(
        name=name,
        layout=layout,
        state=state,
        params=_params(family, metric),
        rhs=tuple(rhs),
        rotations=(("g", tuple(W["W0"])),),
        label=fn.label if family == FAMILY_FUNCTIONAL[family][0] else f"{fn.label}, {family}",
        doc=f"{fn.doc} On {group} with a left-invariant metric I.",
        extra={"intermediates": tuple(chain.defs), "source": source,
               "named_jacobian": True, "algebra": algebra},
        group=group,
    )


def _evaluate(system: FirstOrderSystem, vals: dict) -> list:
    """The rhs at exact ``vals`` (state and parameters), the intermediates in order."""
    env = dict(vals)
    for s, e in system.intermediates:
        env[s] = sp.sympify(e).xreplace(env)
    return [sp.sympify(e).xreplace(env) for e in system.rhs]


def check_system(system: str, metric: Metric, terms: list[Term] | None = None,
                 points: int = 3, seed: int = 1) -> int:
    """Raise unless the built system (``metric`` substituted for ``I``, ``Iinv``)
    equals the engine's derivation on that metric at random exact points.

    The engine side: ``W_j' = W_{j+1} - nabla_{W_0} W_j`` with the solved top
    jet for ``W_{k+1}``, and ``g' = g hat(W_0)``.  Returns the points checked.
    """
    group, family = split(system)
    return check_built(group_system(system, terms), group, family, metric, points, seed)


@counted("verify")
def check_built(built: FirstOrderSystem, group: GroupLike, family: str, metric: Metric,
                points: int = 3, seed: int = 1) -> int:
    """:func:`check_system` of a system already built on ``group`` (a key or an
    algebra), with symbolic ``I``, ``Iinv``; returns the points checked."""
    algebra = _algebra(group)
    d = algebra.dim
    k = GROUP_FAMILIES[family][0]
    sym = symbolic_metric(d, "I")
    msub = {s: v for S, V in ((sym.I, metric.I), (sym.Iinv, metric.Iinv))
            for s, v in zip(S, V)}
    left = LeftInvariant(algebra, metric)
    jets, top = engine_top(group, family, metric)
    fields = group_fields(built.name, built.layout)
    rng = random.Random(f"{seed} {built.name} {metric.name}")
    for _ in range(points):
        pt = _rational_point(rng, list(built.state) + list(eps_symbols.values()))
        Wv = [fields[f"W{j}"].xreplace(pt) for j in range(k + 1)]
        jet_pt = {s: v for j in range(k + 1) for s, v in zip(jets[j], Wv[j])}
        jet_pt.update({s: pt[s] for s in eps_symbols.values()})
        expect = list(fields["g"].xreplace(pt) * left.algebra.hat(Wv[0]))
        for j in range(k + 1):
            nxt = Wv[j + 1] if j < k else top.xreplace(jet_pt)
            expect.extend(list(nxt - left.nabla(Wv[0], Wv[j])))
        got = _evaluate(built, {**pt, **msub})
        if got != expect:
            raise ValueError(f"{built.name}: the built system differs from the engine's "
                             f"derivation for metric {metric.name!r}")
    return points


def verified_forms(group: str, functional: str, nfs: dict | None = None) -> dict[str, list[Term]]:
    """The verified top normal form of every system on ``group`` whose family is a
    case of ``functional``: system name -> terms.

    Each is :func:`verify`-ed on :data:`VERIFY_METRICS` and its built system is
    :func:`check_system`-ed on the first of them (one point); anything that
    fails raises.  ``nfs``: the SO(3) normal forms of ``functional``.
    """
    out = {}
    for family, (fname, _) in FAMILY_FUNCTIONAL.items():
        if fname != functional:
            continue
        system = f"{_PREFIX[group]}_{family}"
        terms = family_normal_form(family, nfs)
        verify(group, family, terms)
        check_system(system, rational_metric(group, VERIFY_METRICS[group][0]), terms, points=1)
        out[system] = terms
    return out
