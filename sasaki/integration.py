"""Lie-group integration of the generated systems, and trajectory objects.

>>> import numpy as np, sasaki
>>> J = np.diag([1.0, 2.0, 3.0])                                 # kg m^2
>>> y0 = np.concatenate((np.eye(3).ravel(), [0.1, 0.2, 0.3], [0.0, 0.01, 0.0], np.zeros(3)))
>>> tr = sasaki.integrate("cubic", y0, 2.0, n_steps=400, J=J)     # fixed-step CF4 (C kernel)
>>> tr = sasaki.integrate("cubic", y0, 2.0, n_steps=20, method="rk8", J=J)  # RKMK8 (C)
>>> tr = sasaki.integrate("cubic", y0, 2.0, rtol=1e-10, J=J)      # adaptive RKMK DOPRI5(4)
>>> tr(0.37).shape, tr(np.linspace(0, 2, 1001)).shape, tr.field("W1", 0.5).shape
((18,), (1001, 18), (3,))

The integrators, all on the group (``R`` stays a rotation, no chart):

fixed step (:func:`integrate_fixed`)
    ``method="cf4"``: the commutator-free Lie-group RK4 (CF4) of the generated
    kernels; ``method="rk8"``: Runge--Kutta--Munthe-Kaas on the order-8
    Dormand--Prince tableau (:mod:`sasaki.tableaux`), the boundary-value
    solvers' integrator.  Both through ``System.integrate_fixed`` (C, or the
    numpy references :mod:`sasaki.backends.cf4` and :mod:`sasaki.backends.rkmk`
    without a compiler).  The trajectory keeps every step state; ``tr(t)``
    between two nodes is *one step of the partial length* ``t - t_k`` from the
    node ``t_k`` below ``t`` -- the same method at the same accuracy, not an
    interpolant of samples.  Partial steps are evaluated vectorised over all
    requested times (:func:`sasaki.backends.cf4.cf4_step`,
    :func:`sasaki.backends.rkmk.rkmk_step`).
adaptive (:func:`integrate_adaptive`)
    Runge--Kutta--Munthe-Kaas on the Dormand--Prince 5(4) pair: for a step
    from ``(R_n, v_n)`` the algebra variable ``u`` with
    ``R = R_n exp(hat(u))`` solves ``u' = dexp_u^{-1}(Omega) =
    J_r(u)^{-1} Omega`` (the exact right-Jacobian inverse of
    :mod:`sasaki.so3`), ``v' = f_v(R, v)``.  The error estimate covers both
    ``u`` (absolute, radians) and ``v`` (mixed), and the dense output is the
    DOPRI 4th-order continuous extension of ``(u, v)`` mapped back through
    ``exp``; FSAL is used.  Per-step Python: accurate, not fast.

Shapes: states are in the layout of ``load_system(name)`` (``R`` as 9
row-major entries, then the vector fields); ``tr(t)`` is ``(n,)`` for scalar
``t`` and ``(m, n)`` for an array of ``m`` times.
"""
from __future__ import annotations

import math

import numpy as np

from . import validation
from .backends import cf4 as _cf4
from .backends import group_steps
from .backends import rkmk as _rkmk
from .errors import InputError
from .quantities import Kinematics, jets_of
from .tableaux import DOPRI5, gauss_legendre

__all__ = [
    "Trajectory",
    "integrate",
    "integrate_fixed",
    "integrate_adaptive",
    "cf4_step",
    "resolve_system",
    "gauss_legendre",
]


def resolve_system(system, backend="auto", **params):
    """``(System, BoundSystem)`` from a name, a ``System`` or a ``BoundSystem``."""
    from .dynamics import BoundSystem, System

    if isinstance(system, BoundSystem):
        if params:
            return system.system, system.system.bind(**params)
        return system.system, system
    if isinstance(system, str):
        from .dynamics import load_system

        system = load_system(system, backend=backend)
    if not isinstance(system, System):
        raise TypeError(f"system must be a name, a System or a BoundSystem, got {system!r}")
    return system, system.bind(**params)


def _geometry(sysm):
    """``(rot, vec)``: the offsets of the group fields and the vector indices."""
    m = sysm.module
    rot = tuple(m.ROT_OFFSETS)
    vec = np.asarray(m.VEC_INDICES, dtype=np.intp)
    return rot, vec


# ---------------------------------------------------------------------------
# CF4 partial steps, vectorised (the same scheme as the C kernel)
# ---------------------------------------------------------------------------
def cf4_step(bound, Y, h):
    """One CF4 step of size ``h`` (scalar or ``(m,)``) from each row of ``Y`` ``(m, n)``.

    :func:`sasaki.backends.cf4.cf4_step` with ``bound``'s stage map and layout:
    the scheme of the generated C kernel and of
    :func:`sasaki.backends.cf4.cf4_integrate`.  Returns ``(m, n)``.
    """
    rot, vec = _geometry(bound.system)
    return _cf4.cf4_step(bound.stage, Y, h, rot, vec, group=bound.system.group)


# ---------------------------------------------------------------------------
# Trajectories
# ---------------------------------------------------------------------------
class Trajectory(Kinematics):
    """A solution of a generated system on ``[t0, t1]``, exact to integration accuracy.

    ``tr(t)`` the state, ``tr.R(t)`` the attitude, ``tr.field(name, t)`` one
    field; for the variational systems (jets ``W0, W1, ...``) also the physical
    quantities of :mod:`sasaki.quantities` (``rotation``, ``angular_velocity``,
    ``angular_acceleration``, ``torque``, ``command``), body frame.

    Attributes: ``t`` (node times, increasing), ``states`` (node states
    ``(len(t), n)``), ``system`` (the ``System``), ``bound`` (its
    ``BoundSystem``), ``method`` (``"cf4"``, ``"rk8"`` or ``"dopri5"``), ``t0``,
    ``t1``.  Between nodes: ``cf4`` and ``rk8`` (RKMK8,
    :mod:`sasaki.backends.rkmk`) take one step of the partial length from the
    node below (the integrator itself, no fitting); ``dopri5`` uses the
    method's continuous extension.  A node may be repeated (a segment
    boundary of multiple shooting): the right-hand state is used from there on.
    """

    def __init__(self, bound, t, states, method="cf4", dense=None):
        self.bound = bound
        self.system = bound.system
        self.t = np.asarray(t, dtype=float)
        self.states = np.asarray(states, dtype=float)
        if self.t.ndim != 1 or self.states.shape != (self.t.size, self.system.n):
            raise ValueError(
                f"t {self.t.shape} and states {self.states.shape} do not match "
                f"(n = {self.system.n})"
            )
        if np.any(np.diff(self.t) < 0):
            raise ValueError("trajectory node times must be non-decreasing")
        self.method = method
        self._dense = dense  # dopri5: list of (K (7, nt), h) per step
        self.t0 = float(self.t[0])
        self.t1 = float(self.t[-1])
        self.n = self.system.n
        self.layout = list(self.system.layout)
        self._slices = {}
        i = 0
        for f, s in self.layout:
            self._slices[f] = slice(i, i + s)
            i += s

    def __repr__(self):
        return (
            f"<Trajectory {self.system.name} on [{self.t0:g}, {self.t1:g}], "
            f"{self.t.size - 1} {self.method} steps>"
        )

    @property
    def y0(self):
        return self.states[0].copy()

    @property
    def y1(self):
        return self.states[-1].copy()

    def _locate(self, t):
        t = np.asarray(t, dtype=float)
        span = self.t1 - self.t0
        tol = 1e-12 * max(1.0, abs(self.t1), abs(self.t0))
        if np.any(~np.isfinite(t)) or np.any(t < self.t0 - tol) or np.any(t > self.t1 + tol):
            bad = t[(t < self.t0 - tol) | (t > self.t1 + tol) | ~np.isfinite(t)]
            raise ValueError(
                f"t = {bad.ravel()[:5].tolist()} outside the trajectory's range "
                f"[{self.t0!r}, {self.t1!r}] (span {span:g})"
            )
        tc = np.clip(t, self.t0, self.t1)
        # last node with t_k <= t, but never the final node (except a zero-length step)
        k = np.searchsorted(self.t, tc, side="right") - 1
        k = np.clip(k, 0, max(self.t.size - 2, 0))
        return tc, k

    def __call__(self, t):
        """State(s) at ``t``: ``(n,)`` for a scalar, ``(*t.shape, n)`` for an array."""
        tarr = np.asarray(t, dtype=float)
        scalar = tarr.ndim == 0
        tc, k = self._locate(tarr.ravel())
        dt = tc - self.t[k]
        out = self.states[k].copy()
        if self.t.size > 1:
            hk = self.t[k + 1] - self.t[k]
            at_end = np.abs(dt - hk) <= 1e-14 * np.maximum(1.0, np.abs(tc))
            out[at_end] = self.states[k[at_end] + 1]
            todo = (np.abs(dt) > 1e-15 * np.maximum(1.0, np.abs(tc))) & ~at_end
            if np.any(todo):
                out[todo] = self._partial(k[todo], dt[todo])
        if scalar:
            return out[0]
        return out.reshape(tarr.shape + (self.n,))

    def field(self, name, t):
        """One field at ``t``; the group field (``"R"``, ``"g"``) is returned as matrices
        ``(..., 3, 3)`` (SE(3): ``(..., 4, 4)``)."""
        if name not in self._slices:
            raise ValueError(f"unknown field {name!r}; the layout is {[f for f, _ in self.layout]}")
        y = self(t)[..., self._slices[name]]
        if name in self.system.rotations:
            return y.reshape(y.shape[:-1] + self.system.group.matrix_shape)
        return y

    def pose(self, t):
        """The group element at ``t``: ``R(t)`` on SO(3), the homogeneous matrix
        ``[[R, p], [0, 1]]`` on SE(3) (``(4, 4)``) and SE(2) (``(3, 3)``); ``(..., k, k)``
        for an array of times."""
        return self.field(self.system.rotations[0], t)

    def R(self, t):
        """The attitude ``R(t)``, ``(3, 3)`` for a scalar ``t``, ``(..., 3, 3)`` for an array
        (body to world: ``Rdot = R hat(Omega)``); on SE(3) and SE(2) the rotation block
        of :meth:`pose` (SE(2): ``(..., 2, 2)``)."""
        g = self.pose(t)
        if group_steps.is_so3(self.system.group):
            return g
        k = g.shape[-1] - 1
        return g[..., :k, :k]

    def _jets(self, t, k: int) -> list:
        return jets_of(self(t), self._slices, k, self.system.name)

    def _inertia(self) -> np.ndarray:
        return np.asarray(self.bound.params["J"], float)

    def quad(self, fun, order=4):
        """``int_{t0}^{t1} fun(y(t)) dt`` by ``order``-point Gauss--Legendre on every step.

        ``fun`` maps states ``(m, n)`` to values ``(m,)`` (or ``(m, k)``).
        The states at the Gauss nodes are exact partial steps (see the class
        notes), so the quadrature is as accurate as the trajectory.
        """
        x, w = gauss_legendre(order)
        h = np.diff(self.t)
        keep = h > 0
        t0 = self.t[:-1][keep]
        hk = h[keep]
        ts = (t0[:, None] + hk[:, None] * x[None, :]).ravel()
        ks = np.repeat(np.nonzero(keep)[0], order)
        dt = ts - self.t[ks]
        Y = self._partial(ks, dt)
        vals = np.asarray(fun(Y), dtype=float)
        vals = vals.reshape((hk.size, order) + vals.shape[1:])
        return np.einsum("s,sk...,k->...", hk, vals, w)

    def _partial(self, ks, dts):
        """States at ``t[ks] + dts``: a partial step of the method from node ``ks``."""
        if self.method == "cf4":
            return cf4_step(self.bound, self.states[ks], dts)
        if self.method == "rk8":
            if self.system.clib is not None:  # one C call: each node a one-step segment
                ones = np.ones(len(ks), dtype=np.int64)
                return self.bound.integrate_segments(self.states[ks], dts, ones)[0][1::2]
            rot, vec = _geometry(self.system)
            return _rkmk.rkmk_step(self.bound.stage, self.states[ks], dts, rot, vec,
                                   group=self.system.group)
        return self._dopri_dense(ks, dts)

    # -- dopri dense output ---------------------------------------------------
    def _dopri_dense(self, ks, dts):
        rot, vec = _geometry(self.system)
        out = np.empty((len(ks), self.n))
        for i, (k, dt) in enumerate(zip(ks, dts)):
            K, h = self._dense[k]
            th = dt / h
            b = DOPRI5.dense @ np.array([th, th**2, th**3, th**4])
            out[i] = _advance(self.states[k], h * (b @ K), rot, vec, self.system.group)
        return out


# ---------------------------------------------------------------------------
# Fixed step
# ---------------------------------------------------------------------------
def integrate_fixed(system, y0, T, n_steps, t0=0.0, backend="auto", method="cf4", **params):
    """``n_steps`` equal steps over ``[t0, t0 + T]``; returns a :class:`Trajectory`.

    ``method``: ``"cf4"`` (order 4, 4 stages per step) or ``"rk8"`` (RKMK on
    DOP853, order 8, 12 stages per step; far fewer steps at tight accuracy).
    """
    sysm, bound = resolve_system(system, backend, **params)
    y0 = sysm.check_state(y0)
    T = validation.positive(T, "T")
    n_steps = validation.integer(n_steps, "n_steps", 1)
    t0 = validation.finite_scalar(t0, "t0")
    # imported here: sasaki.bvp imports this module
    from sasaki.bvp.budget import check_memory, states_bytes

    # the states and their times
    check_memory(states_bytes(n_steps + 1, sysm.n + 1),
                 f"integrate with n_steps={n_steps:,} ({n_steps + 1:,} states of {sysm.n})",
                 "fewer n_steps (method='rk8' needs far fewer), or adaptive steps (rtol=)")
    h = T / n_steps
    states = bound.integrate_fixed(y0, t0, h, n_steps, method=method)
    t = t0 + h * np.arange(n_steps + 1)
    t[-1] = t0 + T
    return Trajectory(bound, t, states, method)


# ---------------------------------------------------------------------------
# Adaptive RKMK Dormand--Prince 5(4)
# ---------------------------------------------------------------------------
def _advance(base: np.ndarray, inc: np.ndarray, rot, vec, group) -> np.ndarray:
    """The state ``base`` moved by the trivialised increment ``inc``: each
    group field ``g exp(hat(u_r))``, the vector part ``v + dv``."""
    z = base.copy()
    d, nm = group.dim, group.n_mat
    for r, o in enumerate(rot):
        Rn = base[o : o + nm].reshape(group.matrix_shape)
        z[o : o + nm] = (Rn @ group.exp(inc[d * r : d * r + d])).ravel()
    z[vec] = base[vec] + inc[d * len(rot) :]
    return z


class _Dopri5Step:
    """One RKMK step of DOPRI5 on the trivialised state ``(u_1..u_nr, v)``.

    Stage ``s`` evaluates the system at ``y`` advanced by its increment and
    maps the rotation parts through ``dexp^{-1}`` (``u' = J_r(u)^{-1} w``).
    """

    def __init__(self, stage, rot, vec, rtol: float, atol: float, group):
        self.stage, self.rot, self.vec, self.group = stage, rot, vec, group
        self.nr = len(rot)
        self.d = group.dim
        self.nt = self.d * self.nr + vec.size
        self.rtol, self.atol = rtol, atol

    def derivative(self, z, inc):
        g = self.stage(z)
        if self.nr:
            g = g.copy()
            d = self.d
            for r in range(self.nr):
                u = inc[d * r : d * r + d]
                g[d * r : d * r + d] = self.group.right_jacobian_inv(u) @ g[d * r : d * r + d]
        return g

    def attempt(self, y, K, h):
        """Fill stages 1..6 of ``K`` (shape (7, nt)); return the new state and
        the RMS error norm (``<= 1`` accepts)."""
        for s in range(1, 7):
            inc = h * (DOPRI5.a[s, :s] @ K[:s])
            K[s] = self.derivative(_advance(y, inc, self.rot, self.vec, self.group), inc)
        y_new = _advance(y, h * (DOPRI5.b @ K), self.rot, self.vec, self.group)
        err = h * (DOPRI5.error @ K)
        sc = np.empty(self.nt)
        sc[: self.d * self.nr] = self.atol + self.rtol
        v = self.vec
        sc[self.d * self.nr :] = self.atol + self.rtol * np.maximum(np.abs(y[v]),
                                                                    np.abs(y_new[v]))
        return y_new, math.sqrt(float(np.mean((err / sc) ** 2)))


def integrate_adaptive(
    system, y0, T, rtol=1e-10, atol=None, t0=0.0, h0=None, max_steps=200000,
    backend="auto", **params,
):
    """Adaptive RKMK DOPRI5(4) over ``[t0, t0 + T]``; returns a :class:`Trajectory`.

    Error norm: RMS over components of ``err_i / (atol + rtol * scale_i)``,
    where the algebra part (``u``, radians) uses ``scale = 1`` and the vector
    part ``max(|v_n|, |v_{n+1}|)``; ``atol`` defaults to ``rtol``.
    """
    sysm, bound = resolve_system(system, backend, **params)
    y = sysm.check_state(y0)
    T = validation.positive(T, "T")
    rtol = validation.positive(rtol, "rtol")
    atol = rtol if atol is None else validation.nonnegative(atol, "atol")
    t0 = validation.finite_scalar(t0, "t0")
    max_steps = validation.integer(max_steps, "max_steps", 1)
    rot, vec = _geometry(sysm)
    step = _Dopri5Step(bound.stage, rot, vec, rtol, atol, sysm.group)
    t, t_end = float(t0), float(t0) + T
    ts, states, dense = [t], [y.copy()], []
    K = np.empty((7, step.nt))
    K[0] = bound.stage(y)
    if h0 is None:
        h = min(T, 0.01 * rtol ** (1 / 5) / (np.linalg.norm(K[0]) + 1e-12) * 100)
    else:
        h = validation.positive(h0, "h0")
    h = max(min(h, T), 1e-14 * T)
    fac_min, fac_max, safety, expo = 0.2, 5.0, 0.9, -1 / DOPRI5.order
    while t < t_end:
        if len(ts) > max_steps:
            raise RuntimeError(f"integrate_adaptive: more than {max_steps} steps")
        h = min(h, t_end - t)
        y_new, en = step.attempt(y, K, h)
        while en > 1.0:
            h *= max(fac_min, safety * en**expo)
            if h < 1e-14 * max(1.0, abs(t)):
                raise RuntimeError(f"integrate_adaptive: step size underflow at t = {t}")
            y_new, en = step.attempt(y, K, h)
        dense.append((K.copy(), h))
        t = t + h if t_end - (t + h) > 1e-14 * max(1.0, abs(t_end)) else t_end
        # against drift in products of exponentials
        group_steps.reorthonormalise(sysm.group, y_new, rot)
        y = y_new
        ts.append(t)
        states.append(y.copy())
        K[0] = K[6] if not rot else bound.stage(y)  # FSAL in v; u restarts at 0 (Jr_inv(0) = I)
        h *= fac_max if en == 0 else min(fac_max, max(fac_min, safety * en**expo))
    return Trajectory(bound, np.array(ts), np.array(states), "dopri5", dense)


def integrate(system, y0, T, n_steps=None, rtol=None, atol=None, t0=0.0, backend="auto",
              method="cf4", **params):
    """Integrate ``system`` (a name of ``sasaki.layouts.SYSTEM_NAMES``, or a loaded system).

    Exactly one of ``n_steps`` (fixed steps of ``method``, ``"cf4"`` or
    ``"rk8"``, through the generated kernel) or ``rtol`` (adaptive RKMK
    DOPRI5(4), numpy) may be given; with neither, ``rtol = 1e-10``.

    Parameters
    ----------
    system : str, System or BoundSystem
    y0 : array_like, shape=[n]
        The initial state in the system's layout.
    T : float
        The duration, s.
    n_steps, rtol, atol, t0, backend, method
        As above; ``t0`` the start time, s.
    **params
        The system's parameters (``J`` in kg m^2, and ``eps`` / ``eps1``, ``eps2``
        ...: :data:`sasaki.layouts.PARAMS`).

    Returns
    -------
    Trajectory

    Raises
    ------
    sasaki.errors.InputError
        A parameter the system does not have (a misspelt option lands here too):
        the message names it and lists the system's parameters.
    """
    _check_param_names(system, params)
    if n_steps is not None and rtol is not None:
        raise ValueError("give n_steps (fixed step) or rtol (adaptive), not both")
    if n_steps is not None:
        return integrate_fixed(system, y0, T, n_steps, t0=t0, backend=backend, method=method,
                               **params)
    return integrate_adaptive(
        system, y0, T, rtol=1e-10 if rtol is None else rtol, atol=atol, t0=t0,
        backend=backend, **params,
    )


def _check_param_names(system, params: dict) -> None:
    """Refuse a keyword that is not a parameter of ``system``, naming it."""
    from .layouts import PARAMS

    name = system if isinstance(system, str) else getattr(system, "name", None)
    if name is None:  # a BoundSystem: its System's name
        name = getattr(getattr(system, "system", None), "name", None)
    if not isinstance(name, str) or name not in PARAMS:
        return  # an unknown system: load_system names it
    known = [p for p, _ in PARAMS[name]]
    for k in params:
        if k not in known:
            raise InputError(
                f"integrate: {k!r} is not a parameter of system {name!r} (its parameters: "
                f"{', '.join(known)}; the integrator's options: n_steps, rtol, atol, t0, "
                "backend, method)"
            )
