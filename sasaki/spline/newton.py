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

import numpy as np
from scipy.linalg import lapack

from sasaki import so3

from .conditions import KnotMaps

__all__ = ["Segments", "SplineNewtonError"]


class SplineNewtonError(RuntimeError):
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

    def __post_init__(self):
        self.ab = np.zeros((2 * self.kl + self.ku + 1, self.n), order="F")

    def add(self, r0: int, c0: int, block: np.ndarray) -> None:
        """Write ``block`` at rows ``r0..``, columns ``c0..``."""
        off = self.kl + self.ku
        for j in range(block.shape[1]):
            col = c0 + j
            self.ab[off + r0 - col: off + r0 - col + block.shape[0], col] = block[:, j]

    def factor(self):
        """``(lu, piv)``; raises ``np.linalg.LinAlgError`` when singular."""
        lu, piv, info = lapack.dgbtrf(self.ab, self.kl, self.ku)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular spline Jacobian (gbtrf info {info})")
        return lu, piv

    def solve(self, lu_piv, b: np.ndarray) -> np.ndarray:
        x, info = lapack.dgbtrs(lu_piv[0], self.kl, self.ku, b, lu_piv[1])
        if info != 0:  # pragma: no cover - only for malformed arguments
            raise np.linalg.LinAlgError(f"gbtrs info {info}")
        return x


@dataclass
class Segments:
    """The shooting segments of one spline problem (see the module docstring).

    ``bound``: the bound generated system; ``times`` (N+1,), ``R`` (N+1, 3, 3):
    the knots; ``maps``: :func:`sasaki.spline.conditions.knot_maps`; ``m``: the
    number of jets ``W0 .. W_(m-1)``; ``steps`` (N,): RKMK8 steps per segment.
    """

    bound: object
    times: np.ndarray
    R: np.ndarray
    maps: list[KnotMaps]
    m: int
    steps: np.ndarray

    def __post_init__(self):
        self.N = len(self.times) - 1
        self.cols = np.arange(3, 3 + 3 * self.m, dtype=np.intc)  # the jets, trivialised
        self.col0 = np.concatenate([[0], np.cumsum([k.nu for k in self.maps[:-1]])]).astype(int)
        rows = [3 + k.P.shape[0] for k in self.maps[1:]]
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

    def start(self, z: np.ndarray, i: int) -> np.ndarray:
        """The start state (n,) of segment ``i``."""
        k = self.maps[i]
        u = z[self.col0[i]: self.col0[i] + k.nu]
        y = np.zeros(self.bound.n)
        y[:9] = self.R[i].ravel()
        y[9: 9 + 3 * self.m] = k.c + k.E @ u
        return y

    def residual(self, z: np.ndarray, jac: bool = False, steps: np.ndarray | None = None):
        """``(F (nz,), Banded or None, [states (n_i + 1, n) per segment])``."""
        steps = self.steps if steps is None else steps
        F = np.empty(self.nz)
        B = Banded(self.nz, self.kl, self.ku) if jac else None
        out = []
        for i in range(self.N):
            y = self.start(z, i)
            h = (self.times[i + 1] - self.times[i]) / steps[i]
            if jac:
                st, S = self.bound.integrate_sens_cols(y, self.times[i], h, int(steps[i]),
                                                       self.cols, "rk8")
            else:
                st = self.bound.integrate_fixed(y, self.times[i], h, int(steps[i]), "rk8")
            out.append(st)
            self._rows(i, z, st[-1], F, B, S if jac else None)
        return F, B, out

    def _rows(self, i, z, ye, F, B, S) -> None:
        """The rows of knot ``i + 1`` from the end state ``ye`` of segment ``i`` (and, with
        the STM columns ``S`` (3 + 3m, 3m), their two Jacobian blocks)."""
        k, kn = self.maps[i], self.maps[i + 1]
        r0 = self.row0[i]
        Q = self.R[i + 1].T @ ye[:9].reshape(3, 3)
        x = so3.log(Q)
        w = ye[9: 9 + 3 * self.m]
        F[r0: r0 + 3] = x
        lin = kn.P @ w - kn.d
        if kn.E is not None:  # an interior knot: u_(i+1) enters through Q
            s1 = kn.c + kn.E @ z[self.col0[i + 1]: self.col0[i + 1] + kn.nu]
            lin = lin - kn.Q @ s1
        F[r0 + 3: self.row0[i + 1]] = lin
        if B is None:
            return
        SE = S @ k.E
        top = so3.right_jacobian_inv1(x) @ SE[:3]
        B.add(r0, self.col0[i], np.vstack([top, kn.P @ SE[3:]]))
        if kn.E is not None:
            blk = np.vstack([np.zeros((3, kn.nu)), -kn.Q @ kn.E])
            B.add(r0, self.col0[i + 1], blk)


def newton(seg: Segments, z: np.ndarray, tol: float, max_iter: int, history: list,
           steps: np.ndarray | None = None, lu=None, chord: bool = False):
    """Damped Newton (or, ``chord``, fixed-Jacobian iterations on the factors ``lu``) to
    ``|F|_inf <= tol``: ``(z, F, states, lu of the last Jacobian)``.  Raises
    :class:`SplineNewtonError` when it stalls."""
    F, B, st = seg.residual(z, jac=not chord, steps=steps)
    fn = float(np.abs(F).max())
    history.append(fn)
    for _ in range(max_iter):
        if not math.isfinite(fn):
            raise SplineNewtonError(f"non-finite residual {fn}", history)
        if fn <= tol:
            return z, F, st, lu
        if not chord:
            lu = (B, B.factor())
        dz = -lu[0].solve(lu[1], F)
        f2, alpha = float(F @ F), 1.0
        while alpha >= 1.0 / 1024:
            zt = z + alpha * dz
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
        return z, F, st, lu
    raise SplineNewtonError(f"no convergence in {max_iter} iterations (|F| = {fn:.3e})", history)
