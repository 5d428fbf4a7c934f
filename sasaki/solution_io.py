"""The one writer and reader of solution files (``.npz``): two-point and spline solutions.

A file holds one JSON metadata record (``meta``) and arrays.  The metadata is
the same for every kind of solution: ``format``, ``kind``
(``"sasaki.BVPSolution"``, ``"sasaki.SplineSolution"``), ``problem``,
``system``, ``group`` (``"SO3"``, ``"SE3"``, ``"SE2"``; files without it are
SO(3)'s), ``metric`` (the name of the metric array: ``"J"``, or ``"I"`` on the
other groups), ``scalars`` (the parameters beside the metric), ``iterations``,
``method`` (the integrator of the trajectory's partial steps), ``info``,
``stages`` (the ladder steps or spline routes that ran), ``versions``
(sasaki, numpy) and ``backend``.  The arrays: ``t``, ``states``,
``residual_history``, ``J``, the boundary data as ``data_<name>``, and what
the kind adds (a spline's knots, waypoints and segment states).  Written
atomically (:func:`sasaki.fileio.write_via`).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .fileio import write_via

__all__ = ["FORMAT", "write_solution", "read_solution"]

#: the newest file format this sasaki writes and reads
FORMAT = 1


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def write_solution(path: str | Path, sol: Any, kind: str,
                   extra: dict[str, np.ndarray] | None = None) -> Path:
    """Write ``sol`` (a :class:`sasaki.BVPSolution` or a subclass) to ``path``.

    Parameters
    ----------
    path : str or Path
        The file; ``.npz`` is appended unless it is the suffix.
    sol : BVPSolution
        Its ``problem``, ``system_name``, ``params``, ``data``, ``trajectory``,
        ``iterations``, ``residual_history``, ``info`` and ``stages`` are written.
    kind : str
        The metadata's ``kind``, which the reader checks.
    extra : dict of str to ndarray, optional
        The arrays the kind adds.

    Returns
    -------
    Path
        The path written.
    """
    import sasaki

    group = getattr(sol, "group", "SO3")
    metric = "J" if group == "SO3" else "I"
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    meta = {
        "format": FORMAT,
        "kind": kind,
        "problem": sol.problem,
        "system": sol.system_name,
        "group": group,
        "metric": metric,
        "scalars": {k: float(v) for k, v in sol.params.items() if k != metric},
        "iterations": sol.iterations,
        "method": sol.trajectory.method,
        "info": _jsonable(sol.info),
        "stages": [r.to_json() for r in sol.stages],
        "versions": {"sasaki": sasaki.__version__, "numpy": np.__version__},
        "backend": getattr(sol.trajectory.system, "backend", None),
    }
    arrays = {
        "t": sol.trajectory.t,
        "states": sol.trajectory.states,
        "residual_history": np.asarray(sol.residual_history, float),
        metric: np.asarray(sol.params[metric], float),
    }
    for k, v in sol.data.items():
        if v is not None:
            arrays["data_" + k] = np.asarray(v, float)
    arrays.update(extra or {})
    return write_via(path, lambda tmp: np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays))


def read_solution(path: str | Path, kind: str, what: str, system: Any = None,
                  backend: str = "auto") -> tuple[dict, dict, Any, dict]:
    """The parts of a solution file of ``kind``, checked before anything is built.

    Parameters
    ----------
    path : str or Path
    kind : str
        The ``kind`` the metadata must have.
    what : str
        The kind in words, for the errors.
    system : System, optional
        Default ``load_system(meta["system"], backend)``.
    backend : str

    Returns
    -------
    meta : dict
        The metadata; ``info["versions_saved"]`` the versions that wrote it.
    arrays : dict of str to ndarray
    system : System
    params : dict
        The metric (``J``, or ``I`` on SE(3) and SE(2)) and the scalars.

    Raises
    ------
    sasaki.errors.InputError
        Not a sasaki solution of ``kind``, or of a newer format.
    """
    with np.load(path, allow_pickle=False) as z:
        if "meta" not in z:
            raise InputError(f"{path}: not a sasaki {what} (no metadata)")
        meta = json.loads(str(z["meta"]))
        if meta.get("kind") != kind:
            raise InputError(f"{path}: not a sasaki {what} (kind {meta.get('kind')!r})")
        if meta.get("format", 0) > FORMAT:
            raise InputError(f"{path}: format {meta['format']} is newer than this sasaki")
        arrays = {k: z[k] for k in z.files}
    if system is None:
        from .dynamics import load_system

        system = load_system(meta["system"], backend=backend)
    meta["info"] = dict(meta.get("info", {}), versions_saved=meta.get("versions"))
    metric = meta.get("metric", "J")
    return meta, arrays, system, {metric: arrays[metric], **meta["scalars"]}
