"""Newton on the knot unknowns of a spline, with a block-banded Jacobian.

The unknowns are ``z = (u_0, .., u_(N-1))``, the free start jets of every
segment (:mod:`sasaki.spline.conditions`); the rows of knot ``i + 1`` read
only the end of segment ``i`` (through the exact sensitivities of the
generated RKMK8 step, :meth:`sasaki.dynamics.BoundSystem.integrate_sens_cols`)
and ``u_(i+1)``.  So the Jacobian has two blocks per block row, and it is
stored, factored and solved as a band matrix (LAPACK ``gbtrf``/``gbtrs``):
the cost of an iteration grows linearly in ``N``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from scipy.linalg import lapack  # type: ignore[import-untyped]

from sasaki import so3
from sasaki.errors import ConvergenceError
from sasaki.group import SO3

from .conditions import KnotMaps

if TYPE_CHECKING:
    from sasaki.bvp.budget import TimeBudget

__all__ = ["Segments", "SplineNewtonError", "SplineNewtonResult", "newton"]


class SplineNewtonError(ConvergenceError):
    """Newton did not converge; ``history`` holds every ``|F|_inf``."""

    def __init__(self, message: str, history: list[float]):
        super().__init__(message)
        self.history = history


@dataclass
class Banded:
    """A band matrix in LAPACK ``gb`` storage, with ``l`` extra rows for the LU fill."""

    n: int
    kl: int  # sub-diagonals
    ku: int  # super-diagonals
    ab: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.ab = np.zeros((2 * self.kl + self.ku + 1, self.n), order="F")

    def add(self, r0: int, c0: int, block: np.ndarray) -> None:
        """Write ``block`` at rows ``r0..``, columns ``c0..`` (one fancy-indexed store:
        ``A[i, j]`` lives at ``ab[kl + ku + i - j, j]``)."""
        a, b = block.shape
        i = np.arange(a)[:, None]
        j = np.arange(b)[None, :]
        self.ab[self.kl + self.ku + r0 - c0 + i - j, c0 + j] = block

    def factor(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lu, piv)``; raises ``np.linalg.LinAlgError`` when singular."""
        lu, piv, info = lapack.dgbtrf(self.ab, self.kl, self.ku)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular spline Jacobian (gbtrf info {info})")
        return lu, piv

    def solve(self, lu_piv: tuple[np.ndarray, np.ndarray], b: np.ndarray) -> np.ndarray:
        """``A^-1 b`` from the factors of :meth:`factor`."""
        x, info = lapack.dgbtrs(lu_piv[0], self.kl, self.ku, b, lu_piv[1])
        if info != 0:  # pragma: no cover - only for malformed arguments
            raise np.linalg.LinAlgError(f"gbtrs info {info}")
        return x


@dataclass
class Segments:
    """The shooting segments of one spline problem (see the module docstring).

    ``bound``: the bound generated system; ``times`` (N+1,), ``R`` (N+1, k, k):
    the knots' group elements (SO(3): attitudes, SE(3): 4x4 poses); ``maps``:
    :func:`sasaki.spline.conditions.knot_maps`; ``m``: the number of jets
    ``W0 .. W_(m-1)``; ``steps`` (N,): RKMK8 steps per segment; ``limit``: the solve's
    :class:`sasaki.bvp.budget.RunLimit`, checked inside every integration (``None``:
    none), so that no residual outlasts the time limit; ``group``: the
    :class:`sasaki.group.Group` of the system (``None``: SO(3)), whose ``log`` and
    ``between`` give the element's mismatch at a knot and whose ``dim`` the jets' width.
    """

    bound: Any
    times: np.ndarray
    R: np.ndarray
    maps: list[KnotMaps]
    m: int
    steps: np.ndarray
    limit: Any = None
    group: Any = None

    def __post_init__(self) -> None:
        self.N = len(self.times) - 1
        G = SO3() if self.group is None else self.group
        self.G, self.d, self.nm = G, G.dim, G.n_mat
        self.so3 = isinstance(G, SO3)
        d = self.d
        self.cols = np.arange(d, d + d * self.m, dtype=np.intc)  # the jets, trivialised
        self.col0 = np.concatenate([[0], np.cumsum([k.nu for k in self.maps[:-1]])]).astype(int)
        rows = [d + _arriving(k).shape[0] for k in self.maps[1:]]
        self.row0 = np.concatenate([[0], np.cumsum(rows)]).astype(int)
        self.nz = int(self.col0[-1])
        if int(self.row0[-1]) != self.nz:
            raise ValueError(f"{self.row0[-1]} conditions for {self.nz} unknowns: the end "
                             "conditions do not match the problem's order")
        kl = ku = 0
        for i in range(self.N):  # block (rows of knot i+1, u_i) and (.., u_(i+1))
            r0, r1 = self.row0[i], self.row0[i + 1]
            c0, c1 = self.col0[i], self.col0[i] + self.maps[i].nu
            kl, ku = max(kl, r1 - 1 - c0), max(ku, c1 - 1 - r0)
            if i + 1 < self.N:
                c2 = self.col0[i + 1] + self.maps[i + 1].nu
                kl, ku = max(kl, r1 - 1 - self.col0[i + 1]), max(ku, c2 - 1 - r0)
        self.kl, self.ku = int(kl), int(ku)
        self._uniform()

    def _uniform(self) -> None:
        """The segments between two attitude-only interior knots (nearly all of a long
        spline) share their maps: ``E = I``, ``c = 0`` and rows that match the first
        ``m - 1`` jets; their rows and Jacobian blocks are formed for all at once, and
        the constant ``-Q E`` blocks once, into :attr:`template`."""
        n3, c3 = self.d * self.m, self.d * (self.m - 1)
        sel = np.eye(n3)[:c3]

        def plain(k: KnotMaps) -> bool:
            return (k.E is not None and k.E.shape == (n3, n3) and np.array_equal(k.E, np.eye(n3))
                    and k.c is not None and not k.c.any() and k.P is not None
                    and k.P.shape == (c3, n3) and np.array_equal(k.P, sel)
                    and k.Q is not None and np.array_equal(k.Q, sel)
                    and k.d is not None and not k.d.any())

        flags = [plain(k) for k in self.maps]
        self.free_knots = np.array([i for i in range(self.N) if flags[i]], dtype=int)
        self.U = np.array([i for i in range(1, self.N) if flags[i] and flags[i + 1]], dtype=int)
        self.rest = [i for i in range(self.N) if i not in set(self.U.tolist())]
        a = np.arange(n3)[None, :, None]
        b = np.arange(n3)[None, None, :]
        r0, c0 = self.row0[self.U][:, None, None], self.col0[self.U][:, None, None]
        shape = (len(self.U), n3, n3)
        self._idx = (self.kl + self.ku + r0 - c0 + a - b, np.broadcast_to(c0 + b, shape))
        self.template = Banded(self.nz, self.kl, self.ku)
        for i in self.U:
            self.template.add(self.row0[i] + self.d, self.col0[i + 1], -sel)

    def starts(self, z: np.ndarray) -> np.ndarray:
        """The start states (N, n) of every segment."""
        y = np.zeros((self.N, self.bound.n))
        nm, n3 = self.nm, self.d * self.m
        y[:, :nm] = self.R[:-1].reshape(-1, nm)
        F = self.free_knots
        if F.size:
            y[F, nm: nm + n3] = z[self.col0[F][:, None] + np.arange(n3)]
        for i in sorted(set(range(self.N)) - set(F.tolist())):
            k = self.maps[i]
            y[i, nm: nm + n3] = k.c + k.E @ z[self.col0[i]: self.col0[i] + k.nu]
        return y

    def mismatch(self, ye: np.ndarray) -> np.ndarray:
        """``log(g_(i+1)^-1 g_end)`` (N, d) of the segments' end states ``ye`` (N, n)."""
        if self.so3:  # SO(3)'s products exactly as ever: its splines stay bit for bit
            Q = np.einsum("iba,ibc->iac", self.R[1:], ye[:, :9].reshape(-1, 3, 3))
            return so3.log(Q).reshape(-1, 3)
        g = ye[:, :self.nm].reshape((-1,) + self.G.matrix_shape)
        return self.G.log(self.G.between(self.R[1:], g)).reshape(-1, self.d)

    def residual(self, z: np.ndarray, jac: bool = False, steps: np.ndarray | None = None
                 ) -> tuple[np.ndarray, Banded | None, list[np.ndarray]]:
        """``(F (nz,), Banded or None, [states (n_i + 1, n) per segment])``: every segment
        in one call of the generated kernel (:meth:`BoundSystem.integrate_segments`)."""
        steps = self.steps if steps is None else np.asarray(steps)
        y0s = self.starts(z)
        h = np.diff(self.times) / steps
        states, S = self.bound.integrate_segments(y0s, h, steps, self.cols if jac else None,
                                                  limit=self.limit)
        ends = np.cumsum(steps + 1) - 1
        out = np.split(states, ends[:-1] + 1)
        ye = states[ends]
        x = self.mismatch(ye)
        F = np.empty(self.nz)
        B = None
        d, nm = self.d, self.nm
        Jr = self.G.right_jacobian_inv(x).reshape(-1, d, d) if jac else None
        if jac:
            B = Banded(self.nz, self.kl, self.ku)
            B.ab[:] = self.template.ab
        U, c3 = self.U, d * (self.m - 1)
        if U.size:
            r0 = self.row0[U][:, None]
            F[r0 + np.arange(d)] = x[U]
            w = ye[U, nm: nm + c3]
            nxt = y0s[U + 1, nm: nm + c3]
            F[r0 + d + np.arange(c3)] = w - nxt
            if B is not None and Jr is not None and S is not None:
                A = np.concatenate([Jr[U] @ S[U, :d], S[U, d: d + c3]], axis=1)
                B.ab[self._idx] = A
        for i in self.rest:
            SJ = None if S is None or Jr is None else (S[i], Jr[i])
            self._rows(i, z, x[i], ye[i], F, B, SJ)
        return F, B, out

    def _rows(self, i: int, z: np.ndarray, x: np.ndarray, ye: np.ndarray, F: np.ndarray,
              B: Banded | None, SJ: tuple[np.ndarray, np.ndarray] | None) -> None:
        """The rows of knot ``i + 1`` from the end state ``ye`` of segment ``i`` and its
        element's mismatch ``x``; with ``SJ`` = (the STM columns (d + dm, dm),
        ``J_r(x)^-1``) their two Jacobian blocks."""
        k, kn = self.maps[i], self.maps[i + 1]
        r0, d = self.row0[i], self.d
        w = ye[self.nm: self.nm + d * self.m]
        F[r0: r0 + d] = x
        lin = kn.P @ w - kn.d
        if kn.E is not None:  # an interior knot: u_(i+1) enters through Q
            s1 = kn.c + kn.E @ z[self.col0[i + 1]: self.col0[i + 1] + kn.nu]
            lin = lin - kn.Q @ s1
        F[r0 + d: self.row0[i + 1]] = lin
        if B is None or SJ is None:
            return
        S, Jr = SJ
        with np.errstate(invalid="ignore", over="ignore"):  # a diverged trial: F says so
            SE = S @ k.E
        B.add(r0, self.col0[i], np.vstack([Jr @ SE[:d], kn.P @ SE[d:]]))
        if kn.E is not None:
            B.add(r0 + d, self.col0[i + 1], -_arriving(kn, "Q") @ kn.E)


def _arriving(k: KnotMaps, name: str = "P") -> np.ndarray:
    """The map ``P`` (or ``Q``) of a knot that a segment arrives at (every knot but the
    first has them)."""
    a = getattr(k, name)
    if a is None:
        raise ValueError(f"knot maps without {name}: the first knot has no arriving segment")
    return a


class SplineNewtonResult(NamedTuple):
    """What :func:`newton` returns: the unknowns ``z (nz,)``, the residual ``F (nz,)``
    there, the segment states (``(n_i + 1, n)`` each) and ``lu``, the factors of the
    last Jacobian (``(Banded, (lu, piv))``, ``None`` when none was formed)."""

    z: np.ndarray
    F: np.ndarray
    states: list[np.ndarray]
    lu: Any


def newton(seg: Segments, z: np.ndarray, tol: float, max_iter: int, history: list[float],
           steps: np.ndarray | None = None, lu: Any = None, chord: bool = False,
           deadline: TimeBudget | None = None) -> SplineNewtonResult:
    """Damped Newton (or, ``chord``, fixed-Jacobian iterations on the factors ``lu``) to
    ``|F|_inf <= tol`` (:class:`SplineNewtonResult`).  Raises
    :class:`SplineNewtonError` when it stalls.  ``deadline`` (a
    :class:`sasaki.bvp.budget.TimeBudget`, or ``None``) is checked before every
    residual: its ``BudgetSpent`` ends the iteration (the iterates are unchanged)."""
    check = (lambda: None) if deadline is None else deadline.check
    check()
    F, B, st = seg.residual(z, jac=not chord, steps=steps)
    fn = float(np.abs(F).max())
    history.append(fn)
    for _ in range(max_iter):
        if not math.isfinite(fn):
            raise SplineNewtonError(f"non-finite residual {fn}", history)
        if fn <= tol:
            return SplineNewtonResult(z, F, st, lu)
        if not chord:
            assert B is not None  # a Newton residual comes with its Jacobian
            lu = (B, B.factor())
        dz = -lu[0].solve(lu[1], F)
        f2, alpha = float(F @ F), 1.0
        while alpha >= 1.0 / 1024:
            zt = z + alpha * dz
            check()
            Ft, Bt, stt = seg.residual(zt, jac=not chord, steps=steps)
            if np.isfinite(Ft).all() and float(Ft @ Ft) <= (1.0 - 1e-4 * alpha) * f2:
                break
            if chord:
                raise SplineNewtonError("chord iterations stalled", history)
            alpha *= 0.5
        else:
            raise SplineNewtonError(f"line search failed at |F| = {fn:.3e}", history)
        z, F, B, st = zt, Ft, Bt, stt
        fn = float(np.abs(F).max())
        history.append(fn)
    if fn <= tol:
        return SplineNewtonResult(z, F, st, lu)
    raise SplineNewtonError(f"no convergence in {max_iter} iterations (|F| = {fn:.3e})", history)
