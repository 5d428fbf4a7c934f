"""The paper check: every equation the paper prints, transcribed and judged.

Each system of equations that Camarinha & Goodman print for the functionals
of :mod:`sasaki.derive.functionals` is transcribed *exactly as printed*
(typos included) in :mod:`.transcriptions`, as sympy expressions in the
small vocabulary of unevaluated operators of :mod:`.vocabulary`.

A verdict is *computed* against the derivation of :mod:`sasaki.derive.pipeline`:
at exact random rational states (:mod:`sasaki.derive.exact`) each printed
quantity is evaluated from the derived first-order system (:mod:`.flow`,
:mod:`.evaluate`) and the residual ``lhs - rhs`` of each printed equation is
exactly zero or not.  The translation to the trivialised algebra is that of
:mod:`sasaki.layouts` (cited there): ``nabla^k_{q'} q' -> W_k``, ``v ->
eta``, ``y -> zeta`` (``y = R zeta^``), ``V -> Lambda``, ``Y -> Upsilon``;
for the 2-jet lift ``v = q'``, ``y = 1/2 nabla_{q'} q'`` (:mod:`.corollary`).

The verdicts (:mod:`.verdict`) are ``MATCHES``, ``MATCHES_UNDER_CONVENTION``
(a named convention change has zero residual) and ``DIFFERS``; for the last
the corrected equation is computed by exact fitting (:mod:`.correction`,
:mod:`sasaki.derive.fitting`) and verified at fresh states.  The ten checks
and their readings are in :mod:`.checks`; :func:`run` and
:func:`to_markdown` (:mod:`.report`) give ``generated/paper_check.*``.

Modules, in the order of the idea:

* :mod:`.vocabulary` -- operators, symbols, :class:`Printed`, term helpers;
* :mod:`.transcriptions` -- the printed equations, as data;
* :mod:`.evaluate` -- exact and symbolic evaluation;
* :mod:`.flow` -- the leaves on the derived flow, exact residuals;
* :mod:`.canonical` -- canonical form, LaTeX, corrected layout;
* :mod:`.correction` -- the term libraries and the corrected equations;
* :mod:`.verdict` -- readings and verdicts;
* :mod:`.checks`, :mod:`.corollary` -- the ten checks;
* :mod:`.report` -- running them, the markdown table.
"""

from __future__ import annotations

from .canonical import canonical, equation_latex
from .checks import CHECKS, LABELS
from .evaluate import as_matrix, evaluate
from .report import check, run, to_markdown
from .transcriptions import PRINTED_HAT, SYSTEMS
from .vocabulary import Printed, Rc, cross, d, dR, leaves, nabla, nabla_so3

__all__ = [
    "cross",
    "Rc",
    "dR",
    "nabla_so3",
    "nabla",
    "d",
    "Printed",
    "SYSTEMS",
    "PRINTED_HAT",
    "CHECKS",
    "LABELS",
    "check",
    "run",
    "to_markdown",
    "evaluate",
    "as_matrix",
    "equation_latex",
    "canonical",
    "leaves",
]
