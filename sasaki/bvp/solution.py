"""The solution object of :func:`sasaki.solve_bvp`, with ``.npz`` save/load."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..fileio import write_via
from .problems import get_problem
from .stages import StageRecord

__all__ = ["BVPSolution", "load_solution"]

_FORMAT = 1


class BVPSolution:
    """A converged boundary-value solution.

    ``sol(t)``: the state at ``t`` (scalar -> ``(n,)``, array -> ``(..., n)``)
    in the layout of ``load_system(sol.system_name)``, exact to the
    integration accuracy of the fixed-step method used by the solve (RKMK8 by
    default, or CF4; partial steps, see :class:`sasaki.integration.Trajectory`).
    ``sol.y0`` is the initial state, ``sol.cost`` the cost functional of the
    problem (:mod:`sasaki.bvp.problems`) by Gauss--Legendre on every step (8
    points for RKMK8, 4 for CF4),
    ``sol.iterations`` the total Newton iterations (over all continuation
    stages), ``sol.residual_history`` the inf-norm residuals, ``sol.info``
    details (segments, steps, integration-error estimate), ``sol.stages``
    the steps of the rescue ladder that ran (:class:`sasaki.bvp.stages.StageRecord`;
    empty for files saved before they were recorded).
    """

    def __init__(self, problem, params, data, trajectory, iterations, residual_history, info,
                 stages=()):
        self.problem = problem
        self.spec = get_problem(problem)
        self.system_name = self.spec.system
        self.params = dict(params)  # J (3,3), scalars
        self.data = dict(data)  # T, R0, R1, Omega0, Omega1, W1_0, W1_T
        self.trajectory = trajectory
        self.iterations = int(iterations)
        self.residual_history = [float(r) for r in residual_history]
        self.info = dict(info)
        self.stages: tuple[StageRecord, ...] = tuple(stages)
        self._cost = None

    def __repr__(self):
        return (
            f"<BVPSolution {self.problem} T={self.T:g} cost={self.cost:.6g} "
            f"iterations={self.iterations} residual={self.residual:.2e}>"
        )

    @property
    def T(self):
        return float(self.data["T"])

    @property
    def t(self):
        return self.trajectory.t

    @property
    def residual(self):
        return self.residual_history[-1] if self.residual_history else float("nan")

    @property
    def y0(self):
        return self.trajectory.y0

    @property
    def y1(self):
        return self.trajectory.y1

    def __call__(self, t):
        return self.trajectory(t)

    def field(self, name, t):
        return self.trajectory.field(name, t)

    def R(self, t):
        return self.trajectory.R(t)

    def cost_integrand(self, Y):
        """The integrand (without the 1/2) at states ``Y (m, n)``."""
        J = np.asarray(self.params["J"], float)
        w = self.spec.cost_weights(self.params)
        out = np.zeros(Y.shape[0])
        for k, wk in enumerate(w):
            if wk:
                W = Y[:, 9 + 3 * k : 12 + 3 * k]
                out += wk * np.einsum("mi,ij,mj->m", W, J, W)
        return out

    def feedforward_cost(self, C: float, K: float) -> float:
        """``1/2 int |M_ff|_J^2``: the command that flies this curve exactly with the
        actuator ``C taudot + tau = K M`` (:func:`sasaki.command.command`), by the
        same Gauss-Legendre quadrature as :attr:`cost`.  Any problem's curve (its
        ``W0, W1, W2``)."""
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
    def cost(self):
        if self._cost is None:
            if self.system_name == "min_command":
                self._cost = self.feedforward_cost(self.params["C"], self.data["K"])
                return self._cost
            self._cost = 0.5 * self._quad(self.cost_integrand)
        return self._cost

    # -- persistence -------------------------------------------------------------
    def save(self, path):
        """Write an ``.npz`` atomically (:mod:`sasaki.fileio`); returns its path."""
        import sasaki

        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        meta = {
            "format": _FORMAT,
            "kind": "sasaki.BVPSolution",
            "problem": self.problem,
            "system": self.system_name,
            "scalars": {k: float(v) for k, v in self.params.items() if k != "J"},
            "iterations": self.iterations,
            "method": self.trajectory.method,
            "info": _jsonable(self.info),
            "stages": [r.to_json() for r in self.stages],
            "versions": {"sasaki": sasaki.__version__, "numpy": np.__version__},
            "backend": getattr(self.trajectory.system, "backend", None),
        }
        arrays = {
            "t": self.trajectory.t,
            "states": self.trajectory.states,
            "residual_history": np.asarray(self.residual_history, float),
            "J": np.asarray(self.params["J"], float),
        }
        for k, v in self.data.items():
            if v is not None:
                arrays["data_" + k] = np.asarray(v, float)
        return write_via(path, lambda tmp: np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays))

    @classmethod
    def load(cls, path, system=None, backend="auto"):
        return load_solution(path, system=system, backend=backend)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def read_npz(path, kind: str, what: str, fmt: int = _FORMAT, system=None,
             backend: str = "auto") -> tuple[dict, dict, object, dict]:
    """``(meta, arrays, system, params)`` of a solution file of ``kind`` (``what`` names it
    in errors), checked before anything is built: its metadata, kind and format.
    ``system`` defaults to ``load_system(meta["system"], backend)``."""
    with np.load(path, allow_pickle=False) as z:
        if "meta" not in z:
            raise ValueError(f"{path}: not a sasaki {what} (no metadata)")
        meta = json.loads(str(z["meta"]))
        if meta.get("kind") != kind:
            raise ValueError(f"{path}: not a sasaki {what} (kind {meta.get('kind')!r})")
        if meta.get("format", 0) > fmt:
            raise ValueError(f"{path}: format {meta['format']} is newer than this sasaki")
        arrays = {k: z[k] for k in z.files}
    if system is None:
        from sasaki.dynamics import load_system

        system = load_system(meta["system"], backend=backend)
    return meta, arrays, system, {"J": arrays["J"], **meta["scalars"]}


def load_solution(path, system=None, backend="auto"):
    """Load a :class:`BVPSolution` written by :meth:`BVPSolution.save`.

    ``system``: a loaded ``System`` to use for evaluation (default
    ``load_system(meta["system"], backend)``).
    """
    from sasaki.integration import Trajectory

    meta, arrays, system, params = read_npz(path, "sasaki.BVPSolution", "BVP solution",
                                            system=system, backend=backend)
    bound = system.bind(**params)
    # files written before the RKMK8 solver hold CF4 steps
    traj = Trajectory(bound, arrays["t"], arrays["states"], meta.get("method", "cf4"))
    data = {k[5:]: (v if v.ndim else float(v)) for k, v in arrays.items() if k.startswith("data_")}
    info = dict(meta.get("info", {}))
    info["versions_saved"] = meta.get("versions")
    stages = tuple(StageRecord.from_json(r) for r in meta.get("stages", ()))
    return BVPSolution(
        meta["problem"], params, data, traj, meta["iterations"], arrays["residual_history"], info,
        stages,
    )
