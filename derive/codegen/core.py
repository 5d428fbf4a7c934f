"""Target-independent part of the code generators: Jacobians and the one CSE pass.

:func:`prepare` turns a :class:`~sasaki.derive.first_order.FirstOrderSystem` into a
:class:`CodegenData`: every output that any backend prints (the rhs, its
Jacobian, the Lie-group "stage" map and its trivialised Jacobian) goes through
ONE ``sympy.cse(..., order='canonical')`` call, whose replacements (``x0, x1,
...``) and reduced outputs feed the numpy and the C printers alike.  Each
generated function then evaluates only the replacements its outputs need
(:meth:`CodegenData.function`).

Functions (``n`` = state size, ``k`` = number of group fields, each of
``n_mat`` matrix entries with a ``d``-dimensional algebra
(:data:`sasaki.layouts.GROUP_SIZES`; SO(3): 9 and 3), ``n_triv = n - (n_mat
- d) k``, ``m = n - n_mat k`` vector entries):

``rhs``        ``f(y)``, length ``n``, layout of :mod:`sasaki.layouts`.
``jac``        ``df/dy``, ``n x n`` row-major, exact (forward accumulation on
               the expression DAG, never ``simplify``).
``stage``      ``g(y) = (omega_1, ..., omega_k, f_vec(y))``, length
               ``d k + m``: the body velocities of the group fields
               (``Rdot = R hat(omega)``), then the rhs of the vector entries in
               storage order.  This is what the CF4 kernel evaluates per stage.
``stage_jac``  ``dg/dy_triv``, ``(d k + m) x n_triv`` row-major: the derivative
               of ``g`` in *left-trivialised* coordinates.  A perturbation of a
               group field is ``R -> R exp(hat(theta))`` (d coordinates
               ``theta`` in place of the n_mat entries of ``R``), so the column
               of ``theta_c`` is ``sum_ij dg/dR_ij (R E_c)_ij`` with ``E_c``
               the algebra's basis matrix (``hat(e_c)`` on SO(3)); vector
               entries keep their own columns.  Trivialised coordinates are
               ordered as the layout with each ``R`` (n_mat) replaced by its
               ``theta`` (d).
``outputs``    only for systems that declare ``extra["outputs"]`` (the
               tracking systems): the derived output vectors of
               :data:`sasaki.layouts.OUTPUTS`, concatenated, length
               ``sum of sizes``.  Part of the same CSE pass.
``stage_switch`` only for systems with the output :data:`SWITCH_OUTPUT`
               (the closed loops, on every group), C only: the ``stage``
               entries, then those of ``M_raw`` (three on SO(3), six on
               SE(3)), length ``n_stage + len(M_raw)``.  No new
               expression: the reduced entries of ``stage`` and ``outputs``
               side by side, so one evaluation at a CF4 step's first stage
               also gives the switch function of ``kernels/located.h``, bit
               for bit the ``M_raw`` that ``outputs`` computes.
"""
from __future__ import annotations

import heapq
import re
from dataclasses import dataclass, field

import sympy as sp

from sasaki.layouts import GROUP_SIZES

from ..first_order import FirstOrderSystem
from ..so3 import hat
from ..timings import counted

__all__ = ["CodegenData", "FunctionData", "prepare", "forward_jacobian", "function_names",
           "jacobian_named", "jacobian_reverse"]

FUNCTIONS = ("rhs", "jac", "stage", "stage_jac")
#: the output whose crossing of ``|.|_2 = M_max`` the located CF4 finds
SWITCH_OUTPUT = "M_raw"
#: functions only the C target prints (for its kernels; the numpy target leaves them out)
C_ONLY = ("stage_switch",)


def _output_offset(system: FirstOrderSystem, name: str) -> int | None:
    """Where output ``name`` starts in the concatenated ``outputs``, or None."""
    off = 0
    for k, v in system.extra.get("outputs") or ():
        if k == name:
            return off
        off += len(v)
    return None


def function_names(system: FirstOrderSystem) -> tuple[str, ...]:
    """The functions generated for ``system``, in print order (the numpy target
    prints all but :data:`C_ONLY`)."""
    names = FUNCTIONS + (("outputs",) if system.extra.get("outputs") else ())
    if SWITCH_OUTPUT in dict(system.extra.get("outputs") or ()):
        names += ("stage_switch",)
    return names


def forward_jacobian(exprs: list[sp.Expr], wrt: tuple[sp.Symbol, ...]) -> sp.Matrix:
    """Exact Jacobian ``d exprs / d wrt`` by forward accumulation on the CSE DAG.

    Uses sympy's ``_forward_jacobian`` (sympy >= 1.13), which differentiates
    each shared subexpression once; falls back to ``Matrix.jacobian``.
    """
    M = sp.Matrix(exprs)
    try:
        from sympy.simplify._cse_diff import _forward_jacobian
    except ImportError:  # pragma: no cover - older sympy
        return M.jacobian(wrt)
    return sp.Matrix(_forward_jacobian(M, sp.Matrix(wrt)))


@dataclass(frozen=True)
class FunctionData:
    """One generated function: its replacements and its outputs.

    ``outputs`` are ``(flat index, reduced expression)``; for matrices only the
    structurally nonzero entries are listed (the rest are zero).
    """

    name: str
    shape: tuple[int, ...]
    replacements: tuple[tuple[sp.Symbol, sp.Expr], ...]
    outputs: tuple[tuple[int, sp.Expr], ...]
    state_used: tuple[int, ...]  # indices into y that are read
    params_used: tuple[sp.Symbol, ...]  # parameter symbols read (sorted by name)

    @property
    def size(self) -> int:
        s = 1
        for d in self.shape:
            s *= d
        return s


@dataclass
class CodegenData:
    system: FirstOrderSystem
    n: int
    n_triv: int
    n_stage: int
    rot_offsets: tuple[int, ...]  # offset of each rotation field in y
    rot_triv_offsets: tuple[int, ...]  # offset of its theta in y_triv
    vec_indices: tuple[int, ...]  # indices in y of the vector entries
    vec_triv_indices: tuple[int, ...]  # their indices in y_triv
    #: parameter symbol -> (param name, flat index) of its first occurrence
    param_slots: dict[sp.Symbol, tuple[str, int]]
    replacements: list[tuple[sp.Symbol, sp.Expr]]
    functions: dict[str, FunctionData] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.system.name

    @property
    def function_names(self) -> tuple[str, ...]:
        return tuple(self.functions)

    @property
    def scalar_params(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.system.params if p.shape == ())

    @property
    def matrix_params(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.system.params if p.shape != ())


def jacobian_through(
    intermediates: list[tuple[sp.Symbol, sp.Expr]], exprs: list[sp.Expr], wrt: tuple[sp.Symbol, ...]
) -> sp.Matrix:
    """Exact ``d exprs / d wrt`` when ``exprs`` also read ordered intermediates.

    Forward accumulation with the intermediates as the DAG's nodes (sympy's
    ``_forward_jacobian_cse``): the result reads ``wrt`` and the intermediate
    symbols, which the generated code defines before use.
    """
    from sympy.simplify._cse_diff import _forward_jacobian_cse

    _, jac, _ = _forward_jacobian_cse(list(intermediates), [sp.Matrix(exprs)], sp.Matrix(wrt))
    return sp.Matrix(jac[0])


def jacobian_named(
    intermediates: list[tuple[sp.Symbol, sp.Expr]], exprs: list[sp.Expr], wrt: tuple[sp.Symbol, ...]
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], sp.Matrix]:
    """Exact ``d exprs / d wrt`` with each derivative of an intermediate named.

    Forward accumulation in which ``d s_i / d wrt_j`` is itself an
    intermediate (``_d_<s_i>__<wrt_j>``): for a deep chain of intermediates,
    such as the minimum-command system's Leibniz jets, inlining the chain rule
    (:func:`jacobian_through`) nests every earlier derivative into every later
    one and the expressions grow combinatorially.  Returns ``(definitions,
    Jacobian)``; the definitions follow the intermediates they read.
    """
    deriv: dict[sp.Symbol, list] = {}
    defs: list[tuple[sp.Symbol, sp.Expr]] = []

    def row(e: sp.Expr, name: str | None) -> list:
        e = sp.sympify(e)
        parts = {t: sp.diff(e, t) for t in e.free_symbols if t in deriv or t in wrt}
        out = []
        for j, y in enumerate(wrt):
            acc = parts.get(y, sp.S.Zero)
            for t, pt in parts.items():
                if t in deriv and deriv[t][j] != 0:
                    acc += pt * deriv[t][j]
            if acc != 0 and name is not None:
                sym = sp.Symbol(f"_d_{name}__{y.name}", real=True)
                defs.append((sym, acc))
                acc = sym
            out.append(acc)
        return out

    for s, e in intermediates:
        deriv[s] = row(e, s.name)
    return defs, sp.Matrix([row(e, None) for e in exprs])


def jacobian_reverse(
    intermediates: list[tuple[sp.Symbol, sp.Expr]], exprs: list[sp.Expr], wrt: tuple[sp.Symbol, ...]
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], sp.Matrix]:
    """Exact ``d exprs / d wrt`` by reverse accumulation, each adjoint named.

    The reverse of :func:`jacobian_named`: per output row ``r``, the adjoint
    ``d expr_r / d s_i`` of every intermediate it reads, directly or not, is an
    intermediate (``_b<r>_<i>``, short: the adjoints are most of the code),
    summed once over the intermediates that read ``s_i``.  It names one quantity
    per (row, intermediate) pair where the forward mode names one per
    (intermediate, state entry) pair, so it is the smaller code when a few
    rows read a deep chain that depends on many state entries: the
    minimum-command systems on SE(3) and SE(2) (six rows of the top jet, thirty
    twist entries) and the SE(3) closed loops (the tracking wrench's chain reads
    nearly all of the state and reaches only the rows of ``w`` and ``L2``).
    Selected by ``extra["named_jacobian"] = "reverse"``.  Returns
    ``(definitions, Jacobian)`` as :func:`jacobian_named` does.

    Raises
    ------
    ValueError
        An intermediate or state symbol already has an adjoint's name ``_b<r>_<i>``.
    """
    index = {s: i for i, (s, _) in enumerate(intermediates)}
    cols = {y: j for j, y in enumerate(wrt)}
    taken = [s.name for s in (*index, *cols) if re.fullmatch(r"_b\d+_\d+", s.name)]
    if taken:
        raise ValueError(f"the symbol {taken[0]} has the name of an adjoint: rename it")
    parts: list[dict] = []
    for _, e in intermediates:
        e = sp.sympify(e)
        parts.append({t: sp.diff(e, t) for t in e.free_symbols if t in index or t in cols})
    defs: list[tuple[sp.Symbol, sp.Expr]] = []
    rows = []
    for r, f in enumerate(exprs):
        f = sp.sympify(f)
        pending: dict[int, list] = {}
        direct: dict[int, list] = {}
        for t in f.free_symbols:
            if t in index:
                pending.setdefault(index[t], []).append(sp.diff(f, t))
            elif t in cols:
                direct.setdefault(cols[t], []).append(sp.diff(f, t))
        # the intermediates in reverse order (a max-heap of their indices): an
        # intermediate is read only by later ones, so its adjoint is complete when reached
        heap = [-i for i in pending]
        heapq.heapify(heap)
        while heap:
            i = -heapq.heappop(heap)
            bar = sp.Add(*pending.pop(i))
            if bar == 0:
                continue
            if not bar.is_Atom:
                sym = sp.Symbol(f"_b{r}_{i}", real=True)
                defs.append((sym, bar))
                bar = sym
            for t, p in parts[i].items():
                if t in index:
                    k = index[t]
                    if k not in pending:
                        pending[k] = []
                        heapq.heappush(heap, -k)
                    pending[k].append(bar * p)
                else:
                    direct.setdefault(cols[t], []).append(bar * p)
        rows.append([sp.Add(*direct.get(j, ())) for j in range(len(wrt))])
    return defs, sp.Matrix(rows)


def _toposort(items: list[tuple[sp.Symbol, sp.Expr]]) -> list[tuple[sp.Symbol, sp.Expr]]:
    """Definitions reordered so that each follows those it reads (stable DFS)."""
    index = {s: i for i, (s, _) in enumerate(items)}
    deps = [sorted(index[t] for t in e.free_symbols if t in index) for _, e in items]
    done = [False] * len(items)
    out: list[tuple[sp.Symbol, sp.Expr]] = []
    for root in range(len(items)):
        if done[root]:
            continue
        stack = [(root, iter(deps[root]))]
        while stack:
            node, it = stack[-1]
            for d in it:
                if not done[d]:
                    stack.append((d, iter(deps[d])))
                    break
            else:
                stack.pop()
                if not done[node]:
                    done[node] = True
                    out.append(items[node])
    return out


def _prune(
    replacements: list[tuple[sp.Symbol, sp.Expr]], outputs: list[sp.Expr]
) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    needed: set[sp.Symbol] = set()
    for e in outputs:
        needed |= e.free_symbols
    keep = []
    for s, e in reversed(replacements):
        if s in needed:
            keep.append((s, e))
            needed |= e.free_symbols
    keep.reverse()
    return tuple(keep)


@dataclass(frozen=True)
class _Layout:
    """Where each field sits in ``y``, in ``y_triv`` and in the stage vector."""

    rot_offsets: tuple[int, ...]
    rot_triv_offsets: tuple[int, ...]
    vec_indices: tuple[int, ...]
    vec_triv_indices: tuple[int, ...]
    n_triv: int
    #: the algebra's dimension d and the element's matrix entries n_mat (GROUP_SIZES)
    dim: int = 3
    n_mat: int = 9

    @property
    def n_stage(self) -> int:
        return self.dim * len(self.rot_offsets) + len(self.vec_indices)


def group_sizes(system: FirstOrderSystem) -> tuple[int, int]:
    """``(dim, n_mat)`` of the system's group: :data:`sasaki.layouts.GROUP_SIZES`, or for
    a group outside it (a user's) its algebra's, ``extra["algebra"]``."""
    if system.group in GROUP_SIZES:
        return GROUP_SIZES[system.group]
    basis = system.extra["algebra"].basis
    return len(basis), len(basis[0])


def _layout(system: FirstOrderSystem) -> _Layout:
    """Offsets of the group fields (``n_mat`` entries each) and the vector entries."""
    dim, n_mat = group_sizes(system)
    rot_names = [r for r, _ in system.rotations]
    rot_offsets, rot_triv, vec_idx, vec_triv = [], [], [], []
    i = it = 0
    for f, size in system.layout:
        if f in rot_names:
            rot_offsets.append(i)
            rot_triv.append(it)
            it += dim
        else:
            vec_idx.extend(range(i, i + size))
            vec_triv.extend(range(it, it + size))
            it += size
        i += size
    return _Layout(tuple(rot_offsets), tuple(rot_triv), tuple(vec_idx), tuple(vec_triv), it,
                   dim, n_mat)


def _trivialised_stage_jacobian(
    state: tuple[sp.Symbol, ...], Dstage: sp.Matrix, lay: _Layout, basis
) -> sp.Matrix:
    """``dg/dy_triv``: columns ``theta_c`` of each group field, then the vector entries.

    ``Dstage`` is the ``(d k + m) x n`` Jacobian of the stage map in the full
    state; a group field's column ``theta_c`` is ``sum_ij dg/dR_ij (R E_c)_ij``
    with ``E_c`` the algebra's basis matrix (``hat(e_c)`` on SO(3)).
    """
    n_stage = lay.n_stage
    side = basis[0].shape[0]
    stage_jac = sp.zeros(n_stage, lay.n_triv)
    for off, toff in zip(lay.rot_offsets, lay.rot_triv_offsets):
        Rm = sp.Matrix(side, side, state[off : off + lay.n_mat])
        for c in range(lay.dim):
            dR = Rm * basis[c]  # d/dt R exp(t E_c) at t = 0
            for row in range(n_stage):
                acc = sp.S.Zero
                for a in range(lay.n_mat):
                    d = Dstage[row, off + a]
                    if d != 0:
                        acc += d * dR[a]
                stage_jac[row, toff + c] = acc
    for j, jt in zip(lay.vec_indices, lay.vec_triv_indices):
        for row in range(n_stage):
            stage_jac[row, jt] = Dstage[row, j]
    return stage_jac


def group_basis(group: str, system: FirstOrderSystem | None = None) -> tuple[sp.Matrix, ...]:
    """The basis matrices ``E_c`` of the algebra of ``group`` (SO(3): ``hat(e_c)``; a
    group outside :data:`sasaki.layouts.GROUP_SIZES`: ``system.extra["algebra"]``'s)."""
    if group not in GROUP_SIZES and system is not None:
        return tuple(sp.Matrix(E) for E in system.extra["algebra"].basis)
    if group == "SO3":
        return tuple(hat(sp.Matrix([int(i == c) for i in range(3)])) for c in range(3))
    from ..lie.instances import ALGEBRAS

    return tuple(sp.Matrix(E) for E in ALGEBRAS[group]().basis)


_Blocks = dict[str, tuple[tuple[int, ...], list[tuple[int, sp.Expr]]]]


@counted("jacobians")
def _blocks(system: FirstOrderSystem, lay: _Layout) -> tuple[_Blocks, list]:
    """Every function's shape and ``(flat index, expression)`` entries, before CSE,
    and the intermediates the Jacobians add (``extra["named_jacobian"]``: true
    for :func:`jacobian_named`, ``"reverse"`` for :func:`jacobian_reverse`).

    Matrices list only their structurally nonzero entries.
    """
    state = tuple(system.state)
    n = len(state)
    vec_idx = list(lay.vec_indices)
    rhs = [sp.sympify(e) for e in system.rhs]
    omegas = [sp.sympify(w) for _, om in system.rotations for w in om]
    stage = omegas + [rhs[j] for j in vec_idx]

    # exact Jacobian of (rhs, omegas) with respect to the full state
    inter = list(system.intermediates)
    added: list = []
    mode = system.extra.get("named_jacobian")
    if inter and mode == "reverse":
        added, D = jacobian_reverse(inter, rhs + omegas, state)
    elif inter and mode:
        added, D = jacobian_named(inter, rhs + omegas, state)
    elif inter:
        D = jacobian_through(inter, rhs + omegas, state)
    else:
        D = forward_jacobian(rhs + omegas, state)
    jac = D[:n, :]
    Dstage = sp.Matrix.vstack(D[n:, :], D[vec_idx, :]) if vec_idx else D[n:, :]
    stage_jac = _trivialised_stage_jacobian(state, Dstage, lay,
                                            group_basis(system.group, system))

    blocks: _Blocks = {
        "rhs": ((n,), list(enumerate(rhs))),
        "jac": ((n, n), [(a, e) for a, e in enumerate(jac) if e != 0]),
        "stage": ((lay.n_stage,), list(enumerate(stage))),
        "stage_jac": (
            (lay.n_stage, lay.n_triv),
            [(a, e) for a, e in enumerate(stage_jac) if e != 0],
        ),
    }
    if system.extra.get("outputs"):
        outs = [sp.sympify(e) for _, v in system.extra["outputs"] for e in v]
        blocks["outputs"] = ((len(outs),), list(enumerate(outs)))
    return blocks, added


@counted("cse")
def _cse(
    intermediates: list[tuple[sp.Symbol, sp.Expr]], flat: list[sp.Expr]
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """THE one canonical CSE pass: ``(replacements, reduced flat outputs)``.

    The definitions of the intermediates go through the same pass and then
    join the replacements, reordered so that each follows what it reads.
    """
    replacements, reduced = sp.cse(
        [e for _, e in intermediates] + flat,
        symbols=sp.numbered_symbols("x", real=True),
        order="canonical",
    )
    if intermediates:
        defs = [(s, reduced[q]) for q, (s, _) in enumerate(intermediates)]
        replacements = _toposort(list(replacements) + defs)
        reduced = reduced[len(intermediates) :]
    return replacements, reduced


def _param_slots(system: FirstOrderSystem) -> dict[sp.Symbol, tuple[str, int]]:
    """Parameter symbol -> (param name, flat index) of its first occurrence."""
    slots: dict[sp.Symbol, tuple[str, int]] = {}
    for p in system.params:
        for a, s in enumerate(p.symbols):
            if isinstance(s, sp.Symbol) and s not in slots:
                slots[s] = (p.name, a)
    return slots


def _function_data(
    name: str,
    shape: tuple[int, ...],
    outs: tuple[tuple[int, sp.Expr], ...],
    data: CodegenData,
) -> FunctionData:
    """One function: the replacements its outputs need and the inputs it reads."""
    index = {s: i for i, s in enumerate(data.system.state)}
    reps = _prune(data.replacements, [e for _, e in outs])
    free: set[sp.Symbol] = set()
    for _, e in reps:
        free |= e.free_symbols
    for _, e in outs:
        free |= e.free_symbols
    return FunctionData(
        name=name,
        shape=shape,
        replacements=reps,
        outputs=outs,
        state_used=tuple(sorted(index[s] for s in free if s in index)),
        params_used=tuple(
            sorted((s for s in free if s in data.param_slots), key=lambda s: s.name)
        ),
    )


def prepare(system: FirstOrderSystem) -> CodegenData:
    """Jacobians, the single canonical CSE pass, and per-function pruning."""
    lay = _layout(system)
    blocks, added = _blocks(system, lay)
    names = function_names(system)
    flat = [e for fname in names if fname in blocks for _, e in blocks[fname][1]]
    replacements, reduced = _cse(list(system.intermediates) + added, flat)
    data = CodegenData(
        system=system,
        n=len(system.state),
        n_triv=lay.n_triv,
        n_stage=lay.n_stage,
        rot_offsets=lay.rot_offsets,
        rot_triv_offsets=lay.rot_triv_offsets,
        vec_indices=lay.vec_indices,
        vec_triv_indices=lay.vec_triv_indices,
        param_slots=_param_slots(system),
        replacements=replacements,
    )
    pos = 0
    for fname in names:
        if fname not in blocks:
            continue
        shape, entries = blocks[fname]
        outs = tuple((a, reduced[pos + q]) for q, (a, _) in enumerate(entries))
        pos += len(entries)
        data.functions[fname] = _function_data(fname, shape, outs, data)
    if "stage_switch" in names:
        data.functions["stage_switch"] = _stage_switch(data)
    return data


def _stage_switch(data: CodegenData) -> FunctionData:
    """``stage`` and the :data:`SWITCH_OUTPUT` entries of ``outputs``, as already
    reduced by the one CSE pass (no new expression, so no new rounding)."""
    off = _output_offset(data.system, SWITCH_OUTPUT)
    size = len(dict(data.system.extra["outputs"])[SWITCH_OUTPUT])
    out = dict(data.functions["outputs"].outputs)
    outs = data.functions["stage"].outputs + tuple(
        (data.n_stage + i, out[off + i]) for i in range(size))
    return _function_data("stage_switch", (data.n_stage + size,), outs, data)
