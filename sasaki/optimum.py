"""How far the paper's nominals are from the minimum-command optimum.

Every cost here is ``1/2 int |M|_J^2`` with the scenario's actuator
``C taudot + tau = K M``.  For a nominal it is the feed-forward cost
(:meth:`sasaki.bvp.BVPSolution.feedforward_cost`, the command that flies it
exactly); for the optimum it is the ``min_command`` functional itself.

* :func:`nominal_costs`: the natural quintic in tension, the cubic, and the
  minimum-command optimum from each of their curves and from the flat guess
  (a true lower bound of each nominal's cost: same end data, torques free).
* :func:`open_loop_from_offset`: the best command from the plant's true
  initial state (the scenario's offset, ``tau(0) = tau0``) to the desired final
  state, ``tau(T)`` free (``min_command_mixed``); with ``M_max``, the
  saturated optimum by the direct route (:mod:`sasaki.ocp`).
* :func:`tension_study`: per actuator time constant ``C``, the tensions
  ``(eps1, eps2)`` that bring the natural quintic's feed-forward cost closest
  to the optimum of its class.

``sasaki optimum --out DIR`` runs all three (:func:`run`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .bvp import solve_bvp
from .scenario import Scenario

__all__ = ["nominal_costs", "open_loop_from_offset", "class_optima", "tension_study", "run",
           "STUDY_C"]

#: the actuator time constants of the tension study
STUDY_C = (0.25, 0.5, 0.75, 1.0, 1.5)


def _solve(scenario: Scenario, problem: str, backend: str = "auto", **kw):
    d = scenario.bvp_data()
    return solve_bvp(problem, **{**d, **kw}, backend=backend)


def nominal_costs(scenario: Scenario, backend: str = "auto") -> dict[str, float]:
    """``1/2 int |M|_J^2`` of the nominals and of the optimum, by where it starts.

    Returns ``{"natural_quintic_tension", "cubic",
    "min_command[natural_quintic_tension]", "min_command[cubic]",
    "min_command[flat]", "min_command[flat, 1 segment]", "min_command"}``: the
    nominals (named as in :data:`sasaki.scenario.NOMINALS`), the optimum
    started from each of them and from the flat guess, and the lowest of the
    optima found (on the paper's data the flat guess on one segment finds the
    other homotopy class).
    """
    C, K = scenario.C, scenario.K
    q = _solve(scenario, "natural_quintic_tension", backend, eps1=scenario.eps1,
               eps2=scenario.eps2)
    c = _solve(scenario, "cubic", backend)
    out = {"natural_quintic_tension": q.feedforward_cost(C, K),
           "cubic": c.feedforward_cost(C, K)}
    for name, start, kw in (("natural_quintic_tension", q, {}), ("cubic", c, {}),
                            ("flat", None, {}),
                            ("flat, 1 segment", None, {"segments": 1})):
        sol = _solve(scenario, "min_command", backend, C=C, K=K, initial=start, **kw)
        out[f"min_command[{name}]"] = sol.cost
    out["min_command"] = min(v for k, v in out.items() if k.startswith("min_command["))
    return out


def _offset_start(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The plant's ``R(0), Omega(0)`` (:func:`sasaki.tracking.initial_state`'s offset)."""
    R0 = scenario.R0 @ scenario.offset_rotation
    Om0 = R0.T @ scenario.R0 @ scenario.Omega0 + scenario.offset_Omega
    return R0, Om0


def open_loop_from_offset(scenario: Scenario, M_max: float | None = None,
                          backend: str = "auto") -> dict[str, float]:
    """The minimum of ``1/2 int |M|_J^2`` from the plant's true initial state.

    ``{"variational": cost, "direct": cost, "max_M": max |M|_2}`` without
    saturation (both routes), ``{"direct_saturated": cost, "M_max": M_max}``
    added with ``M_max`` (the direct route only: the variational one has no
    inequality).
    """
    R0, Om0 = _offset_start(scenario)
    C, K = scenario.C, scenario.K
    sol = _solve(scenario, "min_command_mixed", backend, R0=R0, Omega0=Om0, C=C, K=K,
                 tau0=scenario.tau0)
    from .command import command
    from .ocp import solve_min_command

    J = np.asarray(scenario.J, float)
    guess = sol  # the direct route starts from the variational optimum
    args: tuple[Any, ...] = (scenario.T, R0, scenario.RT, Om0, scenario.OmegaT, J, C, K)
    Y = sol(np.linspace(0.0, scenario.T, 401))
    Mn = np.linalg.norm(command(J, C, K, *(Y[:, 9 + 3 * k: 12 + 3 * k] for k in range(3))),
                        axis=1)
    out = {"variational": sol.cost, "max_M": float(Mn.max()),
           "direct": solve_min_command(*args, tau0=scenario.tau0, ends="mixed",
                                       guess=guess).cost}
    if M_max is not None:
        sat = solve_min_command(*args, tau0=scenario.tau0, ends="mixed", guess=guess,
                                M_max=M_max)
        out.update(direct_saturated=sat.cost, M_max=float(M_max))
    return out


#: seconds per solve of the tension grid: a grid point that does not solve in it is
#: left out (``inf``), not waited for
GRID_TIME_LIMIT = 3.0


def _quintic_ff(scenario: Scenario, C: float, eps1: float, eps2: float, backend: str) -> float:
    sol = _solve(scenario, "natural_quintic_tension", backend, eps1=eps1, eps2=eps2,
                 time_limit=GRID_TIME_LIMIT)
    return sol.feedforward_cost(C, scenario.K)


#: the tension grid of the study: eps1 (0 and log-spaced) x eps2 (log-spaced)
EPS1_GRID = (0.0, 0.01, 0.1, 1.0)
EPS2_GRID = tuple(float(e) for e in np.geomspace(0.01, 20.0, 15))


def class_optima(scenario: Scenario, Cs, backend: str = "auto") -> dict[float, float]:
    """The minimum-command optimum in the natural quintic's homotopy class, per ``C``.

    At the scenario's ``C`` it is started from the quintic's curve; every other
    ``C`` is reached by natural continuation in ``C`` (steps of at most 10 %),
    each solve from the previous optimum, so the curve stays in its class
    (Newton from a curve far from the optimum can land in the other class).
    """
    q = _solve(scenario, "natural_quintic_tension", backend, eps1=scenario.eps1,
               eps2=scenario.eps2)
    base = _solve(scenario, "min_command", backend, C=scenario.C, K=scenario.K, initial=q)
    out = {}
    for target in Cs:
        sol, C = base, scenario.C
        n = max(1, math.ceil(abs(math.log(target / C)) / math.log(1.1)))
        for k in range(1, n + 1):
            sol = _solve(scenario, "min_command", backend, C=C * (target / C) ** (k / n),
                         K=scenario.K, initial=sol)
        out[target] = sol.cost
    return out


def tension_study(scenario: Scenario, Cs=STUDY_C, eps1_grid=EPS1_GRID, eps2_grid=EPS2_GRID,
                  backend: str = "auto") -> list[dict]:
    """For each ``C`` and tension on the grid: the natural quintic's feed-forward cost
    over the optimum of its class (:func:`class_optima`; the paper's data have
    another, lower class, :func:`nominal_costs`).

    The search is a grid, not a local optimiser: the feed-forward cost is flat
    over most of it and the quintic's curve can switch class.  A point below the
    optimum (a quintic of the other class) or that does not solve within
    ``GRID_TIME_LIMIT`` is left out and counted.  Each row: ``C``, ``optimum``,
    ``eps1``, ``eps2`` and ``ratio`` of the best point, ``ratio_paper`` (at the
    scenario's tensions), ``left_out`` and ``curve``: ``(eps2, ratio)`` at the best
    ``eps1`` (``inf`` where left out).
    """
    opts = class_optima(scenario, Cs, backend)
    rows = []
    for C in Cs:
        opt, left_out = opts[C], 0

        def ratio(e1, e2, C=C, opt=opt):
            try:
                r = _quintic_ff(scenario, C, e1, e2, backend) / opt
            except Exception:  # noqa: BLE001 - a failed solve is a bad point, not the end
                return math.inf
            return r if r >= 1.0 else math.inf

        table = {(e1, e2): ratio(e1, e2) for e1 in eps1_grid for e2 in eps2_grid}
        left_out = sum(v == math.inf for v in table.values())
        (b1, b2), best = min(table.items(), key=lambda kv: kv[1])
        rows.append({
            "C": C, "optimum": opt, "eps1": b1, "eps2": b2, "ratio": best,
            "ratio_paper": ratio(scenario.eps1, scenario.eps2), "left_out": left_out,
            "curve": [(e2, table[(b1, e2)]) for e2 in eps2_grid],
        })
    return rows


def _open_loop_saturated(scenario: Scenario, backend: str) -> dict:
    """:func:`open_loop_from_offset` with a binding saturation: 0.8 of the unsaturated
    optimum's largest ``|M|_2`` (the scenario's ``M_max`` is far above it)."""
    free = open_loop_from_offset(scenario, None, backend)
    return open_loop_from_offset(scenario, 0.8 * free["max_M"], backend)


def run(scenario: Scenario, out: Path, backend: str = "auto", plots: bool = True) -> dict:
    """All three studies into ``out`` (``optimum.json``, ``tension_ratio.{png,pdf}``)."""
    import json

    from .fileio import write_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {
        "scenario": scenario.name,
        "nominal_costs": nominal_costs(scenario, backend),
        "open_loop_from_offset": _open_loop_saturated(scenario, backend),
        # the module's grids, read now (a caller may narrow them)
        "tension_study": tension_study(scenario, STUDY_C, EPS1_GRID, EPS2_GRID, backend),
    }
    write_text(out / "optimum.json", json.dumps(result, indent=2) + "\n")
    if plots:
        from .plot import tension_figure

        tension_figure(result["tension_study"], out)
    return result
