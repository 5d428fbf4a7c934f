"""Baselines of ``benchmarks/bench_se3.py``, outside the package ``sasaki``.

- :mod:`.cost`: the covariant acceleration cost ``1/2 int |W1|_I^2`` of any
  sampled SE(3) curve, computed from its samples alone, the same way for every
  method;
- :mod:`.geomstats_se3`: geomstats' left-invariant ``exp``/``log`` on
  ``SpecialEuclidean(3)`` in our twist conventions, its convergence judged by
  re-exponentiation;
- :mod:`.belta_kumar`: Belta & Kumar's projection method for the minimum
  acceleration motion;
- :mod:`.naive_spline`: scipy's ``RotationSpline`` with a ``CubicSpline`` of the
  position.
"""
