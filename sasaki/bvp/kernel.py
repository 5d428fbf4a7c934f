"""Column-selective CF4 sensitivities for the shooting Jacobian.

Newton needs, for each shooting segment, only some columns of the discrete
flow's trivialised state-transition matrix (the kernel's ``cf4_sens``, see
``templates/c/cf4_kernel.c.jinja``): the unknown initial jets for the first
segment, all directions for an interior node.  Two structural facts cut the
work:

* the jet systems are left-invariant: the stage map (``Omega`` and the jet
  derivatives) does not depend on ``R``, so the flow is
  ``R(t) = R0 Q(t)`` with ``Q`` independent of ``R0`` and a rotation
  perturbation ``R0 exp(hat(theta))`` reaches the end as
  ``Rend exp(hat(Rend^T R0 theta))`` with the vector parts unchanged.  The
  three ``theta`` columns are therefore ``[Rend^T R0; 0]`` exactly, for the
  discrete CF4 map as well (every CF4 factor multiplies on the right);
* the remaining columns are propagated by the kernel's
  ``<name>_cf4_sens_cols_p`` (tangent of only the requested directions).

Left invariance is checked numerically once per bound system (the
``theta`` columns of the stage Jacobian vanish at random states); without it,
or without the column entry point (numpy backend, older generated code), the
full STM is computed and sliced.
"""
from __future__ import annotations

import ctypes

import numpy as np

__all__ = ["SensKernel"]


class SensKernel:
    """``run(y0, h, n, cols) -> (states (n+1, N), S (NT, len(cols)))`` for one bound system."""

    def __init__(self, bound):
        self.bound = bound
        sysm = bound.system
        self.n = sysm.n
        self.nt = sysm.n_triv
        self.single_rotation = len(sysm.rotations) == 1 and sysm._rot_offsets == (0,)
        self.left_invariant = self.single_rotation and self._check_left_invariant()
        self._cols_fn = None
        clib = sysm.clib
        if clib is not None:
            fn = getattr(clib.lib, f"{sysm.name}_cf4_sens_cols_p", None)
            if fn is not None:
                P, L, D, Int = ctypes.c_void_p, ctypes.c_long, ctypes.c_double, ctypes.c_int
                fn.argtypes = [P, D, D, L, P, Int, P, P, P]
                fn.restype = ctypes.c_int
                self._cols_fn = fn

    @classmethod
    def of(cls, bound) -> SensKernel:
        """The kernel of ``bound``, created once and kept on it (bound systems are cached)."""
        k = getattr(bound, "_sasaki_bvp_kernel", None)
        if k is None:
            k = cls(bound)
            bound._sasaki_bvp_kernel = k
        return k

    def _check_left_invariant(self):
        rng = np.random.default_rng(0)
        from sasaki import so3

        for _ in range(2):
            y = np.empty(self.n)
            y[:9] = so3.exp(rng.normal(size=3)).ravel()
            y[9:] = rng.normal(size=self.n - 9)
            if np.any(self.bound.stage_jacobian(y)[:, :3] != 0.0):
                return False
        return True

    def run(self, y0, t0, h, n_steps, cols):
        """CF4 states and the STM columns ``cols`` (indices into the trivialised layout)."""
        cols = np.asarray(cols, dtype=np.intc)
        y0 = np.ascontiguousarray(y0, dtype=float)
        if self.left_invariant:
            rot = cols[cols < 3]
            vec = np.ascontiguousarray(cols[cols >= 3])
        else:
            rot, vec = cols[:0], cols
        if self._cols_fn is None:
            states, stm = self.bound.integrate_fixed_sens(y0, t0, h, n_steps)
            return states, stm[:, cols]
        states = np.empty((n_steps + 1, self.n))
        S = np.empty((self.nt, len(cols)))
        if vec.size:
            Sv = np.empty((self.nt, vec.size))
            self._cols_fn(
                y0.ctypes.data, float(t0), float(h), int(n_steps), self.bound._Pp,
                int(vec.size), vec.ctypes.data, states.ctypes.data, Sv.ctypes.data,
            )
        else:
            states = self.bound.integrate_fixed(y0, t0, h, n_steps)
        if rot.size:
            # theta columns of a left-invariant flow: [Rend^T R0; 0] (module docstring)
            Q = states[-1, :9].reshape(3, 3).T @ y0[:9].reshape(3, 3)
        j = 0
        for c_i, c in enumerate(cols):
            if c < 3 and self.left_invariant:
                S[:, c_i] = 0.0
                S[:3, c_i] = Q[:, c]
            else:
                S[:, c_i] = Sv[:, j]
                j += 1
        return states, S
