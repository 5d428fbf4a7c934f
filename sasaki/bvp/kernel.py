"""Column-selective RKMK8 / CF4 sensitivities for the shooting Jacobian.

Newton needs, for each shooting segment, only some columns of the discrete
flow's trivialised state-transition matrix (the kernel's ``cf4_sens``, see
``templates/c/kernels/cf4.h``): the unknown initial jets for the first
segment, all directions for an interior node.  Two structural facts cut the
work:

* the jet systems are left-invariant: the stage map (``Omega`` and the jet
  derivatives) does not depend on ``R``, so the flow is
  ``R(t) = R0 Q(t)`` with ``Q`` independent of ``R0`` and a rotation
  perturbation ``R0 exp(hat(theta))`` reaches the end as
  ``Rend exp(hat(Rend^T R0 theta))`` with the vector parts unchanged.  The
  three ``theta`` columns are therefore ``[Rend^T R0; 0]`` exactly, for the
  discrete CF4 map as well (every CF4 factor multiplies on the right).  On any
  group the same argument gives ``g0 exp(theta) Q = gend exp(Ad_{Q^-1} theta)``:
  the ``dim`` columns ``[Ad(gend^-1 g0); 0]`` (SO(3): ``Ad_R = R``);
* the remaining columns are propagated by the kernel's
  ``<name>_rk8_sens_cols_p`` or ``<name>_cf4_sens_cols_p`` (tangent of only
  the requested directions; :meth:`BoundSystem.integrate_sens_cols`).

Left invariance is checked numerically once per bound system (the
``theta`` columns of the stage Jacobian vanish at random states).
"""
from __future__ import annotations

import numpy as np

from sasaki.layouts import GROUP_OF

from .problems import GROUPS

__all__ = ["SensKernel"]


def _group_of(system):
    """The configuration group of a loaded system (``System.group``; a stand-in without
    one: by its name, :data:`sasaki.layouts.GROUP_OF`, SO(3) for an unknown name)."""
    G = getattr(system, "group", None)
    return G if G is not None else GROUPS[GROUP_OF.get(system.name, "SO3")]


class SensKernel:
    """``run(y0, h, n, cols) -> (states (n+1, N), S (NT, len(cols)))`` for one bound system."""

    def __init__(self, bound):
        self.bound = bound
        sysm = bound.system
        self.G = _group_of(sysm)
        self.dim = self.G.dim
        self.n = sysm.n
        self.nt = sysm.n_triv
        self.single_rotation = len(sysm.rotations) == 1 and sysm._rot_offsets == (0,)
        self.left_invariant = self.single_rotation and self._check_left_invariant()

    @classmethod
    def of(cls, bound) -> SensKernel:
        """The kernel of ``bound``, created once and kept on it (bound systems are cached)."""
        k = getattr(bound, "_sasaki_bvp_kernel", None)
        if k is None:
            k = cls(bound)
            bound._sasaki_bvp_kernel = k
        return k

    def _check_left_invariant(self):
        # a property of the system's equations, not of its parameters: checked
        # once per system (a sweep binds new parameters at every point)
        system = self.bound.system
        known = getattr(system, "_sasaki_left_invariant", None)
        if known is not None:
            return known
        rng = np.random.default_rng(0)
        G, nm = self.G, self.G.n_mat

        known = True
        for _ in range(2):
            y = np.empty(self.n)
            y[:nm] = G.exp(rng.normal(size=G.dim)).ravel()
            y[nm:] = rng.normal(size=self.n - nm)
            if np.any(self.bound.stage_jacobian(y)[:, : G.dim] != 0.0):
                known = False
        system._sasaki_left_invariant = known
        return known

    def run(self, y0, t0, h, n_steps, cols, method="rk8"):
        """``method`` states and the STM columns ``cols`` (indices into the trivialised layout)."""
        cols = np.asarray(cols, dtype=np.intc)
        y0 = np.ascontiguousarray(y0, dtype=float)
        if self.left_invariant:
            rot = cols < self.dim
            vec = np.ascontiguousarray(cols[~rot])
        else:
            rot, vec = np.zeros(cols.size, bool), cols
        if vec.size:
            states, Sv = self.bound.integrate_sens_cols(y0, t0, h, n_steps, vec, method=method)
        else:
            states = self.bound.integrate_fixed(y0, t0, h, n_steps, method=method)
        if not rot.any():
            return states, Sv
        S = np.zeros((self.nt, cols.size))
        S[:, ~rot] = Sv if vec.size else 0.0
        # theta columns of a left-invariant flow: [Rend^T R0; 0] (module docstring)
        # (on any group Ad of g_end^-1 g_0; SO(3): the same product, Ad_R = R)
        G = self.G
        Q = G.adjoint(G.between(G.element(states[-1]), G.element(y0)))
        S[: self.dim, rot] = Q[:, cols[rot]]
        return states, S
