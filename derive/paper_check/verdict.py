"""Readings of a printed system and the verdict they give.

Verdicts:

``MATCHES``
    the literal reading has zero residual at every checked state;
``MATCHES_UNDER_CONVENTION``
    the literal reading fails but a named convention change (identification
    of ``y`` with ``zeta``, sign of ``R``, ``eps`` versus ``eps^2``) has zero
    residual;
``DIFFERS``
    no convention reading holds; the corrected equation is computed
    (:mod:`.correction`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import sympy as sp

from .canonical import equation_latex, weight_of
from .flow import Context, Flow, flow_leaves, max_abs, residuals
from .vocabulary import Printed, leaves, sort_key

N_POINTS = 20  # exact random states per reading and inertia
#: Inertias of covariant checks: two full rational J (nabla R != 0) and J = I.
COVARIANT_KEYS = ("rational0", "rational1", "identity")
T2_KEYS = ("rational0", "rational1", "identity")

#: ``names of the differing equations -> corrected equations``.
Fitter = Callable[[list[str]], list[Printed]]


@dataclass
class Reading:
    """One reading of a printed system: how its leaves map to the derivation.

    ``convention``: a convention change (may give MATCHES_UNDER_CONVENTION);
    ``literal``: the paper's own reading.
    """

    name: str
    convention: bool
    contexts: list[Context]
    eqs: tuple[Printed, ...]
    literal: bool = False


def context(
    deriv, base: dict, eqs: Sequence[Printed], top_override=None, extra: Sequence = ()
) -> Context:
    """The leaves of ``eqs`` (and ``extra``) on the flow of ``deriv``, symbols by ``base``."""
    flow = Flow(deriv, top_override)
    need = set(extra)
    for e in eqs:
        need |= leaves(e.expr)
    return Context(
        flow_leaves(flow, base, sorted(need, key=sort_key)), deriv.space.inertia, deriv.inertia_key
    )


def scan(reading: Reading, seed: int) -> tuple[dict, dict]:
    """Residuals of a reading over all of its contexts: (first residuals, nonzero per eq)."""
    first, bad = None, {e.name: False for e in reading.eqs}
    for k, ctx in enumerate(reading.contexts):
        f, b = residuals(reading.eqs, ctx, seed + 7 * k, N_POINTS, stop=True)
        if first is None:
            first = f
        for n, x in b.items():
            bad[n] = bad[n] or x
        if any(bad.values()):
            break
    return first, bad


def _fmt(first: dict) -> str:
    return str(max_abs(first.values()))


def _readings_detail(readings: Sequence[Reading], scans: dict) -> dict:
    detail: dict = {
        "readings": {
            r.name: {
                "convention": r.convention,
                "literal": r.literal,
                "residual": _fmt(scans[r.name][0]),
                "differs": sorted(n for n, b in scans[r.name][1].items() if b),
                "inertias": [c.inertia_key for c in r.contexts],
            }
            for r in readings
        }
    }
    if len(readings) > 1:
        lit = next(r for r in readings if r.literal)
        detail["equation_holds_under"] = {
            e.name: [r.name for r in readings if not scans[r.name][1][e.name]] for e in lit.eqs
        }
    return detail


def set_corrected(result: dict, fixed: Sequence[Printed]) -> None:
    """Record the corrected equations in a result."""
    result["corrected_latex"] = r" \\ ".join(equation_latex(e) for e in fixed)
    result["detail"]["corrected_equations"] = {e.name: equation_latex(e) for e in fixed}


def verdict(
    label: str,
    readings: list[Reading],
    seed: int,
    fitter: Fitter | None = None,
    extra_detail: dict | None = None,
    paper_latex: str = "",
) -> dict:
    """The result of ``label`` from its readings (literal first).

    Keys: ``label, verdict, convention, residual, corrected_latex,
    paper_latex, detail``; ``fitter`` computes the corrected equations of a
    DIFFERS.
    """
    scans = {r.name: scan(r, seed) for r in readings}
    lit = next(r for r in readings if r.literal)
    first, bad = scans[lit.name]
    detail = _readings_detail(readings, scans)
    if extra_detail:
        detail.update(extra_detail)
    out = {
        "label": label,
        "verdict": "MATCHES",
        "convention": "",
        "residual": _fmt(first),
        "corrected_latex": "",
        "paper_latex": paper_latex,
        "detail": detail,
    }
    if not any(bad.values()):
        return out
    conv = [r for r in readings if r.convention and not any(scans[r.name][1].values())]
    if conv:
        out["verdict"] = "MATCHES_UNDER_CONVENTION"
        out["convention"] = conv[0].name
        return out
    out["verdict"] = "DIFFERS"
    if fitter is not None:
        set_corrected(out, fitter([n for n, b in bad.items() if b]))
    return out


def printed_latex(eqs: Sequence[Printed]) -> str:
    """The one-line LaTeX of the printed equations, joined as the report shows them."""
    return r" \\ ".join(e.latex for e in eqs)


def term_weights(eqs: Sequence[Printed], w: dict[sp.Symbol, int], distinct: bool = True) -> dict:
    """Equation name -> the time-rescaling weights of its printed terms."""

    def ws(e):
        got = [weight_of(t, w) for t in (*e.lhs, *e.rhs)]
        return sorted(set(got)) if distinct else got

    return {e.name: ws(e) for e in eqs}
