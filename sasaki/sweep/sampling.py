"""The points of a sweep, generated on demand for any range of point ids.

A spec's points are never held as a list: :class:`GridPoints` maps an id to
its axis values by mixed-radix arithmetic (the first axis varying slowest),
and :class:`RandomPoints` generates the unit samples of ids ``[a, b)`` alone
(``uniform``: the generator advanced by ``a * dim`` draws; ``sobol``:
``qmc.Sobol.fast_forward(a)``).  Both give, point for point, what the full
materialisation gives (``np.linspace``/``np.geomspace`` values of a grid
range, ``rng.random((n, dim))``, ``qmc.Sobol.random(n)``); a Latin hypercube
is a permutation of all its strata, so its unit samples are made whole on first
use, at most :data:`MAX_LHS` of them.

Both are read-only sequences of ``{axis: value}`` dicts (``len``, an index,
a slice, iteration; :meth:`Points.take` for a range of ids) and pickle without
the samples they cache.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

__all__ = ["Points", "GridPoints", "RandomPoints", "spaced", "MAX_LHS", "MAX_SOBOL"]

#: the most points of a Latin hypercube (its unit samples are held whole: 8 bytes a
#: point and axis)
MAX_LHS = 10**6
#: the points of scipy's Sobol sequence (its direction numbers have 30 bits)
MAX_SOBOL = 2**30
#: ids generated at a time when a sequence is iterated
_CHUNK = 4096


def spaced(lo: float, hi: float, n: int, spacing: str, j: np.ndarray) -> np.ndarray:
    """Values ``j`` of ``np.linspace(lo, hi, n)`` (``spacing="lin"``) or of
    ``np.geomspace(lo, hi, n)`` (``"log"``), bit for bit, without the others.

    ``geomspace`` is ``10 ** linspace(log10 lo, log10 hi)`` with its ends set to
    ``lo`` and ``hi``; ``linspace`` is ``j * step + lo`` with its last value ``hi``.
    """
    j = np.asarray(j, dtype=np.int64)
    a, b = (np.log10(lo), np.log10(hi)) if spacing == "log" else (lo, hi)
    y = j.astype(np.float64)
    if n > 1:
        y = y * ((b - a) / (n - 1)) + a
        y[j == n - 1] = b
    else:
        y = y * (b - a) + a
    if spacing == "log":
        y = np.power(10.0, y)
        y[j == 0] = lo
        if n > 1:
            y[j == n - 1] = hi
    return y


class Points(Sequence):
    """The points of a sweep: ``{axis: value}`` per point id (see the module doc)."""

    axes: tuple[str, ...]
    #: the number of points (an attribute here, not ``Sequence.count``'s method)
    count: int  # type: ignore[assignment]

    def __len__(self) -> int:
        return self.count

    def take(self, start: int, stop: int) -> list[dict]:
        """The points of ids ``start`` to ``stop - 1``."""
        start, stop = max(0, start), min(stop, self.count)
        return self._take(start, stop) if start < stop else []

    def items(self, ids: Sequence[int]) -> list[tuple[int, dict]]:
        """``(id, point)`` for each of ``ids``, generated a run of consecutive ids at a time."""
        out: list[tuple[int, dict]] = []
        k = 0
        while k < len(ids):
            j = k
            while j + 1 < len(ids) and ids[j + 1] == ids[j] + 1:
                j += 1
            out += zip(ids[k:j + 1], self.take(ids[k], ids[j] + 1))
            k = j + 1
        return out

    def __getitem__(self, i):
        if isinstance(i, slice):
            ids = range(self.count)[i]
            if ids.step == 1:
                return self.take(ids.start, ids.stop)
            return [self[k] for k in ids]
        k = int(i) + (self.count if int(i) < 0 else 0)
        if not 0 <= k < self.count:
            raise IndexError(f"point id {i} is not in 0..{self.count - 1}")
        return self._take(k, k + 1)[0]

    def __iter__(self) -> Iterator[dict]:
        for a in range(0, self.count, _CHUNK):
            yield from self.take(a, a + _CHUNK)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence):
            return NotImplemented
        return len(other) == len(self) and all(p == q for p, q in zip(self, other))

    __hash__ = None  # type: ignore[assignment]

    def axis_types(self) -> dict[str, str]:
        """Axis -> ``"float"`` if every value is a number, else ``"str"`` (as JSON)."""
        return dict.fromkeys(self.axes, "float")

    def _take(self, start: int, stop: int) -> list[dict]:  # pragma: no cover - abstract
        raise NotImplementedError


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class GridPoints(Points):
    """The full product of grid axes, the first varying slowest.

    Parameters
    ----------
    axes : dict
        Axis -> ``list`` of values, or ``(lo, hi, count, spacing)`` (:func:`spaced`).
    """

    def __init__(self, axes: dict[str, list | tuple[float, float, int, str]]):
        self.axes = tuple(axes)
        self._defs: list[list | tuple[float, float, int, str]] = list(axes.values())
        self.sizes = [len(d) if isinstance(d, list) else d[2] for d in self._defs]
        self.count = math.prod(self.sizes)

    def values(self, axis: str) -> list:
        """Every value of ``axis``, in order."""
        d = self._defs[self.axes.index(axis)]
        return list(d) if isinstance(d, list) else spaced(*d, np.arange(d[2])).tolist()

    def axis_types(self) -> dict[str, str]:
        return {a: "float" if not isinstance(d, list) or all(_is_number(v) for v in d) else "str"
                for a, d in zip(self.axes, self._defs)}

    def _take(self, start: int, stop: int) -> list[dict]:
        ids = np.arange(start, stop, dtype=np.int64)
        cols = []
        stride = 1
        for d, n in zip(reversed(self._defs), reversed(self.sizes)):
            j = (ids // stride) % n
            stride *= n
            cols.append([d[k] for k in j.tolist()] if isinstance(d, list)
                        else spaced(d[0], d[1], d[2], d[3], j).tolist())
        cols.reverse()
        return [dict(zip(self.axes, row)) for row in zip(*cols)]


class RandomPoints(Points):
    """``count`` samples of ``method`` (``"uniform"``, ``"lhs"``, ``"sobol"``), seeded.

    Parameters
    ----------
    ranges : dict
        Axis -> ``(lo, hi, spacing)``; a log axis is uniform in ``log``.
    """

    def __init__(self, method: str, count: int, seed: int, ranges: dict[str, tuple]):
        self.method, self.count, self.seed = method, count, seed
        self.ranges = dict(ranges)
        self.axes = tuple(ranges)
        self._cache: tuple[Any, int] | None = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_cache": None}  # the samples are made again where needed

    def _unit(self, start: int, stop: int) -> np.ndarray:
        """Unit samples of ids ``start`` to ``stop - 1``, shape=[stop - start, dim]."""
        from scipy.stats import qmc

        dim, n = len(self.axes), stop - start
        if self.method == "uniform":
            rng = np.random.default_rng(self.seed)
            # one 64-bit draw per double (PCG64's advance; numpy's stubs lack it)
            rng.bit_generator.advance(start * dim)  # type: ignore[attr-defined]
            return rng.random((n, dim))
        if self.method == "lhs":
            if self._cache is None:
                self._cache = (qmc.LatinHypercube(d=dim, seed=self.seed).random(self.count), 0)
            return self._cache[0][start:stop]
        # Sobol: scrambled; a count that is not a power of 2 only loses balance (scipy warns).
        # Consecutive ranges continue one engine (a new one costs its scrambling).
        engine, at = self._cache if self._cache is not None else (None, -1)
        if at != start:
            engine = qmc.Sobol(d=dim, scramble=True, seed=self.seed)
            if start:  # scipy's fast_forward(0) fails
                engine.fast_forward(start)
        assert engine is not None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            u = engine.random(n)
        self._cache = (engine, stop)
        return u

    def _take(self, start: int, stop: int) -> list[dict]:
        u = self._unit(start, stop)
        cols = []
        for k, (lo, hi, spacing) in enumerate(self.ranges.values()):
            if spacing == "log":
                cols.append(np.exp(np.log(lo) + u[:, k] * (np.log(hi) - np.log(lo))).tolist())
            else:
                cols.append((lo + u[:, k] * (hi - lo)).tolist())
        return [dict(zip(self.axes, row)) for row in zip(*cols)]
