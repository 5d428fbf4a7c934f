"""Left-invariant geometry on any matrix Lie group, exact (sympy).

The generic algebra behind the pipeline on every matrix Lie group; the SO(3)
pipeline (:mod:`sasaki.derive.so3`) is one instance, checked term by term
(``tests/test_lie_derive.py``).

* :mod:`.algebra` -- :class:`LieAlgebra`: structure constants, ``ad``, the
  bracket, ``hat``/``vee``/``Ad`` for a matrix basis; :func:`from_matrices`,
  :func:`from_structure_constants`;
* :mod:`.instances` -- :func:`so3`, :func:`se3` (twists ``(omega, v)``),
  :func:`se2` (``(omega, v_x, v_y)``), body frame, with their conventions;
* :mod:`.metric` -- :class:`Metric` (SPD ``I`` and ``I^-1``, exact) and the
  named metrics :func:`rigid_body` (with ``offset=``), :func:`kirchhoff`;
* :mod:`.connection` -- :class:`LeftInvariant`: ``<,>``, ``nabla``, ``R``.
"""

from sasaki.derive.lie.algebra import LieAlgebra, from_matrices, from_structure_constants
from sasaki.derive.lie.connection import LeftInvariant
from sasaki.derive.lie.instances import se2, se3, so3
from sasaki.derive.lie.metric import (
    Metric,
    identity_metric,
    kirchhoff,
    rigid_body,
    spd,
    symbolic_metric,
)

__all__ = [
    "LieAlgebra",
    "from_matrices",
    "from_structure_constants",
    "so3",
    "se3",
    "se2",
    "Metric",
    "spd",
    "identity_metric",
    "symbolic_metric",
    "rigid_body",
    "kirchhoff",
    "LeftInvariant",
]
