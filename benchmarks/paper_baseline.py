"""Baseline of the paper's experiment in the style of its published scripts.

This is an independent (numpy + scipy only; of ``sasaki`` it reads just the
scenario's numbers, :data:`PAPER`) re-implementation of the numerical section
of Camarinha & Goodman, *A Generalized Sasaki Metric on the Second-Order
Tangent Bundle* (sections "Rigid Body Actuation" and "Numerical
Simulations"), written the way the authors' scripts
(JacobRGoodman/Optimal-Control-of-Rigid-Body-with-Actuator-Dynamics) compute
it:

* the nominal trajectories (natural quintic in tension, Riemannian cubic, both
  for the left-invariant metric of J) by ``scipy.integrate.solve_bvp`` at
  ``tol=1e-3`` in the logarithmic chart R = R0 exp(hat(xi)), with a hand-written
  numpy right-hand side and a finite-difference Jacobian (solve_bvp's default);
* the desired trajectory R_d, Omega_d, dOmega_d, ddOmega_d by cubic-spline
  interpolation of samples of that solution;
* the closed loop (plant, Lee-Leok-McClamroch torque, actuator feedback
  eq. (control_design_M)) by a fixed-step Crouch-Grossman method of order 4 in
  a plain Python loop at dt = 0.002.

It serves two purposes: the speed baseline that ``sasaki paper`` is measured
against (the experiment's performance target and the paper-nominal benchmark), and a
second, independent route to the summary numbers.  It is deliberately neither
optimised (no compiled kernels, no analytic BVP Jacobian) nor pessimised.

Equations
---------
Connection and curvature on so(3) ~ R^3 for the metric <x, y>_J = x^T J y,
as printed in the section "Rigid Body Actuation"::

    nabla_xi eta   = 1/2 (xi x eta - J^{-1}(J xi x eta + J eta x xi))
    R(xi, eta) s   = nabla_xi nabla_eta s - nabla_eta nabla_xi s - nabla_{xi x eta} s

Jets Omega^(a) = (R^T nabla^a_{dR} dR)^vee with the recursion
dOmega^(a)/dt = Omega^(a+1) - nabla_{Omega^(0)} Omega^(a), and the top
equations (D_t W := dW/dt + nabla_{Omega^(0)} W)::

    cubic:               D_t Omega^(2) = R(O0, O1) O0
    quintic in tension:  D_t Omega^(4) = R(O0, O3) O0 - R(O1, O2) O0
                                         + eps2^2 O3 - eps2^2 R(O0, O1) O0 - eps1^2 O1

Agreement with the paper.  The quintic line is the paper's printed
eq. (quintics_in_tension_left-invariant),
``dO4 + nabla_{O0} O4 + R(O1,O2)O0 + R(O3,O0)O0 = eps2^2 O3 + eps2^2 R(O1,O0)O0
- eps1^2 O1``, solved for D_t O4 and rewritten with the antisymmetry
R(a, b) = -R(b, a) (R(O3,O0) -> -R(O0,O3), R(O1,O0) -> -R(O0,O1)): the two agree
term by term.  The cubic line is the left trivialisation of the paper's
eq. (cubic_tension) at eps = 0, nabla^3 dq + R(nabla dq, dq) dq = 0, with the
same antisymmetry.  (The paper's printed *bi-invariant* cubic-in-tension
display below eq. (cubic_tension) contains an ``Omega x Omega`` term and
``eps`` where ``eps^2`` is meant; it is not used here.)

Conventions: vectors are numpy arrays of shape (3,) or (3, m) with the
vector index first (solve_bvp's layout); rotation matrices are (3, 3).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import cumulative_trapezoid, solve_bvp
from scipy.interpolate import CubicSpline


# --------------------------------------------------------------------------
# The paper's scenario: the numbers of sasaki.scenario.PAPER, read as plain
# lists from its TOML tables (rotations as the rotation vectors given there).
# Independence of code is the point of this baseline, not of data: its
# numbers are the same by design, checked once against the paper in
# tests/test_scenario.py, and a second copy here could only drift.  Nothing of
# sasaki's computation is used (its rotation matrices neither: R_T is made
# here, by exp_so3 of the rotation vector).
# --------------------------------------------------------------------------
def _paper_data() -> dict:
    from sasaki.scenario import PAPER as SCENARIO

    d = SCENARIO.to_dict()
    man, off = d["maneuver"], d["initial_offset"]
    # the log chart below is based at R0 = I and the initial torque is zero
    assert man["R0"] == [0.0, 0.0, 0.0] and off["tau"] == [0.0, 0.0, 0.0], (man, off)
    return {
        "J": np.array(d["vehicle"]["J"]),
        "T": man["T"],
        "r_T": np.array(man["RT"]),
        "Omega_0": np.array(man["Omega0"]),
        "Omega_T": np.array(man["OmegaT"]),
        "eps1": d["nominal"]["eps1"],
        "eps2": d["nominal"]["eps2"],
        **{k: d["actuator"][k] for k in ("C", "K", "M_max")},
        **{k: d["controller"][k] for k in ("k_R", "k_Omega", "k_tau")},
        "offset_deg": off["angle_deg"],
        "offset_axis": np.array(off["axis"]),
        "dOmega_0": np.array(off["Omega"]),
    }


PAPER = _paper_data()

# Five-stage, order-4 Crouch-Grossman coefficients (Jackiewicz, Marthinsen &
# Owren 2000; Owren & Marthinsen 1999).  Classical RK4 coefficients used in
# Crouch-Grossman form are only order 3 on a non-abelian group, hence these.
# a54 is the value for which sum_j a5j = c5 to the last digit.
CG4_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [0.8177227988124852, 0.0, 0.0, 0.0, 0.0],
    [0.3199876375476427, 0.0659864263556022, 0.0, 0.0, 0.0],
    [0.9214417194464946, 0.4997857776773573, -1.0969984448371582, 0.0, 0.0],
    [0.3552358559023322, 0.2390958372307326, 1.3918565724203246, -1.1092979392113465, 0.0],
])
CG4_B = np.array([0.1370831520630755, -0.0183698531564020, 0.7397813985370780,
                  -0.1907142565505889, 0.3322195591068374])
CG4_C = CG4_A.sum(axis=1)

KINDS = ("natural_quintic_tension", "cubic")


# --------------------------------------------------------------------------
# SO(3) helpers
# --------------------------------------------------------------------------
def hat(v):
    """Skew matrix of a vector.

    Parameters
    ----------
    v : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (3, 3)
        ``hat(v) @ w == np.cross(v, w)``.
    """
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(A):
    """Inverse of :func:`hat` applied to the skew part's entries.

    Parameters
    ----------
    A : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape (3,)
    """
    return np.array([A[2, 1], A[0, 2], A[1, 0]])


def exp_so3(v):
    """Rodrigues' formula, exp(hat(v)).

    Parameters
    ----------
    v : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (3, 3)
    """
    th2 = float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    K = hat(v)
    if th2 < 1e-12:
        # Taylor series: a = sin(th)/th, b = (1 - cos th)/th^2 to O(th^4).
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    return np.eye(3) + a * K + b * (K @ K)


def log_so3(R):
    """Principal logarithm, vee(log R), for rotation angles below pi.

    Parameters
    ----------
    R : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape (3,)
        Used only for diagnostics and tests (angles well below pi there).
    """
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    th = math.acos(c)
    w = 0.5 * vee(R - R.T)
    if th < 1e-8:
        return w
    return w * (th / math.sin(th))


def right_jac_inv_apply(xi, w):
    """Apply the inverse right Jacobian of exp: ``Jr(xi)^{-1} w``.

    With R = R0 exp(hat(xi)) the body velocity is Omega = Jr(xi) dxi/dt, so
    the chart kinematics are dxi/dt = Jr(xi)^{-1} Omega, with
    Jr^{-1}(xi) = I + hat(xi)/2 + (1/th^2 - (1 + cos th)/(2 th sin th)) hat(xi)^2.

    Parameters
    ----------
    xi, w : ndarray, shape (3, m) or (3,)

    Returns
    -------
    ndarray, same shape as ``w``
    """
    th2 = np.sum(xi * xi, axis=0)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    c = np.where(small, 1.0 / 12.0 + th2 / 720.0,
                 1.0 / ths**2 - (1.0 + np.cos(ths)) / (2.0 * ths * np.sin(ths)))
    xw = np.cross(xi, w, axis=0)
    return w + 0.5 * xw + c * np.cross(xi, xw, axis=0)


# --------------------------------------------------------------------------
# Connection and curvature of the left-invariant metric (section
# "Rigid Body Actuation")
# --------------------------------------------------------------------------
def nabla(xi, eta, J, Jinv):
    """Levi-Civita connection on so(3) of <x, y>_J = x^T J y.

    nabla_xi eta = 1/2 (xi x eta - J^{-1}(J xi x eta + J eta x xi)).

    Parameters
    ----------
    xi, eta : ndarray, shape (3,) or (3, m)
    J, Jinv : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape of ``xi``
    """
    return 0.5 * (np.cross(xi, eta, axis=0)
                  - Jinv @ (np.cross(J @ xi, eta, axis=0) + np.cross(J @ eta, xi, axis=0)))


def curvature(xi, eta, sigma, J, Jinv):
    """Curvature restricted to so(3): R(xi, eta) sigma.

    R(xi, eta) sigma = nabla_xi nabla_eta sigma - nabla_eta nabla_xi sigma
    - nabla_{xi x eta} sigma.

    Parameters
    ----------
    xi, eta, sigma : ndarray, shape (3,) or (3, m)
    J, Jinv : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape of ``xi``
    """
    return (nabla(xi, nabla(eta, sigma, J, Jinv), J, Jinv)
            - nabla(eta, nabla(xi, sigma, J, Jinv), J, Jinv)
            - nabla(np.cross(xi, eta, axis=0), sigma, J, Jinv))


# --------------------------------------------------------------------------
# Nominal trajectories by solve_bvp in the logarithmic chart
# --------------------------------------------------------------------------
def rhs_quintic_tension(y, J, Jinv, eps1, eps2):
    """Chart form of eq. (quintics_in_tension_left-invariant).

    Parameters
    ----------
    y : ndarray, shape (18, m)
        ``[xi, O0, O1, O2, O3, O4]`` stacked, each block of 3 rows.
    J, Jinv : ndarray, shape (3, 3)
    eps1, eps2 : float

    Returns
    -------
    ndarray, shape (18, m)
    """
    xi, O0, O1, O2, O3, O4 = (y[3 * k:3 * k + 3] for k in range(6))
    e2 = eps2 * eps2

    def R(a, b):
        return curvature(a, b, O0, J, Jinv)

    top = (R(O0, O3) - R(O1, O2) + e2 * O3 - e2 * R(O0, O1) - eps1 * eps1 * O1
           - nabla(O0, O4, J, Jinv))
    return np.vstack([
        right_jac_inv_apply(xi, O0),
        O1 - nabla(O0, O0, J, Jinv),
        O2 - nabla(O0, O1, J, Jinv),
        O3 - nabla(O0, O2, J, Jinv),
        O4 - nabla(O0, O3, J, Jinv),
        top,
    ])


def rhs_cubic(y, J, Jinv):
    """Chart form of the left-invariant Riemannian cubic, D_t O2 = R(O0, O1) O0.

    Parameters
    ----------
    y : ndarray, shape (12, m)
        ``[xi, O0, O1, O2]`` stacked.
    J, Jinv : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape (12, m)
    """
    xi, O0, O1, O2 = (y[3 * k:3 * k + 3] for k in range(4))
    return np.vstack([
        right_jac_inv_apply(xi, O0),
        O1 - nabla(O0, O0, J, Jinv),
        O2 - nabla(O0, O1, J, Jinv),
        curvature(O0, O1, O0, J, Jinv) - nabla(O0, O2, J, Jinv),
    ])


@dataclass
class Nominal:
    """A nominal trajectory from :func:`solve_nominal`.

    Attributes
    ----------
    kind : str
        ``"natural_quintic_tension"`` or ``"cubic"``.
    sol : scipy.integrate._bvp.BVPResult
        The raw solve_bvp result; ``sol.sol(t)`` has shape (n, len(t)) with
        n = 18 (quintic) or 12 (cubic), rows ``[xi, O0, O1, ...]``.
    T : float
    J : ndarray, shape (3, 3)
    R0 : ndarray, shape (3, 3)
        Chart base point, R(t) = R0 exp(hat(xi(t))).
    params : dict
        The scenario values used.
    wall_time : float
        Seconds spent in solve_bvp.
    """

    kind: str
    sol: object
    T: float
    J: np.ndarray
    R0: np.ndarray
    params: dict = field(repr=False)
    wall_time: float = 0.0

    def jets(self, t):
        """xi, O0, O1, O2 at times ``t`` from solve_bvp's interpolant.

        Parameters
        ----------
        t : float or array_like, shape (m,)

        Returns
        -------
        tuple of 4 ndarray, each of shape (3, m)
        """
        Y = self.sol.sol(np.atleast_1d(t))
        return Y[0:3], Y[3:6], Y[6:9], Y[9:12]


def solve_nominal(kind, *, tol=1e-3, n_nodes=151, params=None, max_nodes=5000):
    """Solve one of the paper's two nominal boundary-value problems.

    Natural quintic in tension: xi(0) = 0, O0(0) = Omega_0, O2(0) = 0,
    xi(T) = r_T, O0(T) = Omega_T, O2(T) = 0 (18 conditions, 18 unknowns).
    Riemannian cubic: xi and O0 at both ends (12 conditions).  R(0) = I so
    R(T) = exp(hat(r_T)) becomes xi(T) = r_T in the chart (|r_T| < pi).

    Parameters
    ----------
    kind : {"natural_quintic_tension", "cubic"}
    tol : float
        solve_bvp's relative residual tolerance (the scripts use 1e-3).
    n_nodes : int
        Initial uniform mesh size.
    params : dict, optional
        Overrides of :data:`PAPER` (J, T, r_T, Omega_0, Omega_T, eps1, eps2).
    max_nodes : int

    Returns
    -------
    Nominal

    Raises
    ------
    RuntimeError
        If solve_bvp does not converge (status != 0).
    """
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    p = {**PAPER, **(params or {})}
    J = np.asarray(p["J"], dtype=float)
    Jinv = np.linalg.inv(J)
    T = float(p["T"])
    rT, Oa, Ob = (np.asarray(p[k], dtype=float) for k in ("r_T", "Omega_0", "Omega_T"))
    nj = 5 if kind == "natural_quintic_tension" else 3  # number of jets O0..O_{nj-1}

    if kind == "natural_quintic_tension":
        def fun(x, y):
            return rhs_quintic_tension(y, J, Jinv, p["eps1"], p["eps2"])

        def bc(ya, yb):
            return np.concatenate([ya[0:3], ya[3:6] - Oa, ya[9:12],
                                   yb[0:3] - rT, yb[3:6] - Ob, yb[9:12]])
    else:
        def fun(x, y):
            return rhs_cubic(y, J, Jinv)

        def bc(ya, yb):
            return np.concatenate([ya[0:3], ya[3:6] - Oa, yb[0:3] - rT, yb[3:6] - Ob])

    # Simple initial guess, as such scripts use: straight line in the chart,
    # body velocity interpolated linearly between the end values, higher jets 0.
    x = np.linspace(0.0, T, n_nodes)
    s = x / T
    y = np.zeros((3 * (nj + 1), n_nodes))
    y[0:3] = np.outer(rT, s)
    y[3:6] = np.outer(Oa, 1.0 - s) + np.outer(Ob, s)

    t0 = time.perf_counter()
    sol = solve_bvp(fun, bc, x, y, tol=tol, max_nodes=max_nodes)
    wall = time.perf_counter() - t0
    if sol.status != 0:
        raise RuntimeError(f"solve_bvp failed for {kind}: {sol.message}")
    return Nominal(kind=kind, sol=sol, T=T, J=J, R0=np.eye(3), params=p, wall_time=wall)


# --------------------------------------------------------------------------
# Spline-interpolated desired trajectory
# --------------------------------------------------------------------------
class SplineDesired:
    """R_d, Omega_d, dOmega_d, ddOmega_d from cubic splines of the BVP solution.

    Samples xi, O0, O1, O2 of the solve_bvp solution on a uniform grid and
    fits ``scipy.interpolate.CubicSpline`` through them, as the scripts do.
    Then R_d = R0 exp(hat(xi)), Omega_d = O0, dOmega_d = O1 - nabla_{O0} O0
    and, differentiating that with the recursion dO1/dt = O2 - nabla_{O0} O1,
    ddOmega_d = O2 - nabla_{O0} O1 - nabla_{dO0} O0 - nabla_{O0} dO0 with
    dO0 = dOmega_d (nabla is bilinear with constant coefficients in the body
    frame).

    Parameters
    ----------
    nominal : Nominal
    n_knots : int
        Uniform knots on [0, T] (default 1001, one per step at dt = 0.002).

    Call
    ----
    ``desired(t) -> (R_d (3, 3), Omega_d (3,), dOmega_d (3,), ddOmega_d (3,))``
    """

    def __init__(self, nominal, n_knots=1001):
        self.J, self.R0 = nominal.J, nominal.R0
        self.Jinv = np.linalg.inv(self.J)
        tk = np.linspace(0.0, nominal.T, n_knots)
        xi, O0, O1, O2 = nominal.jets(tk)
        self.spline = CubicSpline(tk, np.vstack([xi, O0, O1, O2]), axis=1)

    def __call__(self, t):
        y = self.spline(t)
        xi, O0, O1, O2 = y[0:3], y[3:6], y[6:9], y[9:12]
        J, Jinv = self.J, self.Jinv
        dO0 = O1 - nabla(O0, O0, J, Jinv)
        ddO0 = (O2 - nabla(O0, O1, J, Jinv) - nabla(dO0, O0, J, Jinv)
                - nabla(O0, dO0, J, Jinv))
        return self.R0 @ exp_so3(xi), O0, dO0, ddO0


# --------------------------------------------------------------------------
# Closed loop (the model and controller of the experiment)
# --------------------------------------------------------------------------
def closed_loop(t, R, Om, tau, desired, p, J, Jinv):
    """Closed-loop vector field and controller signals at one time.

    Plant eq. (effective_control_dynamics): dR/dt = R hat(Om),
    J dOm/dt = J Om x Om + tau, C dtau/dt + tau = K M.  Desired torque of
    Lee, Leok & McClamroch (2010); actuator feedback eq. (control_design_M),
    M = (tau + C dtau_d - C k_tau e_tau)/K, radially saturated to
    ||M||_2 <= M_max.  dtau_d is the exact time derivative of tau_d along the
    closed-loop flow (derived by hand, below); it uses the actual tau through
    dOm/dt.

    Parameters
    ----------
    t : float
    R : ndarray, shape (3, 3)
    Om, tau : ndarray, shape (3,)
    desired : callable
        ``desired(t) -> (R_d, Omega_d, dOmega_d, ddOmega_d)``.
    p : dict
        Scenario (C, K, k_R, k_Omega, k_tau, M_max; M_max None = no saturation).
    J, Jinv : ndarray, shape (3, 3)

    Returns
    -------
    dOm, dtau : ndarray, shape (3,)
        Time derivatives (dR/dt = R hat(Om) is implied).
    sig : dict
        ``eR, eOmega, etau, tau_d, dtau_d, M, u`` (each shape (3,)).
    """
    C, K = p["C"], p["K"]
    kR, kO, kt = p["k_R"], p["k_Omega"], p["k_tau"]
    Rd, Od, dOd, ddOd = desired(t)

    Q = R.T @ Rd                     # so that e_R = 1/2 (Q^T - Q)^vee
    QOd = Q @ Od
    JOm = J @ Om
    eR = 0.5 * vee(Q.T - Q)
    eOm = Om - QOd
    tau_d = -kR * eR - kO * eOm + np.cross(Om, JOm) - J @ (np.cross(Om, QOd) - Q @ dOd)

    # d/dt along the flow: dQ = -hat(Om) Q + Q hat(Od), from dR = R hat(Om),
    # dR_d = R_d hat(Od); dOm from the plant with the *actual* tau.
    dOm = Jinv @ (np.cross(JOm, Om) + tau)
    dQ = Q @ hat(Od) - hat(Om) @ Q
    deR = 0.5 * vee(dQ.T - dQ)
    dQOd = dQ @ Od + Q @ dOd
    deOm = dOm - dQOd
    dtau_d = (-kR * deR - kO * deOm + np.cross(dOm, JOm) + np.cross(Om, J @ dOm)
              - J @ (np.cross(dOm, QOd) + np.cross(Om, dQOd) - dQ @ dOd - Q @ ddOd))

    etau = tau - tau_d
    M = (tau + C * dtau_d - C * kt * etau) / K
    M_max = p.get("M_max")
    if M_max is not None:
        nM = math.sqrt(float(M @ M))
        if nM > M_max:
            M = M * (M_max / nM)     # radial scaling keeps the direction of M
    dtau = (K * M - tau) / C
    # Proxy (triple-integrator) input u = J^{-1} dtau + nabla_Om (J^{-1} tau).
    u = Jinv @ dtau + nabla(Om, Jinv @ tau, J, Jinv)
    sig = {"eR": eR, "eOmega": eOm, "etau": etau, "tau_d": tau_d, "dtau_d": dtau_d,
           "M": M, "u": u}
    return dOm, dtau, sig


SIGNALS = ("eR", "eOmega", "etau", "tau_d", "dtau_d", "M", "u")


def simulate_tracking(nominal, *, dt=0.002, params=None, desired=None, x0=None):
    """Closed-loop tracking of a nominal trajectory, Crouch-Grossman order 4.

    Parameters
    ----------
    nominal : Nominal
        Supplies T and J and (unless ``desired`` is given) the desired
        trajectory through :class:`SplineDesired`.
    dt : float
        Fixed step; T/dt must be an integer.
    params : dict, optional
        Overrides of :data:`PAPER` (gains, C, K, M_max (None: no saturation),
        offset_deg, offset_axis, dOmega_0).
    desired : callable, optional
        ``desired(t) -> (R_d, Omega_d, dOmega_d, ddOmega_d)``, replacing the
        spline of the nominal (used by the tests with analytic trajectories).
    x0 : tuple (R, Omega, tau), optional
        Initial state; default is the paper's offset: R(0) = R_d(0)
        exp(hat(25 deg about body y)), Omega(0) = R(0)^T R_d(0) Omega_d(0)
        + [0.3, -0.2, 0.1], tau(0) = 0.

    Returns
    -------
    dict
        ``t`` (N,), ``R`` (N, 3, 3), ``Omega`` (N, 3), ``tau`` (N, 3) and the
        signals ``eR, eOmega, etau, tau_d, dtau_d, M, u`` (each (N, 3)) on the
        grid t_k = k dt, N = T/dt + 1; ``J`` (3, 3), ``kind``, ``wall_time``.
    """
    t_start = time.perf_counter()
    p = {**nominal.params, **(params or {})}
    J = nominal.J
    Jinv = np.linalg.inv(J)
    T = nominal.T
    n = int(round(T / dt))
    if abs(n * dt - T) > 1e-9 * T:
        raise ValueError(f"T/dt must be an integer, got T={T}, dt={dt}")
    if desired is None:
        desired = SplineDesired(nominal, n_knots=n + 1)

    if x0 is None:
        Rd0, Od0, _, _ = desired(0.0)
        ax = np.asarray(p["offset_axis"], float)
        R = Rd0 @ exp_so3(np.deg2rad(p["offset_deg"]) * ax / np.linalg.norm(ax))
        Om = R.T @ Rd0 @ Od0 + np.asarray(p["dOmega_0"], float)
        tau = np.zeros(3)
    else:
        R, Om, tau = (np.array(v, dtype=float) for v in x0)

    t_grid = np.linspace(0.0, T, n + 1)
    Rs = np.empty((n + 1, 3, 3))
    X = np.empty((n + 1, 6))
    sigs = {k: np.empty((n + 1, 3)) for k in SIGNALS}

    A, B, Cc = CG4_A, CG4_B, CG4_C
    s = len(B)
    KR = [None] * s                  # frozen body velocities (algebra part)
    KX = np.empty((s, 6))            # vector-part slopes [dOm, dtau]
    x = np.concatenate([Om, tau])
    for k in range(n + 1):
        t = t_grid[k]
        Rs[k], X[k] = R, x
        for i in range(s):
            # Crouch-Grossman stage: compose exponentials of the frozen
            # velocities on the right (body-frame form dR = R hat(Om)).
            Ri = R
            for j in range(i):
                Ri = Ri @ exp_so3(dt * A[i, j] * KR[j])
            xi_ = x + dt * (A[i, :i] @ KX[:i]) if i else x
            dOm, dtau, sig = closed_loop(t + Cc[i] * dt, Ri, xi_[:3], xi_[3:], desired,
                                         p, J, Jinv)
            if i == 0:
                # Stage 1 is the vector field at (t_k, y_k): record signals.
                for key in SIGNALS:
                    sigs[key][k] = sig[key]
                if k == n:
                    break
            KR[i] = xi_[:3]
            KX[i, :3], KX[i, 3:] = dOm, dtau
        if k == n:
            break
        for i in range(s):
            R = R @ exp_so3(dt * B[i] * KR[i])
        x = x + dt * (B @ KX)

    out = {"t": t_grid, "R": Rs, "Omega": X[:, :3], "tau": X[:, 3:], "J": J,
           "kind": nominal.kind, "params": p}
    out.update(sigs)
    out["wall_time"] = time.perf_counter() - t_start
    return out


# --------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------
def jnorm(v, J):
    """J-norm ||v||_J = sqrt(v^T J v) of rows.

    Parameters
    ----------
    v : ndarray, shape (N, 3)
    J : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape (N,)
    """
    return np.sqrt(np.einsum("ki,ij,kj->k", v, J, v))


def summary(sim):
    """The experiment's summary numbers of one simulation.

    Parameters
    ----------
    sim : dict
        Output of :func:`simulate_tracking`.

    Returns
    -------
    dict of float
        ``u_L2_J``, ``M_L2_J`` (final cumulative weighted L2 norms
        (int_0^T ||.||_J^2 dt)^{1/2}, trapezoid rule on the sample grid),
        ``max_eR_J``, ``max_eOmega_J``, ``max_etau_J``, ``final_eR_J``,
        ``final_eOmega_J``, ``final_etau_J``.
    """
    J, t = sim["J"], sim["t"]
    out = {}
    for key, name in (("u", "u"), ("M", "M")):
        cum = cumulative_trapezoid(jnorm(sim[key], J) ** 2, t, initial=0.0)
        out[f"{name}_L2_J"] = float(np.sqrt(cum[-1]))
    for key in ("eR", "eOmega", "etau"):
        nrm = jnorm(sim[key], J)
        out[f"max_{key}_J"] = float(nrm.max())
        out[f"final_{key}_J"] = float(nrm[-1])
    return out


def run(dt=0.002, tol=1e-3):
    """The whole baseline: both nominals, both closed loops, the summaries.

    Parameters
    ----------
    dt : float
    tol : float

    Returns
    -------
    dict
        ``{"natural_quintic_tension": summary, "cubic": summary, "timings": {...}}``
        (the nominals named as in :data:`sasaki.scenario.NOMINALS`); timings
        (seconds): ``bvp_natural_quintic_tension``, ``bvp_cubic``,
        ``sim_natural_quintic_tension``, ``sim_cubic``, ``total`` (all wall clock) and
        ``cpu_total`` (process CPU time, which is what to compare on a loaded
        machine).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    res, timings = {}, {}
    for kind in ("natural_quintic_tension", "cubic"):
        nom = solve_nominal(kind, tol=tol)
        timings[f"bvp_{kind}"] = nom.wall_time
        sim = simulate_tracking(nom, dt=dt)
        timings[f"sim_{kind}"] = sim["wall_time"]
        res[kind] = summary(sim)
    timings["total"] = time.perf_counter() - t0
    timings["cpu_total"] = time.process_time() - c0
    res["timings"] = timings
    return res


def main():
    res = run()
    q = "natural_quintic_tension"
    keys = list(res[q])
    print(f"{'quantity':<16} {q:>24} {'cubic':>16}")
    for k in keys:
        print(f"{k:<16} {res[q][k]:>24.6g} {res['cubic'][k]:>16.6g}")
    print("\nwall times (s):")
    for k, v in res["timings"].items():
        print(f"  {k:<22} {v:8.3f}")


if __name__ == "__main__":
    main()
