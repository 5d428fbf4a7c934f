"""The theory check: the paper's general-manifold results, judged from first principles.

The paper check (:mod:`sasaki.derive.paper_check`) judges every printed
equation on SO(3) with a left-invariant metric, one homogeneous example.
This package judges the results the paper states for an *arbitrary*
Riemannian manifold (section II, "Connection Maps") on manifolds that share
no symmetry with SO(3), with none of the engine's SO(3) machinery: a second,
independent route to the same verdicts.

Everything is exact (rationals) and evaluated at random points, never
expanded as a function on the manifold or on its bundles:

* :mod:`.series` -- truncated polynomials over ``QQ`` in the displacements;
* :mod:`.manifolds` -- the test metrics ``S2``, ``H2``, a graph surface, a 3-manifold,
  and SE(2) with a left-invariant metric coupling rotation and translation;
* :mod:`.geometry` -- Christoffel symbols, curvature, ``nabla R``, covariant derivatives;
* :mod:`.bundle` -- ``TM`` and ``T^(2)M`` in coordinates: adapted families,
  ``K``, ``K1``, ``K2``, ``J`` from their definitions, the Sasaki metrics and
  their geodesic accelerations;
* :mod:`.transcriptions` -- the paper's equations as data, and corrections;
* :mod:`.claims` -- each claim as residuals at one point;
* :mod:`.catalog` -- the claims, their references and SO(3) counterparts;
* :mod:`.report` -- verdicts, ``generated/theory_check.{json,md}``.
"""

from __future__ import annotations

from .catalog import CLAIMS, LABELS
from .report import check, run, to_json, to_markdown

__all__ = ["CLAIMS", "LABELS", "check", "run", "to_json", "to_markdown"]
