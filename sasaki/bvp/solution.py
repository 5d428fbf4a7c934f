"""The solution object of :func:`sasaki.solve_bvp`, with ``.npz`` save/load
(:mod:`sasaki.solution_io`)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..quantities import Kinematics
from ..solution_io import read_solution, write_solution
from .problems import get_problem
from .stages import StageRecord

__all__ = ["BVPSolution", "load_solution"]

#: the boundary data's names in files written before ``RT``/``OmegaT`` were their names
_RENAMED = {"R1": "RT", "Omega1": "OmegaT"}
#: the rotation coordinates leading a twist (sasaki.derive.lie.instances)
_ROTATION_PART = {"SE3": 3, "SE2": 1}


class BVPSolution(Kinematics):
    """A converged boundary-value solution.

    ``sol(t)``: the state at ``t`` (scalar -> ``(n,)``, array -> ``(..., n)``)
    in the layout of ``load_system(sol.system_name)``, exact to the
    integration accuracy of the fixed-step method used by the solve (RKMK8 by
    default, or CF4; partial steps, see :class:`sasaki.integration.Trajectory`).
    ``sol.R(t)`` the attitude, ``sol.rotation(t)`` the same as a scipy
    ``Rotation``; ``sol.angular_velocity(t)`` (rad/s),
    ``sol.angular_acceleration(t)`` (rad/s^2), ``sol.torque(t)`` (N m) and
    ``sol.command(t, C=, K=)``, body frame (:mod:`sasaki.quantities`).
    ``sol.y0`` is the initial state, ``sol.cost`` the cost functional of the
    problem, ``1/2 int |.|_J^2`` (:attr:`cost`),
    ``sol.iterations`` the total Newton iterations (over all continuation
    stages), ``sol.residual_history`` the inf-norm residuals, ``sol.info``
    details (segments, steps, integration-error estimate), ``sol.stages``
    the steps of the rescue ladder that ran (:class:`sasaki.bvp.stages.StageRecord`;
    empty for files saved before they were recorded), ``sol.data`` the boundary
    data (``T``, ``R0``, ``RT``, ``Omega0``, ``OmegaT``, ``W1_0``, ``W1_T``, and
    ``K`` for the ``min_command`` problems).

    On SE(3) and SE(2) (``sol.group``, ``"SE3"`` or ``"SE2"``): ``sol.pose(t)`` the
    homogeneous matrices ``g(t)``, ``sol.R(t)`` their rotation block,
    ``sol.rotation(t)`` it as a scipy ``Rotation`` (SE(2): about ``z``),
    ``sol.translation(t)`` the position (m, world frame), ``sol.twist(t)`` the
    body twist ``W0`` and ``sol.angular_velocity(t)`` its rotation part; the
    metric is ``sol.params["I"]``.
    """

    def __init__(self, problem, params, data, trajectory, iterations, residual_history, info,
                 stages=(), group="SO3", spec=None):
        self.problem = problem
        # a user's group has no key to look its problem up by: its spec is passed
        self.spec = get_problem(problem, group) if spec is None else spec
        self.group = self.spec.group
        self.system_name = self.spec.system
        self.params = dict(params)  # J (3,3) or I (d, d), scalars
        self.data = dict(data)  # T, R0, RT, Omega0, OmegaT, W1_0, W1_T
        self.trajectory = trajectory
        self.iterations = int(iterations)
        self.residual_history = [float(r) for r in residual_history]
        self.info = dict(info)
        self.stages: tuple[StageRecord, ...] = tuple(stages)
        self._cost: float | None = None

    def __repr__(self):
        return (
            f"<{type(self).__name__} {self.problem} T={self.T:g} cost={self.cost:.6g} "
            f"iterations={self.iterations} residual={self.residual:.2e}>"
        )

    @property
    def T(self) -> float:
        """The horizon, s."""
        return float(self.data["T"])

    @property
    def t(self) -> np.ndarray:
        """The trajectory's node times, s, ``(m,)``."""
        return self.trajectory.t

    @property
    def residual(self) -> float:
        """The last inf-norm residual of the boundary conditions."""
        return self.residual_history[-1] if self.residual_history else float("nan")

    @property
    def y0(self) -> np.ndarray:
        """The state at ``t = 0``, ``(n,)``."""
        return self.trajectory.y0

    @property
    def y1(self) -> np.ndarray:
        """The state at ``t = T``, ``(n,)``."""
        return self.trajectory.y1

    def __call__(self, t: ArrayLike) -> np.ndarray:
        """The state at ``t`` (s): ``(n,)`` for a scalar, ``(..., n)`` for an array.

        In the layout of ``load_system(sol.system_name)`` (:mod:`sasaki.layouts`):
        ``R`` row-major (9), then the jets ``W0, W1, ...`` (3 each); exact partial
        steps of the solve's integrator between nodes.
        """
        return self.trajectory(t)

    def field(self, name: str, t: ArrayLike) -> np.ndarray:
        """One field of the state at ``t`` (s): ``"R"`` as ``(..., 3, 3)``, a jet
        ``"W0"`` (rad/s), ``"W1"`` (rad/s^2), ... as ``(..., 3)``; body frame."""
        return self.trajectory.field(name, t)

    def R(self, t: ArrayLike) -> np.ndarray:
        """The attitude at ``t`` (s), ``(3, 3)`` or ``(..., 3, 3)`` (body to world:
        ``Rdot = R hat(Omega)``); :meth:`rotation` gives it as a scipy ``Rotation``.
        On SE(3) (SE(2)) the rotation block of :meth:`pose`, ``(..., 3, 3)``
        (``(..., 2, 2)``)."""
        if self.group == "SO3":
            return self.trajectory.R(t)
        self._rigid("R(t)")
        k = self.spec.G.matrix_shape[0] - 1
        return self.pose(t)[..., :k, :k]

    def pose(self, t: ArrayLike) -> np.ndarray:
        """The group element at ``t`` (s): on SE(3) the homogeneous ``(4, 4)`` or
        ``(..., 4, 4)`` pose ``[[R, p], [0, 1]]`` (SE(2): ``(3, 3)``), body to world;
        on SO(3) the attitude."""
        Y = np.asarray(self(t))
        return Y[..., : self.spec.n_mat].reshape(Y.shape[:-1] + self.spec.G.matrix_shape)

    def translation(self, t: ArrayLike) -> np.ndarray:
        """The position ``p(t)`` of the body's reference point, m, world frame:
        ``(..., 3)`` on SE(3), ``(..., 2)`` on SE(2) (the last column of :meth:`pose`)."""
        if self.group == "SO3":
            raise InputError("translation(t) is a pose's: this curve is on SO(3), a pure "
                             "rotation; solve with group='SE3' for poses")
        self._rigid("translation(t)")
        k = self.spec.G.matrix_shape[0] - 1
        return self.pose(t)[..., :k, k]

    def twist(self, t: ArrayLike) -> np.ndarray:
        """The body twist ``W0(t)``, ``(..., d)`` (SE(3): ``(omega, v)``, rad/s and m/s;
        SE(2): ``(omega, v_x, v_y)``; SO(3): the angular velocity)."""
        return self._jets(t, 1)[0]

    def angular_velocity(self, t: ArrayLike) -> np.ndarray:
        """The body angular velocity, rad/s: ``W0`` on SO(3), the rotation part of the
        twist on SE(3) (``(..., 3)``) and SE(2) (``(..., 1)``)."""
        W0 = self.twist(t)
        if self.group != "SO3":
            self._rigid("angular_velocity(t)")
        return W0 if self.group == "SO3" else W0[..., : _ROTATION_PART[self.group]]

    def _rigid(self, what: str) -> None:
        """Refuse ``what``, a rigid motion's quantity, on a user's group."""
        if self.spec.user is not None:
            raise InputError(f"{what} is a rigid motion's; on the user's group {self.group} "
                             "read pose(t) (its matrices) and twist(t) (coordinates in its basis)")

    def _jets(self, t: ArrayLike, k: int) -> list:
        if self.group == "SO3":
            return self.trajectory._jets(t, k)
        Y = np.asarray(self(t))
        return [Y[..., self.spec.state[f"W{i}"]] for i in range(k)]

    def _inertia(self) -> np.ndarray:
        if self.group != "SO3":
            raise InputError(f"this quantity is a rigid body's on SO(3) (its inertia J); on "
                             f"{self.group} read pose(t), twist(t) and field('W1', t)")
        return np.asarray(self.params["J"], float)

    def _actuator(self) -> tuple[float, float] | None:
        if not self.spec.commands:
            return None
        return float(self.params["C"]), float(self.data["K"])

    def cost_integrand(self, Y):
        """The integrand (without the 1/2) at states ``Y (m, n)``."""
        J = np.asarray(self.params[self.spec.metric], float)
        w = self.spec.cost_weights(self.params)
        out = np.zeros(Y.shape[0])
        for k, wk in enumerate(w):
            if wk:
                W = Y[:, self.spec.state[f"W{k}"]]
                out += wk * np.einsum("mi,ij,mj->m", W, J, W)
        return out

    def feedforward_cost(self, C: float, K: float) -> float:
        """``1/2 int |M_ff|_J^2``: the command that flies this curve exactly with the
        actuator ``C taudot + tau = K M`` (:func:`sasaki.command.command`), by the
        same Gauss-Legendre quadrature as :attr:`cost`.  Any problem's curve (its
        ``W0, W1, W2``)."""
        if self.group != "SO3":
            params = {**self.params, "C": C}
            return 0.5 * self._quad(lambda Y: self.spec.command_density(params, K, Y))
        from sasaki.command import command

        J = np.asarray(self.params["J"], float)

        def dens(Y):
            M = command(J, C, K, *(Y[:, 9 + 3 * k : 12 + 3 * k] for k in range(3)))
            return np.einsum("mi,ij,mj->m", M, J, M)

        return 0.5 * self._quad(dens)

    def _quad(self, density) -> float:
        """``int density(y(t)) dt`` by Gauss-Legendre on every step with the
        integrator's order (4 points for RKMK8, 2 for CF4), at exact partial
        steps, so the quadrature adds no error of a lower order than the curve's."""
        points = 4 if self.trajectory.method == "rk8" else 2
        return float(self.trajectory.quad(density, order=points))

    @property
    def cost(self) -> float:
        """The problem's cost functional, ``1/2 int_0^T |.|_J^2 dt`` (with the 1/2).

        The integrand of the jet problems is the weighted sum of ``|W_k|_J^2``
        (:meth:`cost_integrand`, ``ProblemSpec.cost_weights``); of the
        ``min_command`` problems ``|M|_J^2`` of the feed-forward command
        (:meth:`feedforward_cost`).  By Gauss--Legendre on every step (4 points
        for RKMK8, 2 for CF4) at exact partial steps.
        """
        if self._cost is None:
            if self.spec.commands:
                self._cost = self.feedforward_cost(self.params["C"], self.data["K"])
                return self._cost
            self._cost = 0.5 * self._quad(self.cost_integrand)
        return self._cost

    # -- persistence -------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` atomically (:func:`sasaki.solution_io.write_solution`);
        :func:`load_solution` reads it back.  Returns its path."""
        if self.spec.user is not None:
            raise InputError(f"a solution on the user's group {self.group} cannot be saved "
                             "(its file would not name the group's code); save "
                             "sol.t and sol(sol.t) with numpy")
        return write_solution(path, self, "sasaki.BVPSolution")

    @classmethod
    def load(cls, path: str | Path, system: Any = None, backend: str = "auto") -> BVPSolution:
        """:func:`load_solution`."""
        return load_solution(path, system=system, backend=backend)


def load_solution(path: str | Path, system: Any = None, backend: str = "auto") -> BVPSolution:
    """Load a :class:`BVPSolution` written by :meth:`BVPSolution.save`.

    ``system``: a loaded ``System`` to use for evaluation (default
    ``load_system(meta["system"], backend)``).
    """
    from sasaki.integration import Trajectory

    meta, arrays, system, params = read_solution(path, "sasaki.BVPSolution", "BVP solution",
                                                 system=system, backend=backend)
    bound = system.bind(**params)
    # files written before the RKMK8 solver hold CF4 steps
    traj = Trajectory(bound, arrays["t"], arrays["states"], meta.get("method", "cf4"))
    data = {_RENAMED.get(k[5:], k[5:]): (v if v.ndim else float(v))
            for k, v in arrays.items() if k.startswith("data_")}
    stages = tuple(StageRecord.from_json(r) for r in meta.get("stages", ()))
    return BVPSolution(
        meta["problem"], params, data, traj, meta["iterations"], arrays["residual_history"],
        meta["info"], stages, group=meta.get("group", "SO3"),
    )
