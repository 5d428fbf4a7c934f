"""``solve_bvp``: validation, initial guess, step-count control, continuation."""
from __future__ import annotations

import copy
import math

import numpy as np

from sasaki import so3
from sasaki.errors import BVPConvergenceError
from sasaki.integration import Trajectory

from .kernel import SensKernel
from .problems import STATE, get_problem
from .shooting import Best, Iterate, Shooter, euclidean_guess
from .solution import BVPSolution

__all__ = ["solve_bvp"]

# smallest continuation step in the data parameter s before a path is abandoned, and the
# number of failed steps after which it is abandoned anyway (a fold of the path: steps
# shrink to nothing against it)
_DS_MIN = 1.0 / 1024
_MAX_FAILS = 6

# the integrators: order, and the coarse level's steps per unit of T * (time-scale) and
# per segment at least.  The coarse level only has to be accurate enough for its
# Jacobian to drive the chord iterations (relative error ~1e-3): two order-8 steps per
# segment give that on the paper's problems, CF4 needs ~8; the fewer sensitivity steps,
# the cheaper a solve (measured in benchmarks/bench_bvp.py)
_ORDER = {"rk8": 8, "cf4": 4}
_STEPS_PER_UNIT = {"rk8": 0.25, "cf4": 8.0}
_MIN_STEPS = {"rk8": 2, "cf4": 8}
# statuses of the C level solve after which the Python path can do better: a failed
# line search (it adds Levenberg-Marquardt), a singular Jacobian (least squares), a
# step count beyond the C buffer
_PYTHON_HELPS = (2, 4, 6)

# continuation paths s in [0, 1] -> (rotation scale, velocity-data scale, inertia
# parameter): data alone; data and inertia (J(s) from isotropic tr(J)/3 I to J); the
# rotation first, then the velocities; the velocities first, then the rotation.  A
# fold of one path (the s = 1 solution on another branch of its family) is often
# absent from the others.
_PATHS = {
    "data": lambda s: (s, s, 1.0),
    "data+inertia": lambda s: (s, s, s),
    "rotation,velocity": lambda s: (min(1.0, 2.0 * s), max(0.0, 2.0 * s - 1.0), 1.0),
    "velocity,rotation": lambda s: (max(0.0, 2.0 * s - 1.0), min(1.0, 2.0 * s), 1.0),
}


def _vec3(v, name):
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real 3-vector, got {v!r}") from None
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got shape {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} has non-finite entries: {a.tolist()}")
    return a


def _scalar(v, name):
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {v!r}") from None
    if not math.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
    return x


def _inertia(J):
    if J is None:
        raise ValueError("J (the 3x3 symmetric positive-definite inertia) is required")
    try:
        A = np.array(J, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"J must be a real 3x3 matrix, got {J!r}") from None
    if A.shape != (3, 3):
        raise ValueError(f"J must have shape (3, 3), got shape {A.shape}")
    q = A.tolist()  # 3x3: float arithmetic beats a dozen numpy calls
    flat = q[0] + q[1] + q[2]
    if not math.isfinite(sum(flat)) or not all(map(math.isfinite, flat)):
        raise ValueError(f"J has non-finite entries: {q}")
    asym = max(abs(q[0][1] - q[1][0]), abs(q[0][2] - q[2][0]), abs(q[1][2] - q[2][1]))
    if asym > 1e-12 * max(1e-300, max(map(abs, flat))):
        raise ValueError(f"J is not symmetric (max |J - J^T| = {asym:.3g}): {q}")
    S = 0.5 * (A + A.T)
    # Sylvester: all leading principal minors > 0; eigenvalues only for the message
    m2 = q[0][0] * q[1][1] - q[0][1] * q[1][0]
    if not (q[0][0] > 0 and m2 > 0 and _det3(q) > 0):
        ev = np.linalg.eigvalsh(S).tolist()
        raise ValueError(f"J is not positive definite (eigenvalues {ev})")
    return S


def _det3(q):
    return (q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1])
            - q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0])
            + q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0]))


def _params(spec, J, eps, eps1, eps2):
    given = {"eps": eps, "eps1": eps1, "eps2": eps2}
    out = {"J": _inertia(J)}
    for k, v in given.items():
        if k in spec.scalars:
            out[k] = 0.0 if v is None else _scalar(v, k)
        elif v is not None:
            raise ValueError(
                f"{k} is not a parameter of problem {spec.name!r} "
                f"(its parameters: {', '.join(('J',) + spec.scalars)})"
            )
    return out


def _frequency(spec, params, jets):
    """A time-scale estimate 1/s from the guess jets and the tension parameters."""
    lam = 1e-3
    mags = [0.0] * jets.shape[1]
    for r in jets.tolist():  # (m, order + 1, 3): floats, no per-jet numpy calls
        for k, (x, y, z) in enumerate(r):
            mags[k] = max(mags[k], x * x + y * y + z * z)
    for k, m2 in enumerate(mags):
        lam = max(lam, m2 ** (0.5 / (k + 1)))
    for p in ("eps", "eps2"):
        lam = max(lam, params.get(p, 0.0))
    lam = max(lam, math.sqrt(params.get("eps1", 0.0)))
    return lam


class _Instance:
    """Boundary data, possibly scaled by a continuation parameter s in (0, 1]."""

    def __init__(self, spec, T, R0, R1, Om0, Om1, W1_0, W1_T, s=1.0, s_vel=None):
        """``s`` scales the rotation ``log(R0^T R1)``; ``s_vel`` (default ``s``) the
        velocity data (``Omega``, ``W1``)."""
        self.spec = spec
        self.T = T
        X = so3.log(R0.T @ R1)
        sv = s if s_vel is None else s_vel
        self.R0 = R0
        self.R1 = R1 if s == 1.0 else R0 @ so3.exp(s * X)
        self.X = s * X
        self.Om0, self.Om1 = sv * Om0, sv * Om1
        self.jets0, self.jetsT = {}, {}
        if spec.name == "quintic_tension":
            self.jets0["W1"], self.jetsT["W1"] = sv * W1_0, sv * W1_T
        elif spec.name == "natural_quintic_tension":
            self.jets0["W2"], self.jetsT["W2"] = np.zeros(3), np.zeros(3)

    def lifted(self, k):
        """The same data with the flat guess ending at another preimage of ``R0^T R1``:
        ``X + 2 pi k n`` about the axis ``n`` of ``X`` (of ``Omega0 + Omega1`` when ``X``
        is ~0), i.e. the flat curve turns ``k`` more times; ``(instance, sign)``, the
        sign of ``(Omega0 + Omega1) . n`` (the winding the velocities prefer)."""
        new = copy.copy(self)
        ax = self.X
        if float(np.linalg.norm(ax)) < 1e-6:
            ax = self.Om0 + self.Om1
            if float(np.linalg.norm(ax)) < 1e-12:
                ax = np.array([0.0, 0.0, 1.0])
        n = ax / np.linalg.norm(ax)
        new.X = self.X + 2.0 * math.pi * k * n
        return new, 1.0 if float((self.Om0 + self.Om1) @ n) >= 0.0 else -1.0

    def y0_known(self):
        y = np.zeros(self.spec.n)
        y[:9] = self.R0.ravel()
        y[STATE["W0"]] = self.Om0
        for f, v in self.jets0.items():
            y[STATE[f]] = v
        return y

    def targets(self):
        return {"W0": self.Om1, **self.jetsT}


def _guess(spec, params, inst, M, shooter_cols):
    times = [inst.T * i / M for i in range(M + 1)]
    x, jets = euclidean_guess(
        spec, params, inst.T, inst.X, inst.Om0, inst.Om1, inst.jets0, inst.jetsT, times
    )
    u0 = np.concatenate([jets[0, int(f[1:])] for f in spec.unknown])
    nodes = []
    for i in range(1, M):
        y = np.empty(spec.n)
        y[:9] = (inst.R0 @ so3.exp(x[i])).ravel()
        y[9:] = jets[i].ravel()
        nodes.append(y)
    return Iterate(u0, nodes), jets


def _auto_steps(spec, params, T, jets, M, steps_per_unit, min_steps):
    lam = _frequency(spec, params, jets)
    total = max(min_steps * M, int(math.ceil(T * lam * steps_per_unit)))
    return max(min_steps, int(math.ceil(total / M)))


def solve_bvp(
    problem,
    T,
    R0,
    R1,
    Omega0,
    Omega1,
    J=None,
    eps=None,
    eps1=None,
    eps2=None,
    W1_0=None,
    W1_T=None,
    *,
    segments=None,
    steps=None,
    tol=1e-10,
    step_tol=1e-12,
    max_iter=40,
    continuation=True,
    int_tol=None,
    coarse_tol=1e-3,
    steps_per_unit=None,
    method="rk8",
    system=None,
    backend="auto",
):
    """Solve a boundary-value problem on SO(3) by multiple shooting with exact sensitivities.

    Parameters
    ----------
    problem : ``"cubic"``, ``"cubic_tension"``, ``"quintic_tension"`` or
        ``"natural_quintic_tension"`` (see :mod:`sasaki.bvp.problems`).
    T : horizon ``> 0``.
    R0, R1 : rotations ``(3, 3)`` at ``t = 0`` and ``t = T``.
    Omega0, Omega1 : body angular velocities ``(3,)`` at both ends.
    J : inertia (symmetric positive definite ``(3, 3)``).
    eps : tension of ``cubic_tension`` (default 0); eps1, eps2 : tensions of
        the quintics (default 0: the plain quintic).
    W1_0, W1_T : covariant accelerations at both ends (``quintic_tension``
        only; default 0).
    segments : number of shooting segments (default ``ceil(T / 2)``).
    steps : integrator steps per segment of the final solve (default: chosen
        so that the estimated integration error of the residual,
        ``|F_{n/2} - F_n| / (2^p - 1)`` at the solution, ``p`` the method's
        order, is ``<= int_tol``).
    tol, step_tol : convergence: ``|F|_inf <= tol`` and Newton step
        ``<= step_tol * max(1, |z|_inf)``, both at the final step count.
    int_tol : integration-error target of the residual (default ``tol``),
        so the returned curve meets the boundary data of the continuous
        problem to about ``tol + int_tol``.
    coarse_tol, steps_per_unit : the coarse level: Newton with exact
        Jacobians on ``~ steps_per_unit * T * (time-scale of the guess)``
        steps in total (default 0.25 for ``rk8``, at least 2 per segment; 8
        for ``cf4``), to
        ``|F| <= coarse_tol``; its Jacobian then drives chord iterations at
        the final step count (see ``solve_at`` below).
    method : the integrator of the shooting, ``"rk8"`` (RKMK on DOP853,
        order 8; default) or ``"cf4"`` (order 4); the returned trajectory's
        partial steps use the same method.
    continuation : on failure, first the coarse level with 4x the steps; then
        the flat guess through another preimage of ``R0^T R1`` (the curve
        winds once more, either way: the solution found is then a stationary
        curve of another homotopy class, still meeting all the data); then
        Levenberg-Marquardt on twice the segments; then continue in the
        boundary data (``s * log(R0^T R1)``, ``s * Omega``, ... for ``s -> 1``, starting
        from the flat guess), then in the data and the inertia together
        (``J(s) = (1 - s) tr(J)/3 I + s J``), then in the rotation first and
        the velocities after, then the reverse; then all of it with 4x and 8x
        the segments.  Continuation steps are adaptive (halved on failure;
        a path is abandoned below 1/1024 or after 6 failed steps).
    system : a loaded ``System`` (default ``load_system(spec.system, backend)``).

    Returns
    -------
    BVPSolution
        Raises :class:`sasaki.errors.BVPConvergenceError` on failure (its
        ``best_iterate`` is the initial state of the best iterate).
    """
    spec = get_problem(problem)
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ValueError(f"T must be a real number > 0, got {T!r}") from None
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"T must be finite and > 0, got {T!r}")
    R0 = so3.validate_rotation(R0, name="R0").copy()
    R1 = so3.validate_rotation(R1, name="R1").copy()
    if R0.shape != (3, 3) or R1.shape != (3, 3):
        raise ValueError(f"R0 and R1 must be single (3, 3) rotations, got {R0.shape}, {R1.shape}")
    Om0, Om1 = _vec3(Omega0, "Omega0"), _vec3(Omega1, "Omega1")
    if spec.name == "quintic_tension":
        W1_0 = np.zeros(3) if W1_0 is None else _vec3(W1_0, "W1_0")
        W1_T = np.zeros(3) if W1_T is None else _vec3(W1_T, "W1_T")
    elif W1_0 is not None or W1_T is not None:
        raise ValueError(
            f"W1_0 / W1_T are boundary data of 'quintic_tension' only, not of {spec.name!r}"
        )
    params = _params(spec, J, eps, eps1, eps2)
    if system is None:
        from sasaki.dynamics import load_system

        system = load_system(spec.system, backend=backend)
    elif system.name != spec.system:
        raise ValueError(f"problem {spec.name!r} needs system {spec.system!r}, got {system.name!r}")
    bound = system.bind(**params)
    M0 = int(segments) if segments is not None else max(1, int(math.ceil(T / 2.0)))
    if M0 < 1:
        raise ValueError(f"segments must be >= 1, got {segments!r}")

    if method not in _ORDER:
        raise ValueError(f"method must be one of {sorted(_ORDER)}, got {method!r}")
    p_ord = _ORDER[method]
    rich = 2.0**p_ord - 1.0  # Richardson: e(n) ~ (F_{n/2} - F_n) / (2^p - 1)
    if steps_per_unit is None:
        steps_per_unit = _STEPS_PER_UNIT[method]
    int_tol = tol if int_tol is None else float(int_tol)
    coarse_tol = max(float(coarse_tol), tol)
    history: list[float] = []
    best = Best()
    stages: list[str] = []
    total_iter = 0
    full = _Instance(spec, T, R0, R1, Om0, Om1, W1_0, W1_T)

    def bound_at(sigma):
        """The system with inertia ``(1 - sigma) tr(J)/3 I + sigma J`` (``sigma = 1``: J)."""
        if sigma == 1.0:
            return bound
        Jbar = (np.trace(params["J"]) / 3.0) * np.eye(3)
        Js = (1.0 - sigma) * Jbar + sigma * params["J"]
        return system.bind(**{**params, "J": Js})

    shooters: dict = {}  # (id(inst), M) -> (inst, Shooter): packed once per instance

    def shooter(inst, M, n):
        key = (id(inst), M)
        if key not in shooters:
            b = inst.bound
            sh = Shooter(
                spec, b, T, inst.R0, inst.R1, inst.y0_known(), inst.targets(), M, n,
                SensKernel.of(b), method,
            )
            shooters[key] = (inst, sh)
            return sh
        return shooters[key][1].with_steps(n)

    def solve_at(inst, it, M, n_c, final, iters=max_iter):
        """Solve one instance; returns ``(ok, iterate, shooter, outs, n, err)``.

        1. Damped Newton with exact Jacobians on ``n_c`` steps per segment
           (cheap: the sensitivities are the expensive part) to
           ``|F| <= coarse_tol``.  Not final (a continuation stage): done.
        2. The step count ``n`` for the integration-error target ``int_tol``
           from the order-p law, ``e(n) = e(n_c) (n_c / n)^p`` (p = 8 for
           ``rk8``, 4 for ``cf4``), with ``e(n_c)`` from the coarse residual
           at ``n_c`` and ``2 n_c`` steps.
        3. Chord iterations at ``n`` with the Jacobian at ``2 n_c`` (plain
           integrations only); if they stop contracting, Newton with exact
           Jacobians at ``n``.  Convergence: ``|F| <= tol``, step ``<= step_tol``.
        4. Verification: ``e(n) ~ |F_{n/2} - F_n| / (2^p - 1) <= int_tol`` at
           the converged iterate, else ``n`` grows by the order-p law and 3
           repeats.
        """
        nonlocal total_iter
        sh_c = shooter(inst, M, n_c)
        if final and sh_c._c is not None:
            # the same steps in one call of the generated C kernel; a failure the Python
            # path can do better on (_PYTHON_HELPS) takes the path below from the same
            # start (it adds Levenberg-Marquardt steps and least squares)
            rc, it_c, k, n, err, exact, outs, F = sh_c._c.solve_level(
                it, n_c, 0 if steps is None else int(steps), p_ord, coarse_tol, tol, step_tol,
                int_tol, iters, history, best,
            )
            total_iter += k
            stages.extend(f"newton(M={M}, n={n})" for _ in range(exact))
            if rc == 0:
                return True, it_c, sh_c.with_steps(n), outs, n, err
            if rc not in _PYTHON_HELPS:
                # not converged, non-finite or unverified: the Python path would
                # repeat the same iterations
                stages.append(f"C solve(M={M}): status {rc}")
                return False, it_c, sh_c, None, n_c, None
            stages.append(f"C solve(M={M}): status {rc}, Python path")
        ok, it, k, outs, F = sh_c.newton(
            it, tol=coarse_tol, step_tol=math.inf, max_iter=iters, history=history, best=best,
            final_step=False,
        )
        total_iter += k
        if not ok or not final:
            return ok, it, sh_c, outs, n_c, None
        # the residual at 2 n_c steps, with its Jacobian: that Jacobian's integration
        # error is 2^p times smaller than the coarse one's, so the chord iterations below
        # contract 2^p times faster (two fewer fine integrations for one Jacobian)
        sh2 = shooter(inst, M, 2 * n_c)
        F2, Jc, _ = sh2.residual(it, jac=True)
        if steps is not None:
            n = int(steps)
        else:
            e_c = float(np.abs(F2 - F).max()) * (rich + 1.0) / rich
            n = max(n_c, int(math.ceil(n_c * (e_c / (0.5 * int_tol)) ** (1.0 / p_ord))))
        # Newton step plus Richardson extrapolation: F_inf ~ F + (2^p/(2^p-1))(F_{2n_c} - F) is
        # the residual of the undiscretised problem up to o(h^p), so the chord iterations
        # at n steps start about an order closer than from the coarse solution.
        try:
            dz = -np.linalg.solve(Jc, F + ((rich + 1.0) / rich) * (F2 - F))
            if np.isfinite(dz).all():
                it = sh2.apply(it, dz)
        except np.linalg.LinAlgError:
            pass
        for _ in range(6):
            n += n % 2
            sh = shooter(inst, M, n)
            ok, it_n, k, outs, F = sh.chord(
                it, Jc, tol=tol, step_tol=step_tol, history=history, best=best
            )
            total_iter += k
            if not ok and n > 4 * n_c:
                # the coarse Jacobian is too far off: a fresh exact one at an intermediate
                # step count (a quarter of the cost of one at n) usually restores contraction
                sh_m = shooter(inst, M, 4 * n_c)
                _, Jc, _ = sh_m.residual(it_n, jac=True)
                ok, it_n, k, outs, F = sh.chord(
                    it_n, Jc, tol=tol, step_tol=step_tol, history=history, best=best
                )
                total_iter += k
            if not ok:  # exact Newton at this step count
                stages.append(f"newton(M={M}, n={n})")
                ok, it_n, k, outs, F = sh.newton(
                    it_n, tol=tol, step_tol=step_tol, max_iter=max_iter, history=history,
                    best=best,
                )
                total_iter += k
                if not ok:
                    return False, it_n, sh, outs, n, None
                Jc = sh.last_jac
            it = it_n
            if steps is not None:
                return True, it, sh, outs, n, None
            Fh, _, _ = shooter(inst, M, n // 2).residual(it, jac=False)
            err = float(np.abs(Fh - F).max()) / rich
            if err <= int_tol:
                return True, it, sh, outs, n, err
            n = int(math.ceil(n * max(1.25, (err / (0.5 * int_tol)) ** (1.0 / p_ord))))
        return False, it, sh, outs, n, None

    def _continue(path, M, n):
        """Natural-parameter continuation along ``path``: ``s -> (s_rot, s_vel, s_J)``."""
        s, ds = 0.0, 0.25
        it_s = None
        fails = 0
        while s < 1.0 and ds >= _DS_MIN and fails < _MAX_FAILS:
            s_try = min(1.0, s + ds)
            s_rot, s_vel, s_J = _PATHS[path](s_try)
            inst = _Instance(spec, T, R0, R1, Om0, Om1, W1_0, W1_T, s_rot, s_vel)
            inst.bound = bound_at(s_J)
            start = it_s if it_s is not None else _guess(spec, params, inst, M, None)[0]
            final = s_try == 1.0
            # a continuation step that needs more than 12 Newton iterations is too long
            ok, it_try, sh, outs, n_try, err = solve_at(
                inst, start, M, n, final, iters=min(max_iter, 12)
            )
            stages.append(f"continuation {path}(s={s_try:.4g}, M={M}): {'ok' if ok else 'fail'}")
            if ok:
                s, it_s = s_try, it_try
                ds = min(2 * ds, 0.5)
                if final:
                    return (it_try, sh, outs, n_try, err)
            else:
                fails += 1
                # a failed step to s = 1 was clipped: halve the step actually tried
                ds = 0.5 * min(ds, 1.0 - s)
        return None

    full.bound = bound
    M = M0
    result = None
    for _round in range(3 if continuation else 1):
        it, jets = _guess(spec, params, full, M, None)
        n = _auto_steps(spec, params, T, jets, M, steps_per_unit, _MIN_STEPS[method])  # coarse
        if steps is not None:
            n = min(n, int(steps))
        # the guess's time scale ignores the inertia: with a strongly anisotropic J the
        # coarse level can be too coarse for the dynamics (the coarse Newton diverges or
        # stalls); once more with 4x the steps before any continuation
        for n_try in (n, 4 * n) if continuation else (n,):
            stages.append(f"newton(M={M}, n_coarse={n_try})")
            ok, it_f, sh, outs, n_f, err = solve_at(full, it, M, n_try, True)
            if ok:
                break
        if ok:
            result = (it_f, sh, outs, n_f, err)
            break
        n = n_try
        if not continuation:
            break
        # another homotopy class: long horizons with fast data wind the curve around, and
        # the flat guess through log(R0^T R1) is then far from every solution; first the
        # winding the velocities point to, then the other (any solution of the boundary-value
        # problem is one: it is stationary and meets the data)
        _, sign = full.lifted(1)
        for k in (int(sign), -int(sign)):
            inst_k, _ = full.lifted(k)
            it_k, jets_k = _guess(spec, params, inst_k, M, None)
            n_k = max(n, _auto_steps(spec, params, T, jets_k, M, steps_per_unit,
                                     _MIN_STEPS[method]))
            stages.append(f"lift k={k}: newton(M={M}, n_coarse={n_k})")
            ok, it_f, sh, outs, n_f, err = solve_at(full, it_k, M, n_k, True)
            if ok:
                break
        if ok:
            result = (it_f, sh, outs, n_f, err)
            break
        # Levenberg-Marquardt on the coarse level with twice the segments: monotone in
        # |F|_2 where damped Newton wanders from the flat guess
        M2 = 2 * M
        it2, _ = _guess(spec, params, full, M2, None)
        sh_lm = shooter(full, M2, 2 * n)
        ok_lm, it2, k = sh_lm.levenberg_marquardt(it2, coarse_tol, history=history, best=best)
        total_iter += k
        stages.append(f"levenberg-marquardt(M={M2}, n_coarse={2 * n}): {'ok' if ok_lm else 'fail'}")
        if ok_lm:
            ok, it_f, sh, outs, n_f, err = solve_at(full, it2, M2, 2 * n, True)
            if ok:
                result = (it_f, sh, outs, n_f, err)
                break
        # continuation along the paths of _PATHS: the boundary data (s scales
        # log(R0^T R1), Omega, W1), the data and the inertia together (the anisotropy
        # of J is the other source of nonlinearity), the rotation and the velocities
        # one after the other; a fold of one path is often absent from another
        for path in _PATHS:
            result = _continue(path, M, n)
            if result is not None:
                break
        if result is not None:
            break
        # more segments: the guess's nodes then hold the iterates near the flat curve
        # (hard cubics with anisotropic J needed 4x); then 2x per further round
        M *= 4 if _round == 0 else 2
    if result is None:
        y0_best = None
        if best.it is not None:
            y0_best = full.y0_known()
            cols = np.concatenate([np.arange(spec.n)[STATE[f]] for f in spec.unknown])
            y0_best[cols] = best.it.u0
        raise BVPConvergenceError(
            f"{spec.name}: no convergence to |F| <= {tol:g} (best {best.fn:.3e}; "
            f"stages: {'; '.join(stages)})",
            residual_history=history,
            best_iterate=y0_best,
            hint=(
                "the boundary data may be too aggressive for the horizon: try more "
                "segments=..., a longer T, or a smaller rotation/velocity; tension "
                "parameters much larger than 1/T make the problem stiff"
            ),
        )
    it, sh, outs, n, err = result
    ts, states = [], []
    for i in range(sh.M):
        h = sh._h(i)
        t = sh.t_nodes[i] + h * np.arange(n + 1)
        t[-1] = sh.t_nodes[i + 1]
        ts.append(t)
        states.append(outs[i][0])
    traj = Trajectory(bound, np.concatenate(ts), np.concatenate(states), method)
    data = {"T": T, "R0": R0, "R1": R1, "Omega0": Om0, "Omega1": Om1, "W1_0": W1_0, "W1_T": W1_T}
    info = {
        "segments": sh.M,
        "steps_per_segment": n,
        "method": method,
        "integration_error_estimate": err,
        "stages": stages,
        "backend": system.backend,
    }
    return BVPSolution(spec.name, params, data, traj, total_iter, history, info)
