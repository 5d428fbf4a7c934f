"""Closed-loop attitude tracking with first-order actuator dynamics.

Simulates the generated tracking systems (``tracking_<nominal>`` of
:mod:`sasaki.layouts`, derived in :mod:`sasaki.derive.tracking`): the plant
of the paper's eq. ``effective_control_dynamics`` under the actuator feedback
of eq. ``control_design_M`` with the Lee-Leok-McClamroch desired torque,
following a nominal trajectory that is integrated alongside the plant from
the boundary-value solution's own initial state, so ``R_d``, ``Omega_d``,
``Omega_d_dot`` and ``Omega_d_ddot`` are exact to integration accuracy
(no interpolation of samples).  A spline nominal (``simulate(...,
spline=sol)``) is carried the same way segment by segment, its jets reset
to the spline's at every knot, where its top jet jumps.  One fixed-step CF4 run in generated C does
the whole horizon; the outputs (errors, ``tau_d``, ``tau_d_dot``, ``M``,
``u``) are evaluated by generated code on the output samples.

Every norm is the J-norm ``|v|_J = sqrt(v^T J v)``; the cumulative weighted
L2 norms ``(int_0^t |u|_J^2 ds)^(1/2)`` and the same for ``M`` come from the
integrated ``L2`` state, at the integrator's order.

An SE(3) scenario (``scenario.group == "SE3"``, :mod:`sasaki.scenario_se3`)
runs the closed loop ``se3_tracking_<nominal>`` the same way: poses and
twists, the I-norms of ``scenario.metric``, and each six-entry error split
into its attitude and position parts (:data:`SE3_SUMMARY_KEYS`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from . import validation
from .errors import AccuracyError, AccuracyWarning, ConvergenceError, InputError
from .layouts import LAYOUTS, slices
from .scenario import NOMINALS, Scenario, nominal_name
from .scenario_schema import SE3_NOMINALS

__all__ = [
    "check_run",
    "TrackingResult", "Norms", "simulate", "initial_state", "tracking_system", "plant_params",
    "SUMMARY_KEYS", "SE3_SUMMARY_KEYS", "summary_keys", "jnorm", "AccuracyWarning",
    "ACCURACY_WARN", "ACCURACY_REFUSE",
]

#: Estimated relative integration error of a run (see :func:`error_estimate`)
#: above which :func:`simulate` warns: the paper's scenario at h = 1 ms sits
#: near 1e-9, and halving h there changes every summary entry by < 1e-6.
ACCURACY_WARN = 1e-6
#: ... and above which it refuses: the result would be meaningless.
ACCURACY_REFUSE = 1e-2


#: keys of :meth:`TrackingResult.summary`, in table order
SUMMARY_KEYS = (
    "u_L2_J",
    "M_L2_J",
    "max_eR_J",
    "max_eOmega_J",
    "max_etau_J",
    "final_eR_J",
    "final_eOmega_J",
    "final_etau_J",
)

#: keys of :meth:`TrackingResult.summary` on SE(3), in table order: each part's norm
#: with its block of the metric I (the attitude, angular velocity and torque parts
#: with ``I[:3, :3]``, the position, velocity and force parts with ``I[3:, 3:]``)
SE3_SUMMARY_KEYS = ("u_L2_I", "M_L2_I", *(f"{w}_{e}_I" for w in ("max", "final")
                                          for e in ("eR", "ep", "eOmega", "eV", "etau",
                                                    "eforce")))


def summary_keys(scenario: Scenario) -> tuple[str, ...]:
    """The keys of a run's :meth:`TrackingResult.summary` for ``scenario``:
    :data:`SUMMARY_KEYS`, on SE(3) :data:`SE3_SUMMARY_KEYS`."""
    return SE3_SUMMARY_KEYS if scenario.group == "SE3" else SUMMARY_KEYS


#: the SE(3) loop's six-entry errors -> their rotational and translational parts
_SE3_PARTS = {"eg": ("eR", "ep"), "exi": ("eOmega", "eV"), "ew": ("etau", "eforce")}


def jnorm(v: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``sqrt(v^T J v)`` over the last axis: ``v`` shape=[..., 3] -> shape=[...]."""
    # (v J) . v: 32 us on 1001 samples, against 105 us for a three-operand einsum
    return np.sqrt(np.einsum("...i,...i->...", v @ J, v))


def tracking_params(scenario: Scenario, nominal: str) -> dict:
    """The generated system's parameters for ``scenario`` and ``nominal`` (on SE(3)
    ``I``, ``Iinv`` = ``scenario.metric`` and its inverse, the position gains and the
    true plant, :func:`sasaki.scenario_se3.plant_params`)."""
    nominal = nominal_name(nominal, "tracking_params")
    if scenario.group == "SE3":
        from .scenario_se3 import plant_params as se3_plant

        I = scenario.metric  # noqa: E741
        p = {"I": I, "Iinv": np.linalg.inv(I), "k_p": scenario.k_p, "k_v": scenario.k_v,
             **se3_plant(scenario, I)}
    else:
        p = {"J": scenario.J}
    p.update({
        "C": scenario.C, "K": scenario.K, "k_R": scenario.k_R, "k_Omega": scenario.k_Omega,
        "k_tau": scenario.k_tau,
        # no saturation: a radius no command reaches (the generated branch
        # then always takes the unsaturated piece)
        "M_max": np.finfo(float).max if scenario.M_max is None else scenario.M_max,
    })
    if nominal == "natural_quintic_tension":
        p.update(eps1=scenario.eps1, eps2=scenario.eps2)
    if scenario.model_error and scenario.group == "SO3":
        p.update(plant_params(scenario))
    return p


def plant_params(scenario: Scenario) -> dict[str, float]:
    """The plant parameters of a model-error variant (:data:`sasaki.layouts.PLANT_PARAMS`):
    ``scenario.plant_*`` where given, else the model's, and the disturbance
    ``d + a sin(w_d t)`` with ``w_d = 2 pi f`` (zero where not given)."""
    Jp = scenario.J if scenario.plant_J is None else scenario.plant_J
    Jpinv = np.linalg.inv(Jp)
    out = {}
    for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        out[f"Jp_{i}{j}"] = float(Jp[i, j])
        out[f"Jpinv_{i}{j}"] = float(Jpinv[i, j])
    out["C_p"] = scenario.C if scenario.plant_C is None else scenario.plant_C
    out["K_p"] = scenario.K if scenario.plant_K is None else scenario.plant_K
    d = np.zeros(3) if scenario.disturbance is None else scenario.disturbance
    a = np.zeros(3) if scenario.disturbance_amplitude is None else scenario.disturbance_amplitude
    for k, ax in enumerate("xyz"):
        out[f"d_{ax}"], out[f"a_{ax}"] = float(d[k]), float(a[k])
    f = scenario.disturbance_frequency
    out["w_d"] = 0.0 if f is None else 2.0 * math.pi * f
    return out


def tracking_system(scenario: Scenario, nominal: str) -> str:
    """The generated closed loop that simulates ``scenario`` tracking ``nominal``:
    ``tracking_<nominal>``, or its model-error variant when the scenario has a
    ``[plant]`` or ``[disturbance]`` (the default keeps today's system, bit for bit);
    on SE(3) ``se3_tracking_<system>`` (:data:`sasaki.scenario_schema.SE3_NOMINALS`)."""
    from .layouts import PLANT_OF

    if scenario.group == "SE3":
        return SE3_NOMINALS[nominal_name(nominal, "tracking_system")][1]
    name = NOMINALS[nominal_name(nominal, "tracking_system")][1]
    return PLANT_OF[name] if scenario.model_error else name


def initial_state(scenario: Scenario, nominal: str, y0_nominal: np.ndarray) -> np.ndarray:
    """Closed-loop initial state from the nominal's initial state.

    ``R(0) = R_d(0) exp(offset)``, ``Omega(0) = R(0)^T R_d(0) Omega_d(0) +
    offset_Omega``, ``tau(0) = tau0``, ``L2(0) = 0``; ``y0_nominal`` has
    shape=[n] in the layout of the nominal system (e.g. ``sol.y0``).  On SE(3)
    the same with poses (:func:`_initial_state_se3`).
    """
    nominal = nominal_name(nominal, "initial_state")
    system = tracking_system(scenario, nominal)
    nominal_system = _nominal_system(nominal, scenario.group)
    nom = slices(nominal_system)
    y0_nominal = np.asarray(y0_nominal, dtype=float)
    if y0_nominal.shape != (sum(s for _, s in LAYOUTS[nominal_system]),):
        raise InputError(
            f"y0_nominal must be a state of {nominal_system!r}, got shape {y0_nominal.shape}"
        )
    if scenario.group == "SE3":
        return _initial_state_se3(scenario, y0_nominal, nom, slices(system))
    Rd0 = validation.rotation(y0_nominal[nom["R"]].reshape(3, 3), "R_d(0)")
    Wd0 = y0_nominal[nom["W0"]]
    R0 = Rd0 @ scenario.offset_rotation
    sl = slices(system)
    y = np.zeros(sum(s for _, s in LAYOUTS[system]))
    y[sl["R"]] = R0.ravel()
    y[sl["Omega"]] = R0.T @ Rd0 @ Wd0 + scenario.offset_Omega
    y[sl["tau"]] = scenario.tau0
    y[sl["Rd"]] = Rd0.ravel()
    for f, s in nom.items():
        if f != "R":
            y[sl[f]] = y0_nominal[s]
    if "osc" in sl:  # (sin w_d t, cos w_d t) at t = 0
        y[sl["osc"]] = (0.0, 1.0)
    return y


def _initial_state_se3(scenario: Scenario, y0_nominal: np.ndarray, nom: dict,
                       sl: dict) -> np.ndarray:
    """``g(0) = g_d(0) E`` with ``E = (offset rotation, offset position)``, ``xi(0) =
    Ad_h xi_d(0) + (offset_Omega, offset_V)`` with ``h = g(0)^-1 g_d(0) = E^-1``,
    ``w(0) = (tau0, force0)``, ``L2(0) = 0``, the nominal's state as given."""
    from . import se3
    from .scenario_se3 import offset_pose

    gd0 = validation.pose_like(y0_nominal[nom["g"]].reshape(4, 4), "SE3", "g_d(0)")
    E = offset_pose(scenario)
    y = np.zeros(sl["W0"].start + len(y0_nominal) - nom["W0"].start)
    y[sl["g"]] = (gd0 @ E).ravel()
    y[sl["xi"]] = (se3.adjoint(se3.inverse(E)) @ y0_nominal[nom["W0"]]
                   + np.concatenate([scenario.offset_Omega, scenario.offset_V]))
    y[sl["w"]] = np.concatenate([scenario.tau0, scenario.force0])
    y[sl["gd"]] = gd0.ravel()
    y[sl["W0"].start:] = y0_nominal[nom["W0"].start:]
    return y


def _nominal_system(nominal: str, group: str = "SO3") -> str:
    from .layouts import GROUP_NOMINAL_OF, NOMINAL_OF

    if group == "SE3":
        return GROUP_NOMINAL_OF[SE3_NOMINALS[nominal][1]]
    return NOMINAL_OF[NOMINALS[nominal][1]]


@dataclass
class TrackingResult:
    """One closed-loop simulation on the output grid.

    Attributes
    ----------
    nominal : str
        A name of :data:`sasaki.scenario.NOMINALS` (``"natural_quintic_tension"``,
        ``"cubic"``, ``"min_command"``).
    t : ndarray, shape=[m]
        Uniform output times on ``[0, T]``.
    states : ndarray, shape=[m, n]
        Closed-loop states (layout ``tracking_<nominal>``).
    outputs : dict of str -> ndarray, shape=[m, 3]
        ``eR, eOmega, etau, tau_d, tau_d_dot, M, u`` (:data:`sasaki.layouts.OUTPUTS`).
        On SE(3) shape=[m, 6]: ``eg, exi, ew, w_d, w_d_dot, M, M_raw, u``, and their
        parts shape=[m, 3]: ``eR, ep`` (attitude and position errors, body
        frame), ``eOmega, eV`` and ``etau, eforce``.
    norms : mapping of str -> ndarray, shape=[m]
        J-norms of every output, and ``u_L2``/``M_L2``: the cumulative
        weighted L2 norms (:class:`Norms`: each computed when first read).
        On SE(3) I-norms (``scenario.metric``), a part's with its block of I.
    switches : list of float
        Times where the command enters or leaves saturation (located to
        ~1e-14 of a step, see :func:`_integrate_located`).
    error_estimate : float
        Estimated relative integration error of the states (:func:`error_estimate`).
    """

    nominal: str
    scenario: Scenario
    t: np.ndarray
    states: np.ndarray
    outputs: dict
    norms: Mapping
    switches: list
    error_estimate: float = float("nan")

    def field(self, name: str) -> np.ndarray:
        """A state field over the grid, e.g. ``"R"`` -> shape=[m, 3, 3]."""
        s = slices(tracking_system(self.scenario, self.nominal))[name]
        a = self.states[:, s]
        n = {9: 3, 16: 4}.get(a.shape[1])
        return a if n is None else a.reshape(-1, n, n)

    def summary(self) -> dict[str, float]:
        """The experiment's table row (keys :data:`SUMMARY_KEYS`; on SE(3)
        :data:`SE3_SUMMARY_KEYS`)."""
        n = self.norms
        if self.scenario.group == "SE3":
            row = {"u_L2_I": float(n["u_L2"][-1]), "M_L2_I": float(n["M_L2"][-1])}
            for k in SE3_SUMMARY_KEYS[2:]:
                which, e, _ = k.split("_")
                row[k] = float(n[e].max() if which == "max" else n[e][-1])
            return row
        return {
            "u_L2_J": float(n["u_L2"][-1]),
            "M_L2_J": float(n["M_L2"][-1]),
            "max_eR_J": float(n["eR"].max()),
            "max_eOmega_J": float(n["eOmega"].max()),
            "max_etau_J": float(n["etau"].max()),
            "final_eR_J": float(n["eR"][-1]),
            "final_eOmega_J": float(n["eOmega"][-1]),
            "final_etau_J": float(n["etau"][-1]),
        }

    def saturated(self) -> np.ndarray:
        """shape=[m] bool: samples where the command sits on ``|M|_2 = M_max``."""
        if self.scenario.M_max is None:
            return np.zeros(len(self.t), dtype=bool)
        nM = np.linalg.norm(self.outputs["M"], axis=-1)
        return nM >= self.scenario.M_max * (1 - 1e-12)


def simulate(
    scenario: Scenario, nominal: str, y0_nominal: np.ndarray | None = None,
    backend: str = "auto", *, spline=None, curve=None, time_limit: float | None = None,
) -> TrackingResult:
    """Simulate the closed loop of ``scenario`` tracking ``nominal``.

    Parameters
    ----------
    scenario : Scenario
    nominal : {"natural_quintic_tension", "cubic", "min_command"}
        The nominal tracked (:data:`sasaki.scenario.NOMINALS`); the old name
        ``"quintic_tension"`` of the natural quintic is accepted with a
        :class:`sasaki.errors.SasakiDeprecationWarning`.
    y0_nominal : ndarray, shape=[n_nominal]
        The nominal's initial state (``BVPSolution.y0``); not with ``spline``.
    backend : {"auto", "c", "numpy"}
        Passed to :func:`sasaki.load_system`.
    spline : SplineSolution, optional
        Track this spline (:func:`sasaki.solve_spline`, on ``[0, scenario.T]``,
        in the nominal's system): its jets are integrated alongside the plant
        from ``spline.starts[0]`` and reset to ``spline.starts[i]`` at every
        knot ``t_i``, where the top jet jumps (:func:`_integrate_knots`).
    curve : BVPSolution, optional
        SE(3): the planned nominal (:func:`sasaki.solve_bvp`), instead of
        ``y0_nominal``: the nominal's jets start at ``curve.y0`` and are reset to
        the curve at :func:`curve_resets`' knots (:func:`_integrate_knots`).
    time_limit : float, optional
        Seconds for the whole run, its error estimate included (``None``: no
        limit), checked inside the C run before every step
        (:class:`sasaki.bvp.budget.RunLimit`); once spent,
        :class:`sasaki.errors.TimeLimitError`.

    Raises
    ------
    InputError
        Before any step: a bad argument, ``MemoryLimitError`` (states over the
        memory limit), ``ScenarioError`` (a disturbance faster than the step).
    AccuracyError
        The run left the finite numbers, or its error estimate is above :data:`ACCURACY_REFUSE`.
    ConvergenceError
        More than :data:`MAX_SWITCHES` saturation switches (a ``RuntimeError``).
    TimeLimitError
        ``time_limit`` was spent.

    Returns
    -------
    TrackingResult
        The closed loop on the scenario's output grid: states, the outputs
        (tracking errors, torques, command and proxy input, body frame), their
        J-norms and cumulative L2 norms, the saturation switches and the run's
        integration-error estimate.

    Notes
    -----
    On SE(3) the nominal is the ``solve_bvp(..., group="SE3", metric=I)``
    solution's (``y0_nominal`` in the layout of ``se3_cubic``, ``se3_quintic_tension``
    or ``se3_min_command``), the loop ``se3_tracking_<nominal>``, on fixed CF4
    steps.  The saturation's switches (``|M_raw|_2 = M_max`` over the six
    entries) are located as on SO(3): in one C call with the C backend, by the
    Python loop (:func:`_integrate_located_py`) otherwise.  ``spline=`` is refused
    (the SE(3) nominals are two-point problems).
    """
    from .bvp.budget import RunLimit
    from .dynamics import load_system

    # from the call: loading the system is part of the run's time
    limit = None if time_limit is None else RunLimit(
        validation.positive(time_limit, "time_limit"))
    nominal = nominal_name(nominal, "simulate")
    if nominal not in NOMINALS:
        raise InputError(f"unknown nominal {nominal!r}; expected one of {sorted(NOMINALS)}")
    name = tracking_system(scenario, nominal)
    if spline is not None and scenario.group == "SE3":
        raise InputError("spline= is SO(3)'s: an SE(3) scenario's nominals are two-point "
                         "boundary problems (give y0_nominal)")
    knots = None
    if spline is not None:
        y0_nominal = _spline_start(scenario, nominal, y0_nominal, spline)
        knots = spline.knots, spline.starts
    elif curve is not None:
        if scenario.group != "SE3" or y0_nominal is not None:
            raise InputError("curve= is an SE(3) scenario's planned nominal, given instead "
                             "of y0_nominal")
        knots = curve_resets(scenario, nominal, curve)
        y0_nominal = knots[1][0]
    elif y0_nominal is None:
        raise InputError("simulate needs y0_nominal (the nominal's initial state) or spline=")
    check_run(scenario, nominal)
    system = load_system(name, backend)
    h = scenario.T / scenario.n_steps
    bound = system.bind(**tracking_params(scenario, nominal))
    y0 = initial_state(scenario, nominal, y0_nominal)
    M_raw = system.output_slices["M_raw"]
    if knots is None:
        def integrate(step, n):
            return _integrate_located(bound, y0, step, n, scenario.M_max, M_raw, limit)
    else:
        def integrate(step, n):
            return _integrate_knots(bound, y0, step, n, scenario.M_max, M_raw, *knots, name,
                                    limit)
    fine, events = integrate(h, scenario.n_steps)
    states = fine[:: scenario.steps_per_sample]
    _check_finite(states, name, scenario.T)
    err = _run_error(integrate, h, scenario.n_steps, fine)
    _check_accuracy(err, h)
    t = np.linspace(0.0, scenario.T, scenario.samples)
    out = bound.outputs(states)
    outputs = {f: out[:, s] for f, s in system.output_slices.items()}
    L2 = states[:, slices(name)["L2"]]
    I, weights = scenario.metric, {}  # noqa: E741
    if scenario.group == "SE3":
        for six, (rot, trans) in _SE3_PARTS.items():
            outputs[rot], outputs[trans] = outputs[six][:, :3], outputs[six][:, 3:]
            weights.update({rot: I[:3, :3], trans: I[3:, 3:]})
    # the running integrals are nondecreasing in exact arithmetic; clip the
    # round-off below zero at t = 0 before the square root
    norms = Norms(outputs, I, weights, u_L2=np.sqrt(np.maximum(L2[:, 0], 0.0)),
                  M_L2=np.sqrt(np.maximum(L2[:, 1], 0.0)))
    return TrackingResult(nominal, scenario, t, states, outputs, norms, events, err)


class Norms(Mapping):
    """The J-norms of a run's outputs (:func:`jnorm`), each computed when first read,
    then the given ones (``u_L2``, ``M_L2``): a sweep's row reads three of the
    eight outputs' norms, and the five others cost as much as the row's summary.
    A norm is taken of the ``outputs`` and ``J`` held (or ``weights[key]``, an
    SE(3) part's block of the metric), when first read (the result's own
    arrays, which nothing changes in place)."""

    def __init__(self, outputs: dict, J: np.ndarray, weights: dict | None = None,
                 **given: np.ndarray):
        self._outputs, self._J, self._weights = outputs, J, weights or {}
        self._keys = (*outputs, *given)
        self._done = dict(given)

    def __getitem__(self, key: str) -> np.ndarray:
        v = self._done.get(key)
        if v is None:
            v = self._done[key] = jnorm(self._outputs[key], self._weights.get(key, self._J))
        return v

    def __contains__(self, key: object) -> bool:
        return key in self._keys

    def __iter__(self):
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)


#: a sinusoidal disturbance needs at least this many steps per period: below it the
#: fixed step samples it aliased (at 2, the Nyquist rate, it sees none of it)
STEPS_PER_PERIOD = 4


def check_run(scenario: Scenario, nominal: str) -> None:
    """Refuse a tracking run of ``nominal`` before any work: when its states (the
    run's and its step-doubled error estimate's) would exceed the memory limit
    (:class:`~sasaki.errors.MemoryLimitError`), or its disturbance is faster than
    the step (fewer than :data:`STEPS_PER_PERIOD` steps per period,
    :class:`~sasaki.errors.ScenarioError`)."""
    from .bvp.budget import check_memory, states_bytes
    from .errors import ScenarioError

    name = tracking_system(scenario, nominal)
    n = sum(size for _, size in LAYOUTS[name])
    ns, sps = scenario.n_steps, scenario.steps_per_sample
    h = scenario.T / ns
    check_memory(states_bytes(ns + 1 + ns // 2 + 1, n),
                 f"the {name} run's states ({ns:,} steps: {scenario.samples - 1:,} samples x "
                 f"steps_per_sample {sps:,})", "fewer output.steps_per_sample or output.samples")
    f = scenario.disturbance_frequency
    if f is not None and f * h * STEPS_PER_PERIOD > 1.0:
        need = math.ceil(STEPS_PER_PERIOD * f * scenario.T / (scenario.samples - 1))
        raise ScenarioError(
            f"disturbance.frequency = {f:g} Hz is faster than the step h = {h:.3g} s (a period "
            f"of {1.0 / f:.3g} s, under {STEPS_PER_PERIOD} steps): lower disturbance.frequency "
            f"below {1.0 / (STEPS_PER_PERIOD * h):.3g} Hz or raise output.steps_per_sample "
            f"to >= {need:,}")


def _check_finite(states: np.ndarray, name: str, T: float) -> None:
    if not np.all(np.isfinite(states)):
        bad = int(np.argmax(~np.all(np.isfinite(states), axis=1)))
        t_bad = bad * T / (len(states) - 1)
        raise AccuracyError(
            f"{name}: the closed loop left the finite range by t = {t_bad:.6g}; "
            "check the gains and the actuator (C, K, M_max)"
        )


def error_estimate(fine: np.ndarray, coarse: np.ndarray) -> float:
    """Richardson estimate of the relative error of a fourth-order run.

    Parameters
    ----------
    fine : ndarray, shape=[n + 1, d]
        The run at step ``h``.
    coarse : ndarray, shape=[n // 2 + 1, d]
        The same run at step ``2 h`` (on every other node of ``fine``).

    Returns
    -------
    float
        ``max |fine - coarse| / (2^4 - 1)`` over the common nodes, each
        component scaled by ``max(1, max_t |fine|)``.
    """
    common = fine[: 2 * (len(coarse) - 1) + 1 : 2]
    scale = np.maximum(1.0, _column_max(np.abs(fine)))
    diff = np.abs(common - coarse) / scale
    return float(diff.max() / 15.0) if np.all(np.isfinite(diff)) else float("inf")


def _column_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=0)`` of a tall, narrow ``a`` (overwritten), by folding halves: numpy
    reduces axis 0 row by row (50 us for 2001 x 41), the folds run long loops (15 us);
    a NaN propagates as in ``max``."""
    while len(a) > 1:
        half = len(a) // 2
        top = a[:half]
        np.maximum(top, a[half : 2 * half], out=top)
        if len(a) % 2:
            np.maximum(top[0], a[-1], out=top[0])
        a = top
    return a[0]


def _run_error(integrate, h: float, n: int, fine: np.ndarray) -> float:
    """:func:`error_estimate` of the run ``fine`` (``integrate(h, n)``) by step
    doubling on its grid (or, for a single step, by halving it: the error of
    the halved run is 1/16 of the run's)."""
    if n >= 2:
        return error_estimate(fine, integrate(2 * h, n // 2)[0])
    return 16.0 * error_estimate(integrate(h / 2, 2 * n)[0], fine)


def _spline_start(scenario: Scenario, nominal: str, y0_nominal, spline) -> np.ndarray:
    """``spline.starts[0]``, once the spline is checked to be ``nominal``'s on ``[0, T]``."""
    if y0_nominal is not None:
        raise InputError("give y0_nominal or spline=, not both (the spline's start is y0)")
    want = _nominal_system(nominal)
    if spline.system_name != want:
        raise InputError(f"spline= is a {spline.problem} spline (system {spline.system_name!r}); "
                         f"the {nominal} nominal needs system {want!r}")
    t0, t1 = float(spline.knots[0]), float(spline.knots[-1])
    if t0 != 0.0 or abs(t1 - scenario.T) > 1e-12 * scenario.T:
        raise InputError(f"spline= spans [{t0:g}, {t1:.15g}]; the scenario runs on "
                         f"[0, {scenario.T:.15g}]")
    return np.asarray(spline.starts[0], dtype=float)


#: a knot within this fraction of a step of a grid point is on it (no partial
#: step of ~1e-9 h: its error, ~1e-9 h |f|, is far below the method's)
_ON_GRID = 1e-9


def _reset_nominal(y: np.ndarray, start: np.ndarray, name: str) -> np.ndarray:
    """``y`` with its nominal part (``Rd`` or ``gd``, ``W0..Wk``) replaced by the nominal
    state ``start``."""
    from .layouts import GROUP_NOMINAL_OF, NOMINAL_OF

    y = y.copy()
    sl = slices(name)
    for f, s in slices({**NOMINAL_OF, **GROUP_NOMINAL_OF}[name]).items():
        y[sl[_REFERENCE_FIELD.get(f, f)]] = start[s]
    return y


#: a nominal's group field -> the closed loop's field of the reference it integrates
_REFERENCE_FIELD = {"R": "Rd", "g": "gd"}
#: the planned curve's reset interval is this many e-foldings of its fastest mode
_RESET_FOLDS = 1.0


def curve_resets(scenario: Scenario, nominal: str, curve) -> tuple[np.ndarray, np.ndarray]:
    """Knots on the scenario's step grid and the planned ``curve``'s states there,
    ``(knots (N + 1,), starts (N, n_nominal))``, one knot every :data:`_RESET_FOLDS`
    e-foldings of the nominal's fastest mode (``N = 1``: none).

    The nominal's jet equations have growing modes: ``e^(eps2 t)`` (and ``e^(sqrt(eps1)
    t)``) for the natural quintic in tension, ``e^(t / C)`` for the minimum command.
    Integrated forward from ``curve.y0`` alone over ``T``, the nominal would leave the
    planned curve by the rounding error times ``e^(rate T)``, 1e12 at ``eps2 T = 28``;
    the boundary solve shoots on segments for the same reason.  Reset to the curve's
    own states (exact points of the planned nominal, whose jets are continuous), the
    loop tracks the curve that was planned.  The cubic's modes grow polynomially: no
    knots.
    """
    rate = {"natural_quintic_tension": max(scenario.eps2, math.sqrt(scenario.eps1)),
            "min_command": 1.0 / scenario.C}.get(nominal, 0.0)
    n = max(1, math.ceil(rate * scenario.T / _RESET_FOLDS))
    k = np.unique(np.round(np.linspace(0, scenario.n_steps, n + 1)).astype(int))
    knots = k * (scenario.T / scenario.n_steps)
    knots[-1] = scenario.T
    return knots, np.atleast_2d(curve(knots[:-1]))


def _integrate_knots(bound, y0, h, n_steps, M_max, M_raw, knots, starts, name, limit=None):
    """:func:`_integrate_located` on ``[0, n_steps h]`` for a nominal with knots.

    The nominal's top jet jumps at each interior knot, so no one flow of
    its system passes through: each segment is integrated on its own (a
    partial step from its knot to the next grid point, whole steps, a partial
    step to its end knot), and at knot ``t_i`` the nominal part is reset to
    the spline's right-hand state ``starts[i]`` while the plant's part goes
    on.  The closed loop's field jumps there too (``tau_d_dot`` holds the top
    jet), which the split keeps off every step's interior, so the run stays
    fourth order.  A sample on a knot holds the right-hand state, as
    ``SplineSolution.__call__`` does.  A change of saturation across a reset is
    recorded as a switch at the knot.

    Parameters
    ----------
    knots : ndarray, shape=[N + 1]
        ``0 = t_0 < ... < t_N``; knots past ``n_steps h`` are ignored.
    starts : ndarray, shape=[N, n_nominal]
        Segment start states in the nominal system's layout.
    limit : RunLimit, optional
        The run's limit (:func:`_integrate_located`), over all its segments.

    Returns the states on the grid, shape=[n_steps + 1, n], and the switch times.
    """
    end = n_steps * h
    states = np.empty((n_steps + 1, len(y0)))
    states[0] = y0
    events: list[float] = []
    y = np.asarray(y0, dtype=float)

    def partial(y, t, dt):
        run, ev = _integrate_located(bound, y, dt, 1, M_max, M_raw, limit)
        events.extend(t + e for e in ev)
        return run[-1]

    for i in range(len(knots) - 1):
        ta, tb = float(knots[i]), min(float(knots[i + 1]), end)
        if ta >= end - _ON_GRID * h:
            break
        if i > 0:
            y = _knot_reset(bound, y, starts[i], name, M_max, M_raw, ta, events)
        ka = math.ceil(ta / h - _ON_GRID)
        kb = math.floor(tb / h + _ON_GRID)
        if ka > kb:  # the whole segment inside one step
            y = partial(y, ta, tb - ta)
            continue
        if ka * h - ta > _ON_GRID * h:
            y = partial(y, ta, ka * h - ta)
        run, ev = _integrate_located(bound, y, h, kb - ka, M_max, M_raw, limit)
        events.extend(ka * h + e for e in ev)
        states[ka: kb + 1] = run
        y = run[-1]
        if tb - kb * h > _ON_GRID * h:
            y = partial(y, kb * h, tb - kb * h)
    return states, events


def _knot_reset(bound, y, start, name, M_max, M_raw, t, events) -> np.ndarray:
    """The right-hand state at knot ``t`` (:func:`_reset_nominal`); a jump of the
    command across ``|M|_2 = M_max`` there is a switch at ``t``."""
    right = _reset_nominal(y, start, name)
    if M_max is not None:
        m = bound.outputs(np.stack([y, right]))[:, M_raw]
        side = np.einsum("ij,ij->i", m, m) > M_max**2
        if side[0] != side[1]:
            events.append(t)
    return right


def _check_accuracy(err: float, h: float) -> None:
    import warnings

    what = f"estimated relative integration error {err:.2g} at step h = {h:.3g} s"
    if not err <= ACCURACY_REFUSE:
        raise AccuracyError(
            f"{what}: the run is not resolved (above {ACCURACY_REFUSE:g}); "
            "raise output.samples or output.steps_per_sample"
        )
    if err > ACCURACY_WARN:
        warnings.warn(
            f"{what} (above {ACCURACY_WARN:g}); raise output.samples or "
            "output.steps_per_sample for a resolved run", AccuracyWarning, stacklevel=3,
        )


#: more switches than this in one run means chattering on the saturation
#: sphere, which fixed steps cannot resolve honestly
MAX_SWITCHES = 1000

#: steps integrated past the last step known to be on one side of the
#: saturation sphere, at first and after a switch (redoing the whole rest of
#: the run once made a run with an early switch cost two runs); the window
#: doubles after each window without a switch, up to LOCATE_WINDOW_MAX, so a
#: switch redoes at most that many steps and a run without one makes few calls
LOCATE_WINDOW = 64
LOCATE_WINDOW_MAX = 1024


def _integrate_located(bound, y0, h, n_steps, M_max, M_raw, limit=None):
    """CF4 on the uniform grid, with each saturation switch located exactly.

    The closed loop is only Lipschitz where ``|M_raw|_2`` crosses ``M_max``
    (the radial projection has a kink there), and a fixed step straddling the
    switch loses the method's order (measured: first to second order in h
    on the paper's scenario).  So each step whose end points lie on
    different sides is redone as two steps, to the switch and from it, with
    the switch time found by Brent's method on the step fraction; both parts
    then see a smooth field and the run stays fourth order.  With the C
    backend the loop is one call (:meth:`~sasaki.dynamics.BoundSystem.integrate_located`,
    Brent's method in C); :func:`_integrate_located_py` is its reference.

    A :class:`~sasaki.bvp.budget.RunLimit` ``limit`` is checked before every step
    in C (without saturation and in the Python loop: between runs of
    :data:`LOCATE_WINDOW_MAX` steps at most); once spent it raises
    :class:`~sasaki.errors.TimeLimitError`.  The same C kernel serves every group's
    loop (SO(3)'s three entries of ``M_raw``, SE(3)'s six).

    Returns the states, shape=[n_steps + 1, n], and the switch times.
    """
    if M_max is None:
        return _integrate_limited(bound, y0, h, n_steps, limit), []
    located = bound.integrate_located(y0, h, n_steps, M_max, MAX_SWITCHES, limit)
    if located is None:
        return _integrate_located_py(bound, y0, h, n_steps, M_max, M_raw, limit)
    states, events, complete = located
    if not complete:
        raise _chattering()
    return states, events


def _run_name(bound) -> str:
    """What a spent limit names: the run, as the C kernel's status names it."""
    return f"{bound.system.name}: the tracking run"


def _integrate_limited(bound, y0, h, n_steps, limit):
    """``bound.integrate_fixed(y0, 0, h, n_steps)``, with a ``limit`` asked between runs
    of :data:`LOCATE_WINDOW_MAX` steps (the states are those of one run: each step
    depends only on the state before it)."""
    if limit is None or n_steps <= LOCATE_WINDOW_MAX:
        if limit is not None:
            limit.charge(n_steps, _run_name(bound))
        return bound.integrate_fixed(y0, 0.0, h, n_steps)
    states = np.empty((n_steps + 1, len(y0)))
    states[0] = y0
    for k in range(0, n_steps, LOCATE_WINDOW_MAX):
        m = min(LOCATE_WINDOW_MAX, n_steps - k)
        limit.charge(m, _run_name(bound))
        states[k: k + m + 1] = bound.integrate_fixed(states[k], 0.0, h, m)
    return states


def _chattering() -> ConvergenceError:
    """The switch location never settles: the command chatters on ``|M|_2 = M_max``."""
    return ConvergenceError(
        f"more than {MAX_SWITCHES} saturation switches (|M|_2 = M_max chattering); "
        "refine the step (output.steps_per_sample) or change the gains"
    )


def _integrate_located_py(bound, y0, h, n_steps, M_max, M_raw, limit=None):
    """:func:`_integrate_located` in Python, scipy's brentq for the switches.  The run
    goes :data:`LOCATE_WINDOW` steps at a time, so the steps after a switch are
    integrated once from its corrected state, not twice."""

    def outside(Y):
        m = bound.outputs(Y)[..., M_raw]
        return np.einsum("...i,...i->...", m, m) - M_max**2

    states = np.empty((n_steps + 1, len(y0)))
    states[0] = y0
    events: list[float] = []
    k, side = 0, bool(outside(states[:1])[0] > 0)
    window = LOCATE_WINDOW
    while k < n_steps:
        m = min(window, n_steps - k)
        if limit is not None:
            limit.charge(m, _run_name(bound))
        run = bound.integrate_fixed(states[k], 0.0, h, m)
        flips = np.nonzero((outside(run[1:]) > 0) != side)[0]
        j = m if len(flips) == 0 else int(flips[0])
        states[k + 1 : k + j + 1] = run[1 : j + 1]
        k += j
        window = min(2 * window, LOCATE_WINDOW_MAX) if j == m else LOCATE_WINDOW
        if j < m:  # the step from k crosses the sphere
            if len(events) >= MAX_SWITCHES:
                raise _chattering()
            states[k + 1], theta = _split_step(bound, states[k], h, outside)
            events.append((k + theta) * h)
            k += 1
            side = bool(outside(states[k : k + 1])[0] > 0)
    return states, events


def _split_step(bound, yk, h, outside) -> tuple[np.ndarray, float]:
    """The step of ``h`` from ``yk`` across the saturation sphere, taken as two
    steps: to the switch (fraction ``theta`` of ``h``, by Brent's method on
    ``outside``, which changes sign over the step) and from it."""
    from scipy.optimize import brentq

    def part(theta):
        return bound.integrate_fixed(yk, 0.0, theta * h, 1)[1]

    theta = brentq(lambda th: outside(part(th)), 0.0, 1.0, xtol=1e-14, rtol=1e-15)
    y1 = bound.integrate_fixed(part(theta), 0.0, (1.0 - theta) * h, 1)[1]
    return y1, theta
