"""The boundary data of one solve (possibly scaled for continuation) and its flat guess."""
from __future__ import annotations

import copy
import math

import numpy as np

from ..connection import nabla_basis
from .budget import TimeBudget, TooLarge, memory_limit, seconds_per_residual, states_bytes
from .flat import euclidean_guess
from .shooting import Iterate

__all__ = ["Instance", "auto_steps", "connection_operators", "flat_guess", "free_motion",
           "frequency", "metric_rate", "ratio_rate"]

#: the rotation coordinates leading a twist of the groups whose algebra is more than
#: rotations (:meth:`Instance.lifted`)
_ROTATION_COORDS = {"SE3": 3, "SE2": 1}


def _same_translation(G, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The twist with rotation part ``w`` whose ``exp`` has the translation of
    ``exp(X)`` (and so the same pose when ``w`` is another preimage of ``X``'s
    rotation): the translation part of ``exp((w, v))`` is ``V(w) v``, linear in ``v``,
    so ``V(w)`` is read off the ``exp`` of the basis twists and ``v`` solved by least
    squares (``V(w)`` is singular when ``|w|`` is a multiple of ``2 pi``)."""
    r, d = w.size, G.dim
    p = G.exp(X)[:-1, -1]
    basis = np.zeros((d - r, d))
    basis[:, :r] = w
    basis[:, r:] = np.eye(d - r)
    V = G.exp(basis)[:, :-1, -1].T
    v = np.linalg.lstsq(V, p, rcond=None)[0]
    return np.concatenate([w, v])


class Instance:
    """Boundary data, possibly scaled by a continuation parameter s in (0, 1].

    ``bound`` is the bound system the instance is shot with (continuation in
    the inertia gives each instance its own); ``None`` for data-only uses.  On a
    group other than SO(3) (``spec.group``) ``R0``, ``R1`` are its elements (poses)
    and the velocities its body twists.
    """

    def __init__(self, spec, T, R0, R1, Om0, Om1, W1_0, W1_T, s=1.0, s_vel=None, bound=None):
        """``s`` scales the rotation ``log(R0^T R1)``; ``s_vel`` (default ``s``) the
        velocity data (``Omega``, ``W1``)."""
        self.spec = spec
        self.T = T
        self.bound = bound
        G = spec.G
        sv = s if s_vel is None else s_vel
        self.R0 = R0
        self._ends: tuple | None = (R0, R1)  # the X of the data, computed when first read
        self._X: np.ndarray | None = None
        if s == 1.0:
            self.R1 = R1
        else:
            X = G.log(G.between(R0, R1))
            self.R1 = G.compose(R0, G.exp(s * X))
            self.X = s * X
        self.Om0, self.Om1 = sv * Om0, sv * Om1
        self.jets0, self.jetsT = {}, {}
        if spec.name in ("quintic_tension", "min_command_clamped"):
            self.jets0["W1"], self.jetsT["W1"] = sv * W1_0, sv * W1_T
        elif spec.name == "min_command_mixed":
            self.jets0["W1"], self.jetsT["M"] = sv * W1_0, np.zeros(spec.dim)
        elif spec.name == "natural_quintic_tension":
            self.jets0["W2"], self.jetsT["W2"] = np.zeros(spec.dim), np.zeros(spec.dim)
        elif spec.name == "min_command":
            # the natural condition M = 0 at T (sasaki.bvp.problems); at t = 0 it is
            # built into the start map
            self.jetsT["M"] = np.zeros(spec.dim)

    @property
    def X(self) -> np.ndarray:
        """The twist ``s log(R0^-1 R1)`` of the data (``log(R0^-1 R1)`` at ``s = 1``),
        from the ends given to the constructor (a copy moved by :meth:`toward` keeps
        it); computed when first read: a solve from a given curve reads it only on
        the rungs of the flat guess, and on SE(3) the logarithm of one pose costs as
        much as a plain residual."""
        if self._X is None:
            assert self._ends is not None
            G = self.spec.G
            self._X = G.log(G.between(*self._ends))
        return self._X

    @X.setter
    def X(self, value: np.ndarray) -> None:
        self._X, self._ends = value, None

    def guess_jets(self) -> tuple[dict, dict]:
        """The jet conditions of the flat guess at both ends: the data's own, and for
        ``min_command`` its natural condition ``"M"`` at both ends
        (:func:`~sasaki.bvp.flat.euclidean_guess`)."""
        if self.spec.name == "min_command":
            return {"M": np.zeros(self.spec.dim)}, self.jetsT
        return self.jets0, self.jetsT

    def lifted(self, k):
        """The same data with the flat guess ending at another preimage of ``R0^T R1``:
        ``X + 2 pi k n`` about the axis ``n`` of ``X`` (of ``Omega0 + Omega1`` when ``X``
        is ~0), i.e. the flat curve turns ``k`` more times; ``(instance, sign)``, the
        sign of ``(Omega0 + Omega1) . n`` (the winding the velocities prefer).

        On SE(3) and SE(2) the rotation part of the twist ``X`` (its first ``r``
        coordinates, ``r`` = 3 or 1) is lifted so, and its translation part is solved
        again so that ``exp`` keeps the same end pose (:func:`_same_translation`)."""
        new = copy.copy(self)
        r = _ROTATION_COORDS.get(self.spec.group, self.spec.dim)
        ax, om = self.X[:r], (self.Om0 + self.Om1)[:r]
        if float(np.linalg.norm(ax)) < 1e-6:
            ax = om
            if float(np.linalg.norm(ax)) < 1e-12:
                ax = np.eye(r)[-1]
        n = ax / np.linalg.norm(ax)
        if r == self.spec.dim:
            new.X = self.X + 2.0 * math.pi * k * n
        else:
            new.X = _same_translation(self.spec.G, self.X, self.X[:r] + 2.0 * math.pi * k * n)
        return new, 1.0 if float(om @ n) >= 0.0 else -1.0

    def toward(self, R_free: np.ndarray, Om_free: np.ndarray, s: float) -> Instance:
        """The data with its end moved toward the free motion's end: ``R(T) = R_f
        exp(s log(R_f^T R1))``, ``Omega(T) = (1 - s) Omega_f + s Omega1``, the ``W1``
        data scaled by ``s``.  At ``s = 0`` the free motion itself
        (:func:`free_motion`) solves every problem; at ``s = 1`` this is the data."""
        new = copy.copy(self)
        if s != 1.0:
            new.R1 = self.spec.G.geodesic(R_free, self.R1, s)
            new.Om1 = (1.0 - s) * Om_free + s * self.Om1
            new.jets0 = {f: s * v for f, v in self.jets0.items()}
            new.jetsT = {f: s * v for f, v in self.jetsT.items()}
        return new

    def y0_known(self):
        """The initial state ``(n,)`` with the unknown jets zeroed."""
        y, state = np.zeros(self.spec.n), self.spec.state
        y[: self.spec.n_mat] = self.R0.ravel()
        y[state["W0"]] = self.Om0
        for f, v in self.jets0.items():
            y[state[f]] = v
        return y

    def targets(self):
        """The matched jets at ``t = T``: field -> ``(d,)`` (``"W0"`` always, also for
        the geodesic, whose start map and rows read it only through
        :meth:`~sasaki.bvp.problems.ProblemSpec.linear_maps`)."""
        return {"W0": self.Om1, **self.jetsT}


def flat_guess(spec, params, inst: Instance, M: int) -> tuple[Iterate, np.ndarray]:
    """The flat (Euclidean) guess on ``M`` segments: ``(iterate, jets (M + 1, order + 1,
    d))``."""
    times = [inst.T * i / M for i in range(M + 1)]
    x, jets = euclidean_guess(
        spec, params, inst.T, inst.X, inst.Om0, inst.Om1, *inst.guess_jets(), times
    )
    u0 = np.concatenate([jets[0, int(f[1:])] for f in spec.unknown])
    nodes, G = [], spec.G
    for i in range(1, M):
        y, nm = np.empty(spec.n), G.n_mat
        y[:nm] = G.compose(inst.R0, G.exp1(x[i])).ravel()  # one vector: the fast path
        y[nm:] = jets[i].ravel()
        nodes.append(y)
    return Iterate(u0, nodes), jets


def free_motion(inst: Instance, M: int, n: int, method: str,
                budget: TimeBudget | None = None) -> tuple[Iterate, np.ndarray]:
    """The free motion from ``R0, Omega0`` (every higher jet zero) on ``M`` segments of
    ``n`` steps: ``(iterate, state at T)``.

    Raises :class:`~sasaki.bvp.budget.TooLarge` (the ladder step fails) when one
    segment's ``n + 1`` states exceed the memory limit, and with a ``budget``
    :class:`~sasaki.bvp.budget.BudgetSpent` when the ``M n`` steps would outlast it,
    both before anything is integrated.

    It is a geodesic of the metric (Euler's equations of the free rigid body,
    ``W1 = D_t W0 = 0``), so it is stationary for every functional here (each
    term ``|W_k|^2`` with ``k >= 1`` vanishes to second order, the energy term is
    stationary on a geodesic): an exact solution of every problem whose end data
    are its own end state, :meth:`Instance.toward` at ``s = 0``.  The generated
    system keeps the zero jets exactly zero, so the iterate is exact at the
    discrete level too.
    """
    need = states_bytes(n + 1, inst.spec.n)
    if need > memory_limit():
        raise TooLarge(f"the free motion at {n:,} steps per segment needs ~{need / 2**30:.3g} "
                       f"GiB, over the memory limit of {memory_limit() / 2**30:.3g} GiB")
    if budget is not None:
        backend = "numpy" if inst.bound.system.clib is None else "c"
        budget.check(seconds_per_residual(M, n, inst.spec.n_triv, backend, jac=False))
    y = np.zeros(inst.spec.n)
    y[: inst.spec.n_mat] = inst.R0.ravel()
    y[inst.spec.state["W0"]] = inst.Om0
    nodes, h = [], inst.T / M / n
    for i in range(M):
        with np.errstate(all="ignore"):
            y = inst.bound.integrate_fixed(y, inst.T * i / M, h, n, method)[-1].copy()
        if i < M - 1:
            nodes.append(y)
    u0 = np.zeros(inst.spec.dim * len(inst.spec.unknown))
    return Iterate(u0, nodes), y


def frequency(spec, params, jets) -> float:
    """A time-scale estimate 1/s from the guess jets, the metric and the tension
    parameters: the coarse steps' rate (:func:`auto_steps`).

    On SO(3) it is :func:`ratio_rate`.  On the other groups twice
    :func:`metric_rate` of the jets (``_METRIC_RATE_FACTOR``), the rates of the jet
    equations measured in the metric's own norm (1/s whatever units the twists mix),
    with the same tension and actuator terms.  The eigenvalue ratio of a metric that
    mixes kg m^2 with kg is no rate: on the SE(3) benchmark's body in water (ratio 88)
    it gave 20 to 30 times the metric rate, and as many coarse steps.
    """
    if spec.group == "SO3" and spec.user is None:
        return ratio_rate(spec, params, jets)
    I = params.get(spec.metric)  # noqa: E741
    lam = 1e-3 if I is None else max(1e-3, _METRIC_RATE_FACTOR * metric_rate(spec.G, I, jets))
    return _parameter_rates(params, lam)


#: the metric rate's weight in :func:`frequency`: at 1 the coarse steps were too few for
#: the shooting on coupled metrics (the SE(3) benchmark's body in water, pair 2: on 3
#: coarse steps Newton converged to a discrete solution |F| 0.4 from the curve's and
#: spent 0.26 s failing where 6 steps solve in 13 ms); on SO(3) data the eigenvalue-ratio
#: estimate is 1.5 times the metric rate at the median (0.75 to 3.6, 5 to 95 %)
_METRIC_RATE_FACTOR = 2.0


def ratio_rate(spec, params, jets) -> float:
    """SO(3)'s rate (1/s): ``|W_k|^(1 / (k + 1))`` of the guess jets ``(m, order + 1,
    3)``, ``(l_max / l_min - 1) |W0|`` for an inertia with eigenvalues ``l``, and the
    tension and actuator rates.

    ``(l_max / l_min - 1) |W0|`` is the rate of Euler's equations of the free body,
    ``|J^-1 (J W0 x W0)| <= (l_max / l_min - 1) |W0|^2`` (the nutation of a strongly
    anisotropic body spinning fast is much faster than its spin).
    """
    lam = 1e-3
    mags = [0.0] * jets.shape[1]
    for r in jets.tolist():  # (m, order + 1, 3): floats, no per-jet numpy calls
        for k, (x, y, z) in enumerate(r):
            mags[k] = max(mags[k], x * x + y * y + z * z)
    for k, m2 in enumerate(mags):
        lam = max(lam, m2 ** (0.5 / (k + 1)))
    J = params.get(spec.metric)
    if J is not None:
        lam = max(lam, (_eigenvalue_ratio(J) - 1.0) * math.sqrt(mags[0]))
    return _parameter_rates(params, lam)


#: ``l_max / l_min`` of the inertias seen, by their bytes (:func:`_eigenvalue_ratio`)
_RATIOS: dict = {}


def _eigenvalue_ratio(J) -> float:
    """``l_max / l_min`` of the inertia ``J``, kept by its bytes: a solve's every rung,
    and an SE(3) solve's rotation solve, ask for that of the same inertia (the same
    float: the same ``eigvalsh`` of the same bytes)."""
    J = np.asarray(J, dtype=float)
    key = (J.shape, J.tobytes())
    r = _RATIOS.get(key)
    if r is None:
        ev = np.linalg.eigvalsh(J)
        r = float(ev[-1] / ev[0])
        if len(_RATIOS) >= 64:
            _RATIOS.clear()
        _RATIOS[key] = r
    return r


def _parameter_rates(params, lam: float) -> float:
    """``lam`` and the rates of the tensions and of the actuator, the largest."""
    for p in ("eps", "eps2"):
        lam = max(lam, params.get(p, 0.0))
    lam = max(lam, math.sqrt(params.get("eps1", 0.0)))
    if "C" in params:  # the actuator's bandwidth (min_command)
        lam = max(lam, 1.0 / params["C"])
    return lam


def connection_operators(G, I) -> np.ndarray:  # noqa: E741
    """``(d, 2, d, d)``: ``[i, 0] = S N(e_i) S^-1`` and ``[i, 1] = S N'(e_i) S^-1``
    with ``S = I^(1/2)``, ``N(W) eta = nabla_W eta`` and ``N'(W) eta = nabla_eta W``, so
    the operator norm of ``sum_i W_i [i, 0]`` is that of ``eta -> nabla_W eta`` in the
    metric's norm.

    ``N`` is :func:`sasaki.connection.nabla_basis`, and ``nabla_eta xi = nabla_xi eta -
    [xi, eta]`` (the connection is torsion free).  Cached per group and metric (a solve asks for
    them at every rung); the array is read-only.
    """
    I = np.ascontiguousarray(I, dtype=float)  # noqa: E741
    key = (id(G), I.shape, I.tobytes())
    hit = _OPERATORS.get(key)
    if hit is not None:
        return hit[1]
    w, V = np.linalg.eigh(I)
    S, Si = (V * np.sqrt(w)) @ V.T, (V / np.sqrt(w)) @ V.T
    ads = np.array([np.asarray(G.ad(e), float) for e in np.eye(I.shape[0])])
    N = nabla_basis(G, I)
    AB = np.stack([S @ N @ Si, S @ (N - ads) @ Si], axis=1)
    AB.flags.writeable = False
    if len(_OPERATORS) >= 32:
        _OPERATORS.pop(next(iter(_OPERATORS)))
    _OPERATORS[key] = (G, AB)  # G held: its id stays its own while cached
    return AB


#: :func:`connection_operators` by ``(id(G), shape, bytes of I)``: ``(G, operators)``
_OPERATORS: dict = {}


def metric_rate(G, I, jets) -> float:  # noqa: E741
    """``max_k (sqrt(2) max(|N(W_k)|, |N'(W_k)|))^(1 / (k + 1))`` over the jets ``(m,
    order + 1, d)``: the rates the connection gives the jet equations ``W_k' = W_(k+1)
    - nabla_(W_0) W_k`` (a perturbation of ``W_0`` grows through ``nabla W_k``, of
    ``W_k`` through ``nabla_(W_0)``), in the metric's norm
    (:func:`connection_operators`).

    ``|.|`` is the Frobenius norm, between the operator norm and ``sqrt(d)`` times
    it, and ten times cheaper than the latter here (no SVD per jet).  For the
    bi-invariant metric of SO(3) (``N(W) = ad_W / 2``) the rate is ``|W_k|^(1 / (k +
    1))``, the first term of the SO(3) estimate.
    """
    AB = connection_operators(G, I)
    W = np.asarray(jets, dtype=float)
    m, K, d = W.shape
    # every N(W_k) and N'(W_k) in one product: rows (jet, k), columns (A | B) entries
    X = W.reshape(m * K, d) @ AB.reshape(d, 2 * d * d)
    top = np.sqrt((X.reshape(m, K, 2 * d * d) ** 2).reshape(m, K, 2, d * d).sum(axis=3)
                  .max(axis=(0, 2)))
    return max((math.sqrt(2.0) * float(t)) ** (1.0 / (k + 1)) for k, t in enumerate(top))


def auto_steps(spec, params, T, jets, M, steps_per_unit, min_steps) -> int:
    """Coarse steps per segment: ``steps_per_unit * T * frequency`` in total, at least
    ``min_steps`` per segment."""
    lam = frequency(spec, params, jets)
    total = max(min_steps * M, int(math.ceil(T * lam * steps_per_unit)))
    return max(min_steps, int(math.ceil(total / M)))
