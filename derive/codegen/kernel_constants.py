"""The numbers the system-independent C kernels are rendered with, from their one home.

``templates/c/kernel_constants.c.jinja`` prints them ahead of the kernels of
``templates/c/kernels/`` in every generated ``c_<name>.c``:

* the return statuses, :class:`sasaki.status.Status` (``STATUS_<NAME>``);
* CF4's coefficients, :data:`sasaki.tableaux.CF4`: the rotation exponents of
  its stages and output factors and the RK4 weights of its vector parts
  (``CF4_S2`` .. ``CF4_OV``, the arrays ``kernels/cf4.h`` reads).

Literals are ``repr`` of the doubles (17 significant digits at most,
round-trip exact), as the DOP853 tableau of the RKMK kernel
(:func:`.targets._tableau_context`).  :func:`render` gives the block on its
own, for compiling the kernels without a system (``tests/c/kernel_harness.c``).
"""
from __future__ import annotations

from sasaki.status import c_defines
from sasaki.tableaux import CF4, CommutatorFree

__all__ = ["kernel_context", "cf4_arrays", "render", "TEMPLATE"]

#: the template of the block (included by ``templates/c/system.c.jinja``)
TEMPLATE = "c/kernel_constants.c.jinja"

# The stage bases cf4.h's cf4_step_from is written for: stages 2 and 3 start
# from the step's start, stage 4 from stage 2; then two output factors.
_BASES = (0, 0, 1)
_OUTPUT_FACTORS = 2


def _literal(x: float) -> str:
    return repr(float(x))


def cf4_arrays(method: CommutatorFree = CF4) -> list[tuple[str, str, list[str]]]:
    """``(C name, what it is, literals)`` of the coefficient arrays of ``kernels/cf4.h``.

    Raises
    ------
    ValueError
        If ``method`` does not have the structure the kernel's step is written
        for (bases 0, 0, 1; two output factors; stages 2 and 3 with one
        coefficient array for their rotation and vector parts).
    """
    bases = tuple(base for base, _ in method.stages)
    if bases != _BASES or len(method.output) != _OUTPUT_FACTORS:
        raise ValueError(f"{method.name}: cf4.h steps with the stage bases {_BASES} and "
                         f"{_OUTPUT_FACTORS} output factors, got {bases} and "
                         f"{len(method.output)}; rewrite cf4_step_from for it")
    a = method.rk.a
    for i in (1, 2):
        if list(method.stages[i - 1][1]) != list(a[i]):
            raise ValueError(f"{method.name}: stage {i + 1}'s rotation exponents differ from "
                             f"row {i} of its RK4 tableau, but cf4.h uses one array for both")

    def lits(row) -> list[str]:
        return [_literal(x) for x in row]

    return [
        ("CF4_S2", "stage 2, rotation and vector: rk.a[1]", lits(method.stages[0][1])),
        ("CF4_S3", "stage 3, rotation and vector: rk.a[2]", lits(method.stages[1][1])),
        ("CF4_S4R", "stage 4's rotation, after stage 2's factor", lits(method.stages[2][1])),
        ("CF4_S4V", "stage 4's vector part: rk.a[3]", lits(a[3])),
        ("CF4_O1", "the first output factor", lits(method.output[0])),
        ("CF4_O2", "the second output factor", lits(method.output[1])),
        ("CF4_OV", "the vector part's weights: rk.b", lits(method.rk.b)),
    ]


def kernel_context() -> dict:
    """The template context of :data:`TEMPLATE`: ``statuses`` and ``cf4``."""
    return {"statuses": c_defines(), "cf4": cf4_arrays()}


def render() -> str:
    """The block :data:`TEMPLATE` renders, as every generated ``c_<name>.c`` holds it."""
    from . import environment

    return environment().get_template(TEMPLATE).render(**kernel_context())
