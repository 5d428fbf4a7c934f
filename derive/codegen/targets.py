"""The code-generation targets (numpy, C): a config, a printer, and the context its templates get.

A target turns the target-independent :class:`~.core.CodegenData` into a
jinja context (strings only; the templates do no symbolic work).  The same
:class:`~.core.CodegenData` (hence the same CSE) feeds every target.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from sasaki.layouts import OUTPUTS
from sasaki.tableaux import DOP853

from .core import C_ONLY, CodegenData, group_sizes
from .kernel_constants import kernel_context
from .printers import SasakiC99Printer, SasakiNumPyPrinter

__all__ = ["NumpyConfig", "CConfig", "NumpyTarget", "CTarget", "TARGETS"]


@dataclass(frozen=True)
class NumpyConfig:
    """numpy target: one module per system, ``numpy_<name>.py``."""

    template: str = "numpy/system.py.jinja"
    file_pattern: str = "numpy_{name}.py"


@dataclass(frozen=True)
class CConfig:
    """C99 target: ``c_<name>.c`` (self-contained) and ``c_<name>.h``.

    The source inlines the kernels of ``templates/c/kernels/`` and names, in
    its opening comment, the flags the runtime compiles it with
    (:data:`sasaki.c_source.DEFAULT_CFLAGS`).
    """

    templates: tuple[tuple[str, str], ...] = (
        ("c/system.c.jinja", "c_{name}.c"),
        ("c/system.h.jinja", "c_{name}.h"),
    )


#: the C kernel of the group seam each system includes, by its group (``grp_*``,
#: ``GRP_DIM``, ``GRP_NMAT``; the Python twins are :class:`sasaki.group.SO3`, ...)
GROUP_HEADERS = {"SO3": "group_so3.h", "SE3": "group_se3.h", "SE2": "group_se2.h"}
#: the header of the SO(3) systems
GROUP_HEADER = GROUP_HEADERS["SO3"]


def _state_reads(data: CodegenData, used) -> list[tuple[str, int]]:
    return [(str(data.system.state[i]), i) for i in used]


def _param_reads(data: CodegenData, used) -> list[tuple[str, str, int]]:
    out = []
    for s in used:
        pname, a = data.param_slots[s]
        out.append((str(s), pname, a))
    return out


def _packed_offsets(data: CodegenData) -> dict[str, int]:
    """Offsets of each parameter in the packed parameter array of the C code."""
    off, out = 0, {}
    for p in data.system.params:
        out[p.name] = off
        size = 1
        for d in p.shape:
            size *= d
        off += size
    out["__size__"] = off
    return out


def _tableau_context(tab) -> dict:
    """The tableau as printed literals (``repr``: 17 digits, round-trip exact)."""
    return {
        "name": tab.name,
        "order": tab.order,
        "stages": tab.stages,
        # per stage (then the weights b): the nonzero (j, a_ij), for the unrolled combinations
        "nz": [[(j, repr(float(x))) for j, x in enumerate(row) if x != 0.0]
               for row in list(tab.a) + [tab.b]],
    }


def _rows(outputs, n_rows: int, n_cols: int) -> list[tuple[int, list[tuple[int, int]]]]:
    """Per row of a row-major ``n_rows x n_cols`` matrix: its nonzeros ``(flat index, column)``."""
    rows: list[list[tuple[int, int]]] = [[] for _ in range(n_rows)]
    for a, _ in outputs:
        rows[a // n_cols].append((a, a % n_cols))
    return [(i, sorted(r)) for i, r in enumerate(rows)]


def _rotation_free(data: CodegenData) -> bool:
    """True if the stage map reads no rotation entry (a left-invariant system).

    The RKMK kernel then skips the stage rotations and their tangents: only
    the algebra increments enter the stage map (``templates/c/kernels/rkmk.h``).
    """
    n_mat = group_sizes(data.system)[1]
    rot = {o + k for o in data.rot_offsets for k in range(n_mat)}
    return not any(i in rot for i in data.functions["stage"].state_used)


@dataclass
class _Target:
    printer: object = None
    config: object = None

    def code(self, e: sp.Expr) -> str:
        """``e`` printed, once per target: the functions share most replacements
        (``jac``'s include ``rhs``'s), and printing is a pure function of the
        expression (equal sympy expressions have the same structure)."""
        printed = self.__dict__.setdefault("_printed", {})
        text = printed.get(e)
        if text is None:
            text = printed[e] = self.printer.doprint(e)
        return text

    def function_names(self, data: CodegenData) -> tuple[str, ...]:
        """The functions this target prints: all of them."""
        return data.function_names

    def function_context(self, data: CodegenData, fname: str) -> dict:
        f = data.functions[fname]
        return {
            "name": fname,
            "shape": f.shape,
            "size": f.size,
            "state_reads": _state_reads(data, f.state_used),
            "param_reads": _param_reads(data, f.params_used),
            "replacements": [(str(s), self.code(e)) for s, e in f.replacements],
            "outputs": [(a, self.code(e)) for a, e in f.outputs],
            "nonzero": [a for a, _ in f.outputs],
        }

    def context(self, data: CodegenData) -> dict:
        sysm = data.system
        return {
            "name": sysm.name,
            "label": sysm.label,
            "doc": sysm.doc,
            "layout": [(f, s) for f, s in sysm.layout],
            "params": [(p.name, tuple(p.shape)) for p in sysm.params],
            "scalar_params": list(data.scalar_params),
            "matrix_params": list(data.matrix_params),
            "packed": _packed_offsets(data),
            "n": data.n,
            "n_triv": data.n_triv,
            "n_stage": data.n_stage,
            "rotations": [r for r, _ in sysm.rotations],
            "rot_offsets": list(data.rot_offsets),
            "rot_triv_offsets": list(data.rot_triv_offsets),
            "vec_indices": list(data.vec_indices),
            "vec_triv_indices": list(data.vec_triv_indices),
            "functions": {fn: self.function_context(data, fn) for fn in self.function_names(data)},
            "outputs": [(f, size) for f, size in OUTPUTS.get(sysm.name, ())],
            "rk": _tableau_context(DOP853),
            "rot_free": _rotation_free(data),
            "stage_jac_rows": _rows(data.functions["stage_jac"].outputs, data.n_stage, data.n_triv),
            "group": sysm.group,
            "group_dim": group_sizes(sysm)[0],
            "group_nmat": group_sizes(sysm)[1],
            # a user's group has no C header: its code is numpy only
            "group_header": GROUP_HEADERS.get(sysm.group),
        }


@dataclass
class NumpyTarget(_Target):
    printer: object = field(default_factory=SasakiNumPyPrinter)
    config: NumpyConfig = field(default_factory=NumpyConfig)

    def function_context(self, data: CodegenData, fname: str) -> dict:
        """Adds ``dels``: temporaries dead after each replacement line.

        Deleting dead arrays keeps the working set of a batch block small
        (in cache) instead of holding every CSE temporary until the return.
        """
        ctx = super().function_context(data, fname)
        f = data.functions[fname]
        needed_at_end: set = set()
        for _, e in f.outputs:
            needed_at_end |= e.free_symbols
        last: dict = {}
        for i, (_, e) in enumerate(f.replacements):
            for s in e.free_symbols:
                last[s] = i
        rep_syms = {s for s, _ in f.replacements}
        dels: list[list[str]] = [[] for _ in f.replacements]
        for s, i in last.items():
            if s in rep_syms and s not in needed_at_end:
                dels[i].append(str(s))
        pos = {str(s): i for i, (s, _) in enumerate(f.replacements)}
        ctx["dels"] = [sorted(d, key=pos.__getitem__) for d in dels]
        return ctx

    def function_names(self, data: CodegenData) -> tuple[str, ...]:
        """All but :data:`~.core.C_ONLY` (what only the C kernels call)."""
        return tuple(f for f in data.function_names if f not in C_ONLY)

    def files(self, name: str) -> list[tuple[str, str]]:
        return [(self.config.template, self.config.file_pattern.format(name=name))]




def _stage_jac_from_jac(data: CodegenData, code) -> dict | None:
    """On a group other than SO(3): ``stage_jac`` as a gather from ``jac``, or None.

    The stage map of a left-invariant group system reads no entry of ``g``, so
    its trivialised Jacobian is a block of ``jac`` (the rows of the vector
    entries, their columns) and the rows of ``W0``'s constant ones: printed
    on its own it repeats the whole derivative chain of ``jac``, half of the
    C file.  Returns ``{"src": jac indices, "dst": stage_jac indices,
    "const": [(stage_jac index, C code)]}`` when every nonzero entry of
    ``stage_jac`` is a number or, after the one CSE pass, the same reduced
    expression as an entry of ``jac`` (so the copy is bit for bit what the
    printed entry computes); else None, and the template prints it in full.

    A stage map that reads a group field (a closed loop's error ``g^-1 g_d``)
    has that field's columns ``theta_c`` as their definition in ``jac``'s
    entries, ``sum_a jac[row, a] (g E_c)_a`` (:func:`.core.
    _trivialised_stage_jacobian`), C code reading ``full`` and ``y``.
    """
    if data.system.group == "SO3":
        return None
    where = {}
    for a, e in data.functions["jac"].outputs:
        where.setdefault(e, a)
    src, dst, const = [], [], []
    for a, e in data.functions["stage_jac"].outputs:
        if e.is_Number:
            const.append((a, code(e)))
        elif e in where:
            src.append(where[e])
            dst.append(a)
        else:
            combo = _group_column(data, a)
            if combo is None:
                return None
            const.append((a, code(combo)))
    return {"src": src, "dst": dst, "const": const}


def _group_column(data: CodegenData, a: int) -> sp.Expr | None:
    """Entry ``a`` of ``stage_jac`` in a group field's column, from ``jac``'s
    entries (symbols ``full[i]``) and the state (``y[i]``), or None when it is
    not in such a column of a vector row."""
    from .core import group_basis

    row, ct = divmod(a, data.n_triv)
    n_om = data.n_triv - len(data.vec_indices)  # the stage's omega rows, d per group field
    dim = n_om // max(len(data.rot_offsets), 1)
    fields = [k for k, t in enumerate(data.rot_triv_offsets) if t <= ct < t + dim]
    if not fields or row < n_om:
        return None
    off, c = data.rot_offsets[fields[0]], ct - data.rot_triv_offsets[fields[0]]
    basis = group_basis(data.system.group, data.system)
    side = basis[0].shape[0]
    R = sp.Matrix(side, side, [sp.Symbol(f"y[{off + i}]", real=True) for i in range(side * side)])
    dR = R * basis[c]
    r = data.vec_indices[row - n_om]
    nonzero = {i for i, _ in data.functions["jac"].outputs}
    out = sp.S.Zero
    for i, d in enumerate(dR):
        if d != 0 and r * data.n + off + i in nonzero:
            out += sp.Symbol(f"full[{r * data.n + off + i}]", real=True) * d
    return out if out != 0 else None


@dataclass
class CTarget(_Target):
    printer: object = field(default_factory=SasakiC99Printer)
    config: CConfig = field(default_factory=CConfig)

    def context(self, data: CodegenData) -> dict:
        """Adds ``shoot`` (the shooting kernel needs one group field, at offset 0)
        and the kernels' statuses and CF4 coefficients
        (:func:`.kernel_constants.kernel_context`); ``group_header`` (the kernel of
        the group seam, :data:`GROUP_HEADERS`) is in every target's context."""
        ctx = super().context(data)
        if ctx["group_header"] is None:
            raise ValueError(f"{data.system.name}: the group {data.system.group!r} has no C "
                             "kernel header (GROUP_HEADERS); render its numpy target only")
        ctx["shoot"] = list(data.rot_offsets) == [0]
        ctx["stage_jac_from_jac"] = _stage_jac_from_jac(data, self.code)
        ctx.update(kernel_context())
        return ctx

    def files(self, name: str) -> list[tuple[str, str]]:
        return [(t, pat.format(name=name)) for t, pat in self.config.templates]


#: name -> target class: what :func:`sasaki.derive.codegen.render` renders, in this order
#: (a new target is registered here; its templates are ``templates/<name>/``)
TARGETS: dict[str, type[_Target]] = {"numpy": NumpyTarget, "c": CTarget}
