"""The generated dynamics at run time: :func:`load_system` and the objects it returns.

>>> import numpy as np, sasaki
>>> s = sasaki.load_system("cubic_tension")
>>> s.layout
[('R', 9), ('W0', 3), ('W1', 3), ('W2', 3)]
>>> [name for name, shape in s.params]
['J', 'Jinv', 'eps']
>>> J = np.diag([1.0, 2.0, 3.0])                        # kg m^2
>>> y = np.concatenate((np.eye(3).ravel(), [0.1, 0.2, 0.3], np.zeros(6)))
>>> f = s.rhs(y, J=J, eps=0.1)
>>> f.shape
(18,)
>>> fast, out = s.bind(J=J, eps=0.1), np.empty(18)
>>> bool(np.allclose(fast.rhs_into(y, out), f))        # into out, no checks
True

Two layers:

``System``  (what ``load_system`` returns) validates its keyword parameters
    on every call (:mod:`sasaki.validation`): ``J`` (3, 3), finite, symmetric
    and positive definite; ``Jinv`` optional (computed from ``J`` if omitted)
    and ``J @ Jinv ≈ I``; scalars finite and ``>= 0``.  Bad values raise a
    ``ValueError`` that names them.  A group system (``se3_*``, ``se2_*``,
    :data:`sasaki.layouts.GROUP_SYSTEMS`) takes the metric ``I`` (d, d) instead,
    checked the same way, ``Iinv`` optional; its state starts with the group
    element's matrix (:attr:`System.group`, :func:`sasaki.group.group_of`).
``BoundSystem``  (``System.bind(**params)``) validates once and then does no
    checking at all: the fast path for inner loops.  ``rhs_into(y, out)`` on
    preallocated C-contiguous float64 arrays is one ctypes call for C.

Shapes: ``y`` is ``(n,)`` or ``(..., n)`` in the layout of
:mod:`sasaki.layouts`; ``rhs`` returns the same shape, ``jacobian``
``(..., n, n)``.  ``integrate_fixed(y0, t0, h, n_steps)`` returns the CF4
states ``(n_steps+1, n)`` (row 0 is ``y0``); ``integrate_fixed_sens`` also
returns the trivialised state-transition matrix ``(n_triv, n_triv)`` (or
``(n_steps+1, n_triv, n_triv)`` with ``all_stm=True``): it maps a perturbation
``(theta_0, dv_0)`` of ``y0`` (``R0 -> R0 exp(hat(theta_0))``, vector entries
``+ dv_0``) to the resulting perturbation of the final state, in
:attr:`System.triv_layout` order (each ``R`` replaced by 3 coordinates).
"""
from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

import numpy as np

from sasaki import validation
from sasaki.defaults import STATE_ROTATION_TOL
from sasaki.errors import InputError
from sasaki.group import MatrixGroup, module_group
from sasaki.layouts import (
    GROUP_OF,
    GROUP_TRACKING_SYSTEMS,
    LAYOUTS,
    OUTPUTS,
    PARAMS,
    SE3_PLANT_PARAMS,
    SIGNED_PARAMS,
    SYSTEM_NAMES,
)
from sasaki.status import Status

from .backends import BACKEND_CHOICES, load_c_library, load_numpy_module, resolve_backend
from .backends import cf4 as _cf4
from .backends import rkmk as _rkmk

__all__ = ["load_system", "System", "BoundSystem", "check_params"]


def check_params(name: str, params: dict, signature=None) -> dict:
    """Validate and normalise the parameters of system ``name``.

    Returns a dict with float arrays for the metric and its inverse (C-contiguous:
    ``J``, ``Jinv`` (3, 3) on SO(3); ``I``, ``Iinv`` (d, d) on another group,
    :data:`sasaki.layouts.PARAMS`, or ``signature``, the ``(name, shape)`` pairs of a
    user's group system) and Python floats for the scalars.  Raises
    ``ValueError``/``TypeError``.
    """
    spec = dict(PARAMS[name] if signature is None else signature)
    unknown = set(params) - set(spec)
    if unknown:
        raise TypeError(
            f"{name}: unknown parameter(s) {sorted(unknown)}; expected {list(spec)}"
        )
    out = _metric_params(name, spec, params)
    if signature is None and name in GROUP_TRACKING_SYSTEMS:
        params = _se3_plant(name, params, out)
    for p, shape in spec.items():
        if shape != ():
            continue
        if p not in params:
            raise TypeError(f"{name}: missing scalar parameter {p!r}")
        check = validation.finite_scalar if p in SIGNED_PARAMS else validation.nonnegative
        out[p] = check(params[p], p)
    return out


def _metric_params(name: str, spec: dict, params: dict) -> dict:
    """The metric and its inverse of ``params``: the inverse computed when omitted."""
    mname, iname = [p for p, shape in spec.items() if shape != ()]
    if mname == "J":  # SO(3): the inertia
        if "J" not in params:
            raise TypeError(f"{name}: missing parameter 'J' (3x3 SPD inertia)")
        J = validation.inertia(params["J"])
        Jinv = params.get("Jinv")
        Jinv = np.linalg.inv(J) if Jinv is None else validation.inverse_inertia(Jinv, J)
        return {"J": np.ascontiguousarray(J), "Jinv": np.ascontiguousarray(Jinv)}
    d = spec[mname][0]
    if mname not in params:
        raise TypeError(f"{name}: missing parameter {mname!r} (the {d}x{d} symmetric "
                        "positive-definite metric)")
    M = validation.spd(params[mname], d, mname)
    Minv = params.get(iname)
    if Minv is None:
        Minv = np.linalg.inv(M)
    else:
        Minv = validation.real_array(Minv, iname, f"a real {d}x{d} matrix")
        err = float(np.abs(M @ Minv - np.eye(d)).max()) if Minv.shape == (d, d) else np.inf
        if not err <= validation.INVERSE_TOL:
            raise InputError(
                f"{iname} must be the inverse of {mname}, shape ({d}, {d}) with max "
                f"|{mname} {iname} - I| <= {validation.INVERSE_TOL:g}; omit {iname} to have "
                "it computed")
    return {mname: np.ascontiguousarray(M), iname: np.ascontiguousarray(Minv, dtype=float)}


def _se3_plant(name: str, params: dict, metric: dict) -> dict:
    """``params`` with an SE(3) closed loop's plant (:data:`~sasaki.layouts.SE3_PLANT_PARAMS`)
    checked: its ``Ip`` symmetric positive definite, ``Ipinv`` its inverse; when none of
    them is given, the model's (``Ip = I``, ``C_p = C``, ``K_p = K``, ``d = 0``: no model
    error).  ``metric``: the checked ``I`` (6, 6), ``Iinv``."""
    upper = [(i, j) for i in range(6) for j in range(i, 6)]
    if not any(p in params for p in SE3_PLANT_PARAMS):
        plant = {f"d_{k}": 0.0 for k in range(6)}
        plant.update({f"{q}_p": params[q] for q in ("C", "K") if q in params})
        for i, j in upper:
            plant[f"Ip_{i}{j}"] = float(metric["I"][i, j])
            plant[f"Ipinv_{i}{j}"] = float(metric["Iinv"][i, j])
        return {**params, **plant}
    if all(f"{m}_{i}{j}" in params for m in ("Ip", "Ipinv") for i, j in upper):
        Ip, Ipinv = (np.array([[float(params[f"{m}_{min(i, j)}{max(i, j)}"]) for j in range(6)]
                               for i in range(6)]) for m in ("Ip", "Ipinv"))
        validation.spd(Ip, 6, f"{name}: the plant metric Ip (from Ip_ij)")
        if not float(np.abs(Ip @ Ipinv - np.eye(6)).max()) <= validation.INVERSE_TOL:
            raise InputError(f"{name}: Ipinv_ij must be the entries of the inverse of Ip, with "
                             f"max |Ip Ipinv - I| <= {validation.INVERSE_TOL:g}")
    return params  # a missing one: the scalars' check names it


class System:
    """A generated system; see the module docstring."""

    def __init__(self, name: str, backend: str, module, clib=None):
        self.name = name
        self.backend = backend
        #: a user's group system (:mod:`sasaki.derive.lie.user`): layout, parameters and
        #: basis from its own module, not from :mod:`sasaki.layouts`
        self.user = hasattr(module, "BASIS")
        self.layout = [(f, s) for f, s in (module.LAYOUT if self.user else LAYOUTS[name])]
        self.params = [(p, tuple(sh)) for p, sh in (module.PARAMS if self.user else PARAMS[name])]
        #: the configuration group (:func:`sasaki.group.module_group`): its element is the
        #: state's first field, ``group.n_mat`` entries
        self.group = module_group(module)
        #: the group's key (:data:`sasaki.layouts.GROUP_OF`), or a user group's name
        self.group_name = str(module.GROUP) if self.user else GROUP_OF[name]
        self.n = int(module.N)
        self.n_triv = int(module.N_TRIV)
        self.rotations = tuple(module.ROTATIONS)
        self._rot_offsets = tuple(module.ROT_OFFSETS)
        d = self.group.dim
        self.triv_layout = [(f, d if f in self.rotations else s) for f, s in self.layout]
        #: the names of the metric and its inverse (``J``, ``Jinv`` on SO(3); ``I``, ``Iinv``)
        self.metric_names = tuple(p for p, sh in self.params if sh != ())
        if not self.user and tuple(module.LAYOUT) != tuple(LAYOUTS[name]):
            raise RuntimeError(f"{name}: generated layout {module.LAYOUT} != sasaki.layouts")
        self.module = module
        self.clib = clib
        self._scalars = [p for p, sh in self.params if sh == ()]
        self._bound: dict = {}
        #: derived output name -> slice into ``outputs(y)`` (tracking systems)
        self.output_slices: dict[str, slice] = {}
        i = 0
        for f, size in OUTPUTS.get(name, ()):
            self.output_slices[f] = slice(i, i + size)
            i += size

    def __repr__(self):
        return f"<sasaki system {self.name!r} backend={self.backend!r} n={self.n}>"

    def check_params(self, **params) -> dict:
        return check_params(self.name, params, self.params if self.user else None)

    def bind(self, **params) -> BoundSystem:
        """Validate ``params`` once; the result calls without any checking.

        The last few validated parameter sets are cached by value, so the
        validating methods (``rhs(y, **params)`` ...) stay cheap in loops.
        """
        try:
            key = tuple(
                (k, np.asarray(v, dtype=float).tobytes()) for k, v in sorted(params.items())
                if v is not None
            )
        except (TypeError, ValueError):
            key = None
        if key is not None:
            hit = self._bound.get(key)
            if hit is not None:
                return hit
        b = BoundSystem(self, self.check_params(**params))
        if key is not None:
            if len(self._bound) >= 8:
                self._bound.clear()
            self._bound[key] = b
        return b

    def rhs(self, y, out=None, **params):
        return self.bind(**params).rhs(y, out=out)

    def jacobian(self, y, out=None, **params):
        return self.bind(**params).jacobian(y, out=out)

    def stage(self, y, **params):
        return self.bind(**params).stage(y)

    def stage_jacobian(self, y, **params):
        return self.bind(**params).stage_jacobian(y)

    def outputs(self, y, **params):
        return self.bind(**params).outputs(y)

    def check_state(self, y0, name: str = "y0"):
        """``y0`` validated (:func:`sasaki.validation.state`): shape ``(n,)``, finite,
        rotation fields rotations to 1e-8 (on SE(3) and SE(2) the group field a
        homogeneous matrix, :func:`sasaki.validation.pose_like`); a new C-contiguous
        float64 array."""
        key = self.group_name
        if key == "SO3":
            return validation.state(y0, self.n, zip(self.rotations, self._rot_offsets), name)
        y = validation.state(y0, self.n, (), name)
        G = self.group
        for field, off in zip(self.rotations, self._rot_offsets):
            g = y[off : off + G.n_mat].reshape(G.matrix_shape)
            if isinstance(G, MatrixGroup):  # a user's group (System.user)
                G.element_of(g, name=f"{name}[{field}]")
            else:
                validation.pose_like(g, key, name=f"{name}[{field}]", tol=STATE_ROTATION_TOL)
        return y

    def integrate_fixed(self, y0, t0, h, n_steps, method="cf4", **params):
        b = self.bind(**params)
        t0, h, n_steps = _step_args(t0, h, n_steps)
        return b.integrate_fixed(self.check_state(y0), t0, h, n_steps, method=method)

    def integrate_fixed_sens(self, y0, t0, h, n_steps, all_stm=False, **params):
        b = self.bind(**params)
        t0, h, n_steps = _step_args(t0, h, n_steps)
        return b.integrate_fixed_sens(self.check_state(y0), t0, h, n_steps, all_stm=all_stm)


def _step_args(t0, h, n_steps) -> tuple[float, float, int]:
    """``t0`` finite, ``h`` finite and nonzero (negative integrates backwards),
    ``n_steps`` a whole number >= 0."""
    h = validation.finite_scalar(h, "h")
    if h == 0.0:
        raise ValueError("h must be a finite nonzero step, got 0.0")
    return validation.finite_scalar(t0, "t0"), h, validation.integer(n_steps, "n_steps", 0)


class BoundSystem:
    """A :class:`System` with validated parameters; no checks on calls."""

    def __init__(self, system: System, params: dict):
        self.system = system
        self.params = params
        self.n = system.n
        self.n_triv = system.n_triv
        m = system.module
        self._args = tuple(params[p] for p, _ in system.params)
        self._kw = dict(params)
        clib = system.clib
        self._ptrs: dict = {}
        self._rhs_p = None
        if clib is not None:
            P = np.concatenate(
                [params[p].ravel() for p in system.metric_names]
                + [np.array([params[s]]) for s in system._scalars]
            )
            self._P = np.ascontiguousarray(P)
            self._Pp = ctypes.c_void_p(self._P.ctypes.data)
            self._rhs_p = clib.rhs_p
            n = self.n
            self._shapes = {"rhs": (n,), "jac": (n, n)}
        self._np = m

    @property
    def c_params(self) -> ctypes.c_void_p | None:
        """The packed parameters ``(J, Jinv, scalars)`` as the generated C functions take
        them (a pointer valid while this object lives), ``None`` without a C library."""
        return getattr(self, "_Pp", None)

    # -- evaluation ---------------------------------------------------------
    def _ptr(self, a):
        # ndarray.ctypes.data costs ~1 us; cache it per array object.  The
        # cache holds a reference, so the id cannot be reused and numpy cannot
        # reallocate the buffer (resize refuses while referenced).
        hit = self._ptrs.get(id(a))
        if hit is not None and hit[0] is a:
            return hit[1]
        if len(self._ptrs) >= 16:
            self._ptrs.clear()
        p = ctypes.c_void_p(a.ctypes.data)
        self._ptrs[id(a)] = (a, p)
        return p

    def rhs_into(self, y, out):
        """Fast path: ``out[:] = f(y)`` for ONE state, no checks at all.

        ``y`` and ``out`` must be C-contiguous float64 arrays of shape
        ``(n,)``; for C this is a single ctypes call on cached pointers
        (reuse the same buffers across calls).  Returns ``out``.
        """
        f = self._rhs_p
        if f is not None:
            ptrs = self._ptrs
            a = ptrs.get(id(y))
            b = ptrs.get(id(out))
            if a is None or a[0] is not y:
                a = (y, self._ptr(y))
            if b is None or b[0] is not out:
                b = (out, self._ptr(out))
            f(a[1], self._Pp, b[1])
        else:
            self._np.rhs(y, *self._args, out=out)
        return out

    def rhs_caller(self, y, out):
        """Fastest path: a zero-argument callable doing ``out[:] = f(y)``.

        Binds the buffers once (``functools.partial`` over the raw ctypes
        function and cached pointers): refill ``y`` in place, call, read
        ``out``.  ``y``/``out``: C-contiguous float64 ``(n,)``; no checks.
        """
        import functools

        ok = y.flags.c_contiguous and out.flags.c_contiguous
        if not (ok and y.dtype == out.dtype == np.float64):
            raise ValueError("y and out must be C-contiguous float64 arrays")
        if y.shape != (self.n,) or out.shape != (self.n,):
            raise ValueError(f"y and out must have shape ({self.n},)")
        if self._rhs_p is None:
            return functools.partial(self._np.rhs, y, *self._args, out=out)
        call = functools.partial(self._rhs_p, self._ptr(y), self._Pp, self._ptr(out))
        call.buffers = (y, out)  # keep them alive
        return call

    def _call(self, fname, npfunc, y, shape, out):
        clib = self.system.clib
        if clib is None:
            return npfunc(y, *self._args, out=out)
        y = np.ascontiguousarray(y, dtype=float)
        if y.shape[-1:] != (self.n,):
            raise ValueError(
                f"{self.system.name}: y must have shape (..., {self.n}), got {y.shape}"
            )
        lead = y.shape[:-1]
        res = out if out is not None else np.empty(lead + shape)
        if not (res.flags.c_contiguous and res.dtype == np.float64 and res.shape == lead + shape):
            raise ValueError(f"out must be a C-contiguous float64 array of shape {lead + shape}")
        if y.ndim == 1:
            getattr(clib, fname + "_p")(y.ctypes.data, self._Pp, res.ctypes.data)
        else:
            m = int(np.prod(lead))
            getattr(clib, fname + "_batch_p")(m, y.ctypes.data, self._Pp, res.ctypes.data)
        return res

    def rhs(self, y, out=None):
        return self._call("rhs", self._np.rhs, y, (self.n,), out)

    def jacobian(self, y, out=None):
        return self._call("jac", self._np.jacobian, y, (self.n, self.n), out)

    def stage(self, y):
        return self._call("stage", self._np.stage, y, (self._np.N_STAGE,), None)

    def stage_jacobian(self, y):
        return self._call(
            "stage_jac", self._np.stage_jacobian, y, (self._np.N_STAGE, self.n_triv), None
        )

    def outputs(self, y):
        """Derived outputs (tracking systems): ``(..., n_out)`` in the order of
        :data:`sasaki.layouts.OUTPUTS`; see :meth:`System.output_slices`."""
        if not hasattr(self._np, "outputs"):
            raise AttributeError(f"{self.system.name} has no derived outputs")
        return self._call("outputs", self._np.outputs, y, (self._np.N_OUT,), None)

    # -- integration ---------------------------------------------------------
    def _y0(self, y0):
        y0 = np.ascontiguousarray(y0, dtype=float)
        if y0.shape != (self.n,):
            raise ValueError(f"{self.system.name}: y0 must have shape ({self.n},), got {y0.shape}")
        return y0

    def _steps(self, n_steps, rows: int = 0) -> int:
        """``n_steps`` as an int ``>= 0`` whose ``n_steps + 1 + rows`` states fit the
        memory limit (:func:`sasaki.bvp.budget.check_memory`)."""
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        _check_states(n_steps + 1 + rows, self.n, self.system.name)
        return n_steps

    def integrate_fixed(self, y0, t0, h, n_steps, method="cf4"):
        """Fixed steps of ``method``: ``"cf4"`` (order 4) or ``"rk8"`` (RKMK8).

        Returns the states, ``shape=[n_steps + 1, n]`` (row 0 is ``y0``).
        """
        y0 = self._y0(y0)
        n_steps = self._steps(n_steps)
        fn = self._kernel(method, False)
        if fn is None:
            if method == "rk8":
                return _rkmk.rkmk_integrate(self._np, y0, float(h), n_steps, self._kw)
            return _cf4.cf4_integrate(self._np, y0, float(h), n_steps, self._kw)
        states = np.empty((n_steps + 1, self.n))
        fn(y0.ctypes.data, float(t0), float(h), n_steps, self._Pp, states.ctypes.data)
        return states

    def integrate_located(self, y0, h, n_steps, M_max, max_switches, limit=None):
        """CF4 with every crossing of ``|M_raw|_2 = M_max`` located, in one C call
        (``kernels/located.h``; systems with the output ``M_raw``, the closed loops).

        Returns ``(states shape=[n_steps + 1, n], switch times list, complete)``,
        ``complete`` False when a switch beyond ``max_switches`` stopped the run
        (the states after it are not computed; the caller says why); or None
        without the C entry point (the numpy backend; the caller then runs the
        reference loop of :func:`sasaki.tracking._integrate_located_py`).  A
        :class:`sasaki.bvp.budget.RunLimit` ``limit`` is checked inside the run:
        once spent, :class:`sasaki.errors.TimeLimitError` (``BudgetSpent``).
        """
        fn = None if self.system.clib is None else self.system.clib.cf4_located_p
        if fn is None or "M_raw" not in self.system.output_slices:
            return None
        y0 = self._y0(y0)
        n_steps = self._steps(n_steps)
        states = np.empty((n_steps + 1, self.n))
        events = np.empty(max(int(max_switches), 1))
        rc = fn(y0.ctypes.data, float(h), n_steps, self._Pp, float(M_max),
                states.ctypes.data, events.ctypes.data, int(max_switches),
                0 if limit is None else limit.ptr)
        if limit is not None:
            limit.check_status(rc, f"{self.system.name}: the tracking run")
        if rc == Status.SWITCHES_FULL:
            return states, [float(k) * h for k in events], False
        if rc < 0:
            raise RuntimeError(f"{self.system.name}: cf4_located_p failed ({rc})")
        return states, [float(k) * h for k in events[:rc]], True

    def _kernel(self, method, cols):
        """The C entry point of ``method`` (``cols``: the column-sensitivity one), or None."""
        if method not in ("cf4", "rk8"):
            raise ValueError(f"method must be 'cf4' or 'rk8', got {method!r}")
        clib = self.system.clib
        if clib is None:
            return None
        return getattr(clib, f"{method}_sens_cols_p" if cols else f"{method}_p")

    def integrate_sens_cols(self, y0, t0, h, n_steps, cols, method="cf4"):
        """States and the columns ``cols`` of the trivialised STM of the discrete flow.

        Returns ``(states shape=[n_steps + 1, n], S shape=[n_triv, len(cols)])``;
        ``S`` is the exact derivative of the final state (trivialised, see the
        module docstring) along the unit directions ``cols``.
        """
        y0 = self._y0(y0)
        n_steps = self._steps(n_steps)
        cols = np.ascontiguousarray(cols, dtype=np.intc)
        if cols.ndim != 1 or cols.size == 0 or cols.min() < 0 or cols.max() >= self.n_triv:
            raise ValueError(f"cols must be indices in 0..{self.n_triv - 1}, got {cols.tolist()}")
        fn = self._kernel(method, True)
        if fn is None:
            if method == "rk8":
                return _rkmk.rkmk_integrate(self._np, y0, float(h), n_steps, self._kw, cols=cols)
            states, stm = self.integrate_fixed_sens(y0, t0, h, n_steps)
            return states, stm[:, cols]
        states = np.empty((n_steps + 1, self.n))
        S = np.empty((self.n_triv, cols.size))
        fn(y0.ctypes.data, float(t0), float(h), n_steps, self._Pp, int(cols.size),
           cols.ctypes.data, states.ctypes.data, S.ctypes.data)
        return states, S

    def integrate_segments(self, y0s, h, steps, cols=None, limit=None):
        """RKMK8 on independent segments, in one C call (a spline's, :mod:`sasaki.spline`).

        Parameters
        ----------
        y0s : array_like, shape=[M, n]
            The start states.
        h : array_like, shape=[M]
            Step lengths.
        steps : array_like of int, shape=[M]
            Steps per segment, each ``>= 0``.
        cols : array_like of int, optional
            Trivialised directions whose tangents to carry (as
            :meth:`integrate_sens_cols`).
        limit : sasaki.bvp.budget.RunLimit, optional
            A deadline and/or step budget for all the segments together, checked
            inside the C run (before every step; the numpy fallback: before every
            segment).  Once spent: :class:`sasaki.errors.TimeLimitError`
            (``BudgetSpent``).

        Returns
        -------
        states : ndarray, shape=[sum(steps + 1), n]
            Segment after segment, each from its start state.
        S : ndarray, shape=[M, n_triv, len(cols)], or None without ``cols``
        """
        y0s = np.ascontiguousarray(y0s, dtype=float)
        h = np.ascontiguousarray(h, dtype=float)
        steps = np.ascontiguousarray(steps, dtype=np.int64)
        M = y0s.shape[0]
        if y0s.shape != (M, self.n) or h.shape != (M,) or steps.shape != (M,):
            raise ValueError(f"y0s {y0s.shape}, h {h.shape} and steps {steps.shape} must be "
                             f"(M, {self.n}), (M,), (M,)")
        if M and steps.min() < 0:
            raise ValueError(f"steps must be >= 0, got {int(steps.min())}")
        if M:
            self._steps(int(steps.sum()), M - 1)
        nc = 0 if cols is None else len(cols)
        fn = None if self.system.clib is None else self.system.clib.rk8_segments_p
        if fn is None:
            parts = []
            for i in range(M):
                if limit is not None:
                    limit.charge(int(steps[i]))
                parts.append(self.integrate_sens_cols(y0s[i], 0.0, h[i], steps[i], cols, "rk8")
                             if nc else
                             (self.integrate_fixed(y0s[i], 0.0, h[i], steps[i], "rk8"), None))
            S = np.array([p[1] for p in parts]) if nc else None
            return np.concatenate([p[0] for p in parts]), S
        c = np.ascontiguousarray(np.arange(0) if cols is None else cols, dtype=np.intc)
        if nc and (c.min() < 0 or c.max() >= self.n_triv):
            raise ValueError(f"cols must be indices in 0..{self.n_triv - 1}, got {c.tolist()}")
        states = np.empty((int(steps.sum()) + M, self.n))
        S = np.empty((M, self.n_triv, nc)) if nc else None
        rc = fn(M, y0s.ctypes.data, h.ctypes.data, steps.ctypes.data, self._Pp, nc,
                c.ctypes.data, states.ctypes.data, 0 if S is None else S.ctypes.data,
                0 if limit is None else limit.ptr)
        if limit is not None:
            limit.check_status(rc, f"{self.system.name}: the segments' integration")
        if rc != Status.OK:
            raise RuntimeError(f"{self.system.name}: rk8_segments_p failed ({rc})")
        return states, S

    def integrate_fixed_sens(self, y0, t0, h, n_steps, all_stm=False):
        y0 = self._y0(y0)
        n_steps = self._steps(n_steps)
        clib = self.system.clib
        nt = self.n_triv
        if clib is None:
            states, stms = _cf4.cf4_integrate(self._np, y0, float(h), n_steps, self._kw, sens=True)
            return states, (stms if all_stm else stms[-1].copy())
        states = np.empty((n_steps + 1, self.n))
        stm = np.empty((nt, nt))
        allp = None
        if all_stm:
            stms = np.empty((n_steps + 1, nt, nt))
            allp = stms.ctypes.data
        clib.cf4_sens_p(
            y0.ctypes.data, float(t0), float(h), n_steps, self._Pp,
            states.ctypes.data, stm.ctypes.data, allp,
        )
        return states, (stms if all_stm else stm)


def _check_states(rows: int, n: int, name: str) -> None:
    """Refuse a run of ``rows`` stored states over the memory limit, before the allocation."""
    from sasaki.bvp.budget import check_memory, states_bytes

    check_memory(states_bytes(rows, n), f"{name}: an integration storing {rows:,} states",
                 "fewer steps (a larger step or a shorter horizon)")


def load_system(name: str | os.PathLike, backend: str = "auto", directory=None) -> System:
    """Load the generated system ``name`` (one of ``sasaki.layouts.SYSTEM_NAMES``), or a
    user's group system by its file.

    Only the numpy backend lacks nothing but speed: its ``integrate_fixed``
    runs the reference CF4 of :mod:`sasaki.backends.cf4` in Python.

    Parameters
    ----------
    name : str
        A system of :data:`sasaki.layouts.SYSTEM_NAMES` (``"cubic"``,
        ``"quintic_tension"``, ``"sasaki_tso3"``, ...) or of
        :data:`sasaki.layouts.GROUP_SYSTEMS` (``"se3_cubic"``, ``"se2_geodesic"``,
        ...: parameters ``I`` and optionally ``Iinv``, the state's first field the
        group element, :attr:`System.group`); or the path of a user's group
        system, ``DIR/numpy_<group>_<family>.py`` written by
        :func:`sasaki.derive.lie.user.derive_user_group` (or its name with
        ``directory=DIR``): its layout, parameters and basis are the file's, its
        group the :class:`sasaki.group.MatrixGroup` of the basis, and it runs on
        the numpy backend only (``backend="c"`` is an
        :class:`~sasaki.errors.InputError`).
    backend : {"auto", "c", "numpy"}, optional
        ``"auto"`` (``$SASAKI_BACKEND``, else C if a compiler runs, else numpy
        with one :class:`sasaki.backends.BackendFallbackWarning`), ``"c"`` (raises
        :class:`sasaki.errors.CompilationError` if it cannot build) or
        ``"numpy"``.
    directory : str or pathlib.Path, optional
        Where the generated files are (default: the ``sasaki.generated``
        package); used by the tests to load code rendered into a temporary
        folder.

    Returns
    -------
    System
        The system (one object per loaded code, so its cache of bound
        parameter sets outlives a call): ``rhs``, ``jacobian``,
        ``integrate_fixed``, ``bind`` in the layout ``System.layout``.

    Raises
    ------
    ValueError
        For an unknown ``name`` or ``backend``.

    Examples
    --------
    >>> import sasaki
    >>> s = sasaki.load_system("cubic", backend="numpy")
    >>> s.name, s.backend, s.n
    ('cubic', 'numpy', 18)
    """
    seen = _loaded_before(name, backend, directory)
    if seen is not None:
        return seen
    user = _user_source(name, directory)
    if user is not None:
        return _load_user(*user, backend)
    if name not in SYSTEM_NAMES:  # the group systems among them
        raise ValueError(f"unknown system {name!r}; expected one of {', '.join(SYSTEM_NAMES)}")
    which = resolve_backend(backend)
    module = load_numpy_module(name, directory)
    # the C source's stamp before its load: a file changed meanwhile reloads next time
    path = _c_source(name) if which == "c" and directory is None else None
    stamp = _stamp(path)
    clib = load_c_library(name, directory) if which == "c" else None
    # one System per loaded code, so its cache of bound parameter sets (and what
    # a solver keeps on it) outlives a call: a sweep loads its systems at every point
    key = (name, which, id(module), id(clib))
    system = _SYSTEMS.get(key)
    if system is None or system.module is not module or system.clib is not clib:
        system = _SYSTEMS[key] = System(name, which, module, clib)
    if directory is None:
        _LOADED[_load_key(name, backend)] = (system, path, stamp)
    return system


_SYSTEMS: dict = {}
#: the built-in systems loaded from the default folder: (name, backend, the
#: environment that picks the backend and the build) -> (system, its C source or
#: None, that file's (mtime, size) when it was loaded)
_LOADED: dict = {}


def _load_key(name, backend: str) -> tuple:
    env = os.environ
    return (name, backend, env.get("SASAKI_BACKEND"), env.get("CC"),
            env.get("SASAKI_ISA_FLAGS"))


def _c_source(name: str) -> str:
    from .backends import generated_dir

    return os.path.join(generated_dir(), f"c_{name}.c")


def _stamp(path: str | None) -> tuple | None:
    """``(mtime_ns, size)`` of ``path`` (``None`` without a file, or when it is gone)."""
    if path is None:
        return None
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def _loaded_before(name, backend: str, directory) -> System | None:
    """The system of an earlier :func:`load_system` of the built-in ``name`` on
    ``backend`` from the default folder, when nothing it was loaded from has changed
    since: the same environment (``$SASAKI_BACKEND``, ``$CC``, ``$SASAKI_ISA_FLAGS``),
    its numpy module still the imported one, and its C source the same modification
    time and size (one ``stat``, the check :func:`sasaki.backends.load_c_library`
    makes: a regenerated file is rebuilt and loaded by the full load); else ``None``."""
    if directory is not None or type(name) is not str:
        return None
    hit = _LOADED.get(_load_key(name, backend))
    if hit is None:
        return None
    system, path, stamp = hit
    if path is not None and (stamp is None or _stamp(path) != stamp):
        return None
    if sys.modules.get(system.module.__name__) is not system.module:
        return None
    return system


def _user_source(name, directory) -> tuple[str, Path] | None:
    """``(system name, folder)`` of a user's group system file named by ``name`` (a path
    ending ``.py``, or a name outside the built-in systems whose file is in
    ``directory``); ``None`` for a built-in system."""
    if not isinstance(name, (str, os.PathLike)):
        raise ValueError(f"system must be a name or a file path, got {name!r}")
    text = os.fspath(name)
    if text.endswith(".py"):
        path = Path(text) if directory is None else Path(directory) / text
        if not path.name.startswith("numpy_"):
            raise InputError(f"{text!r} is not a system file: its name must be "
                             "numpy_<group>_<family>.py (python -m sasaki.derive.lie.user)")
        return path.name[len("numpy_"):-3], path.parent
    if text in SYSTEM_NAMES or directory is None:
        return None
    return (text, Path(directory)) if (Path(directory) / f"numpy_{text}.py").is_file() else None


def _load_user(name: str, folder: Path, backend: str) -> System:
    """The :class:`System` of a user's group file ``folder/numpy_<name>.py`` (numpy)."""
    if backend not in BACKEND_CHOICES:
        raise ValueError(f"backend must be one of {BACKEND_CHOICES}, got {backend!r}")
    if backend == "c":
        raise InputError(f"{name}: a user's group has no C code (its kernels need a group "
                         "header); pass backend='numpy' or 'auto'")
    path = folder / f"numpy_{name}.py"
    if not path.is_file():
        raise InputError(f"no system file {path}; write it with python -m "
                         "sasaki.derive.lie.user --basis ... --name ... --out DIR")
    module = load_numpy_module(name, folder)
    if getattr(module, "BASIS", None) is None or getattr(module, "NAME", None) != name:
        raise InputError(f"{path} is not a user's group system (no BASIS, or NAME is not "
                         f"{name!r}); write it with python -m sasaki.derive.lie.user")
    G = module_group(module)
    if tuple(module.LAYOUT[0]) != ("g", G.n_mat) or any(s != G.dim for _, s in module.LAYOUT[1:]):
        raise InputError(f"{path}: its layout {module.LAYOUT} does not fit its basis "
                         f"({G.dim} matrices {G.matrix_shape}); derive it again")
    key = (name, "numpy", id(module), None)
    system = _SYSTEMS.get(key)
    if system is None or system.module is not module:
        system = _SYSTEMS[key] = System(name, "numpy", module)
    return system
