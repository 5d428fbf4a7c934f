"""One sweep point: every nominal's boundary problem, its tracking run, one table row.

A point never raises: a scenario the axes make impossible, a boundary
problem that does not converge in its time, a closed loop that leaves the
finite range, each is recorded in the row (``status = "failed"``, the error
class and its one-line message) and the sweep goes on.

Columns (:func:`columns`): ``point_id``, the axes, ``status``, ``error``,
``seconds``, then per nominal ``<nominal>.<what>``: ``bvp_status`` (``"ok"``,
the error class, or ``"skipped"``), ``bvp_iterations``, ``bvp_residual``,
``bvp_seconds``, ``cost``, ``sim_seconds``, ``error_estimate``,
``switches`` (saturation switches), ``error``, ``bvp_reused`` (1: the same
boundary problem was solved earlier in this process, see :data:`_MEMO`) and the
tracking summary (:data:`sasaki.tracking.SUMMARY_KEYS`, J-norms; on an SE(3)
base :data:`sasaki.tracking.SE3_SUMMARY_KEYS`, I-norms).  ``cost`` is the
nominal's own functional (``BVPSolution.cost``: the quintic's ``1/2 int (eps1^2
|W0|^2 + eps2^2 |W1|^2 + |W2|^2)``, the cubic's ``1/2 int |W1|^2``).

With ``[sweep] bound = true`` (:attr:`SweepSpec.bound`) a point also records
the least feed-forward cost the actuator allows for its end data, and what each
nominal's feed-forward costs in the same functional, ``1/2 int |M|^2`` (the
J-norm on SO(3), the I-norm on SE(3)) of the command ``M`` that flies the curve
exactly (:meth:`sasaki.bvp.BVPSolution.feedforward_cost`):

``<nominal>.ff_cost`` (float)
    The nominal's feed-forward cost; ``<nominal>.ff_cost / bound.cost >= 1`` is
    its gap to the bound.
``bound.cost`` (float)
    The ``min_command`` boundary problem's cost (:func:`sasaki.experiment.bound`),
    solved from the natural quintic in tension's curve (this point's solve, or
    its own if the quintic is not a nominal) and not tracked: the optimum in the
    quintic's homotopy class, at or below every nominal's ``ff_cost`` whose curve
    is in it.
``bound.bvp_status`` (str), ``bound.bvp_iterations`` (int), ``bound.bvp_residual``
    (float), ``bound.bvp_seconds`` (float), ``bound.error`` (str)
    As a nominal's; a failed bound fails the point (``error = "bound: ..."``).
"""
from __future__ import annotations

import json
import time
import warnings
from collections import OrderedDict
from typing import Any

import numpy as np

from ..scenario import NOMINALS, Scenario
from ..tracking import SE3_SUMMARY_KEYS, SUMMARY_KEYS

__all__ = ["columns", "run_point", "failed_row", "NOMINAL_COLUMNS", "BOUND_COLUMNS"]

#: per-nominal column -> arrow type name ("float", "int", "str")
NOMINAL_COLUMNS: dict[str, str] = {
    "bvp_status": "str", "bvp_iterations": "int", "bvp_residual": "float",
    "bvp_seconds": "float", "cost": "float", "sim_seconds": "float",
    "error_estimate": "float", "switches": "int", "error": "str", "bvp_reused": "int",
    **dict.fromkeys(SUMMARY_KEYS, "float"),
}
#: the ``bound.*`` columns -> arrow type name (``[sweep] bound = true``)
BOUND_COLUMNS: dict[str, str] = {
    "cost": "float", "bvp_status": "str", "bvp_iterations": "int", "bvp_residual": "float",
    "bvp_seconds": "float", "error": "str",
}


def columns(axes: tuple[str, ...], nominals: tuple[str, ...], *, group: str = "SO3",
            bound: bool = False) -> dict[str, str]:
    """Every column of a sweep's table -> its type name, in order; an axis is
    ``"float"`` (a number) or ``"str"`` (any other value, as JSON).  ``group`` is the
    base's (its summary keys), ``bound`` adds ``<nominal>.ff_cost`` and ``bound.*``."""
    keys = SE3_SUMMARY_KEYS if group == "SE3" else SUMMARY_KEYS
    per = {k: t for k, t in NOMINAL_COLUMNS.items() if k not in SUMMARY_KEYS}
    per.update(dict.fromkeys(keys, "float"))
    if bound:
        per["ff_cost"] = "float"
    out = {"point_id": "int", **{a: "axis" for a in axes},
           "status": "str", "error": "str", "seconds": "float"}
    for n in nominals:
        out.update({f"{n}.{k}": t for k, t in per.items()})
    if bound:
        out.update({f"bound.{k}": t for k, t in BOUND_COLUMNS.items()})
    return out


def one_line(e: BaseException) -> str:
    """``"Class: first line of the message"``."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0] if text else ''}"


def _axis_value(v: Any) -> Any:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else json.dumps(v)


def run_point(spec, i: int, backend: str = "auto", point: dict | None = None) -> dict[str, Any]:
    """The row of point ``i`` of ``spec`` (a :class:`~.spec.SweepSpec`); ``point`` is
    its axes (default ``spec.points[i]``: a task carries only its own points).

    The point's budget is ``spec.time_limit`` seconds, for all of its work:
    each boundary solve and each tracking run gets what is left of it
    (``solve_bvp(time_limit=)``, ``simulate(time_limit=)``, checked inside the
    C run), and a nominal whose turn comes after the budget is spent is a
    failure (``TimeoutError``).
    """
    from .spec import apply_point

    t0 = time.perf_counter()
    point = spec.points[i] if point is None else point
    row: dict[str, Any] = {"point_id": i, **{a: _axis_value(v) for a, v in point.items()},
                           "status": "ok", "error": None}
    try:
        scenario = apply_point(spec.base, point)
    except Exception as e:  # an impossible combination of axes is a row, not the end
        return failed_row(spec, i, point, one_line(e), time.perf_counter() - t0)
    solutions: dict = {}
    for n in spec.nominals:
        left = spec.time_limit - (time.perf_counter() - t0)
        row.update(_nominal(scenario, n, solutions, left, backend, ff=spec.bound))
        if row[f"{n}.error"] is not None and row["error"] is None:
            row.update(status="failed", error=f"{n}: {row[f'{n}.error']}")
    if spec.bound:
        row.update(_bound(scenario, solutions, spec.time_limit - (time.perf_counter() - t0),
                          backend))
        if row["bound.error"] is not None and row["error"] is None:
            row.update(status="failed", error=f"bound: {row['bound.error']}")
    row["seconds"] = time.perf_counter() - t0
    return row


def failed_row(spec, i: int, point: dict, error: str, seconds: float | None = None) -> dict:
    """The row of point ``i`` (axes ``point``) that failed before any nominal ran:
    ``status = "failed"``, ``error``, every nominal ``"skipped"``; ``seconds``
    ``None`` when it was not measured (a point whose worker died)."""
    row: dict[str, Any] = {"point_id": i, **{a: _axis_value(v) for a, v in point.items()},
                           "status": "failed", "error": error, "seconds": seconds}
    for n in spec.nominals:
        row[f"{n}.bvp_status"] = "skipped"
    if spec.bound:
        row["bound.bvp_status"] = "skipped"
    return row


#: solved boundary problems of this process by their data: points that differ only
#: in the plant, the controller or the output (a robustness study) share their
#: nominals, and a solve is deterministic, so the solution is the one a new solve
#: would give.  Successes only: a failure may have been a spent budget.
_MEMO: OrderedDict = OrderedDict()
_MEMO_SIZE = 64


def _memo_key(problem: str, data: dict, backend: str, start: tuple | None) -> tuple:
    """The problem, backend, every datum's bytes and the key of the initial curve's solve."""
    return problem, backend, _datum(data), start


def _datum(v: Any) -> Any:
    """A hashable, exact form of a solve's datum: a number or array as its float64
    bytes and shape, a string as itself, a dict (a spline's knot velocities) item by item."""
    if v is None or isinstance(v, str):
        return v
    if isinstance(v, dict):
        return tuple((k, _datum(x)) for k, x in sorted(v.items()))
    a = np.asarray(v, dtype=float)
    return a.tobytes(), a.shape


def _remember(key: tuple, sol) -> None:
    _MEMO[key] = sol
    while len(_MEMO) > _MEMO_SIZE:
        _MEMO.popitem(last=False)


def _data(scenario: Scenario, n: str) -> dict:
    """What ``n``'s solve depends on: its boundary data, or its spline's knots."""
    return scenario.bvp_data(n) if scenario.waypoints is None else scenario.spline_data(n)


def _nominal(scenario: Scenario, n: str, solutions: dict, left: float,
             backend: str, ff: bool = False) -> dict[str, Any]:
    """The ``<n>.*`` columns: plan ``n``'s nominal in ``left`` seconds
    (:func:`sasaki.experiment.plan`: a boundary problem, or a spline through the
    waypoints), then simulate its tracking (:func:`sasaki.experiment.track`);
    ``solutions`` collects the solutions (min_command starts from the quintic's
    curve, this point's if it has one); ``ff``: also ``<n>.ff_cost``."""
    from ..experiment import plan, track

    out: dict[str, Any] = {f"{n}.error": None, f"{n}.bvp_reused": 0}
    t = began = time.perf_counter()
    try:
        if left <= 0:
            raise TimeoutError("the point's time budget was spent before this nominal")
        q = "natural_quintic_tension"
        initial = solutions.get(q) if n == "min_command" else None
        # the quintic's solution is a function of its data, so they key the initial curve
        start = None if n != "min_command" else _memo_key(
            NOMINALS[q][0], _data(scenario, q), backend, None)
        key = _memo_key(NOMINALS[n][0], _data(scenario, n), backend, start)
        sol = _MEMO.get(key)
        out[f"{n}.bvp_reused"] = int(sol is not None)
        if sol is None:
            sol = plan(scenario, n, backend, time_limit=left, initial=initial)
            _remember(key, sol)
    except Exception as e:
        out.update({f"{n}.bvp_status": type(e).__name__, f"{n}.error": one_line(e),
                    f"{n}.bvp_seconds": time.perf_counter() - t})
        return out
    solutions[n] = sol
    out.update({f"{n}.bvp_status": "ok", f"{n}.bvp_iterations": sol.iterations,
                f"{n}.bvp_residual": sol.residual_history[-1], f"{n}.cost": float(sol.cost),
                f"{n}.bvp_seconds": time.perf_counter() - t})
    if ff:
        out[f"{n}.ff_cost"] = float(sol.feedforward_cost(scenario.C, scenario.K))
    t = time.perf_counter()
    try:
        with warnings.catch_warnings():  # the error estimate is recorded instead
            warnings.simplefilter("ignore")
            res = track(scenario, n, sol, backend,
                        time_limit=max(left - (time.perf_counter() - began), 1e-9))
    except Exception as e:
        out.update({f"{n}.error": one_line(e), f"{n}.sim_seconds": time.perf_counter() - t})
        return out
    out.update({f"{n}.{k}": v for k, v in res.summary().items()})
    out.update({f"{n}.sim_seconds": time.perf_counter() - t,
                f"{n}.error_estimate": res.error_estimate, f"{n}.switches": len(res.switches)})
    return out


def _bound(scenario: Scenario, solutions: dict, left: float, backend: str) -> dict[str, Any]:
    """The ``bound.*`` columns: the minimum-command problem solved in ``left`` seconds
    from the natural quintic's curve (``solutions``' if this point solved it), not
    tracked (:func:`sasaki.experiment.bound`)."""
    from ..experiment import bound

    q = "natural_quintic_tension"
    t = time.perf_counter()
    try:
        if left <= 0:
            raise TimeoutError("the point's time budget was spent before the bound")
        # the key of min_command as a nominal (_nominal): the same solve, shared
        start = _memo_key(NOMINALS[q][0], _data(scenario, q), backend, None)
        key = _memo_key("min_command", scenario.bvp_data("min_command"), backend, start)
        sol = _MEMO.get(key)
        if sol is None:
            sol = bound(scenario, backend, time_limit=left, initial=solutions.get(q))
            _remember(key, sol)
    except Exception as e:
        return {"bound.bvp_status": type(e).__name__, "bound.error": one_line(e),
                "bound.bvp_seconds": time.perf_counter() - t}
    return {"bound.cost": float(sol.cost), "bound.bvp_status": "ok",
            "bound.bvp_iterations": sol.iterations, "bound.bvp_residual":
            sol.residual_history[-1], "bound.bvp_seconds": time.perf_counter() - t,
            "bound.error": None}
