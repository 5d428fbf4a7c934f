"""The SE(3) part of the scenario schema: ``[vehicle] group = "SE3"``.

A scenario on SE(3) tracks a pose (attitude and position) with a fully
actuated rigid body whose first-order actuators give a wrench (torque and
force): the closed loops ``se3_tracking_<nominal>`` of :mod:`sasaki.layouts`.
Its file has the tables of an SO(3) scenario, with these keys besides::

    [vehicle]
    group = "SE3"
    J = [[...], [...], [...]]   # kg m^2 about the centre of mass
    m = 100.0                   # kg
    offset = [0.0, 0.0, 0.02]   # optional: the reference point at c from the centre of mass (m)
    added_inertia = [[...]]     # optional: J_a (kg m^2), a body in a fluid
    added_mass = [[...]]        # optional: M_a (kg)

    [maneuver]                  # besides T, R0, RT, Omega0, OmegaT
    p0 = [0.0, 0.0, 0.0]        # m, the reference point's position at 0 and T
    pT = [1.0, 0.0, 0.0]
    V0 = [0.0, 0.0, 0.0]        # m/s, body frame
    VT = [0.0, 0.0, 0.0]

    [controller]                # besides k_R, k_Omega, k_tau
    k_p = 3.0                   # position gain (N/m)
    k_v = 2.0                   # velocity gain (N s/m)

    [initial_offset]            # besides axis, angle_deg, Omega, tau
    position = [0.1, 0.0, 0.0]  # m, body frame of the nominal's start
    V = [0.0, 0.0, 0.0]         # m/s
    force = [0.0, 0.0, 0.0]     # N

The metric is ``I = rigid_body(J, m, offset) + diag(J_a, M_a)``
(:mod:`sasaki.metrics`; the added blocks at the reference point).  The
nominals are those SE(3) has closed loops for (:data:`SE3_NOMINALS`).  SO(3)
only: ``[[maneuver.waypoints]]`` and the model-error tables ``[plant]``,
``[disturbance]`` (the SE(3) loops have no model-error variant); an SE(3) key
on an SO(3) scenario, or the reverse, is an error that says which group has it.
"""
from __future__ import annotations

import copy
from typing import Any

import numpy as np

from .errors import ScenarioError
from .scenario_schema import SCHEMA, SE3_SCHEMA

GROUPS = ("SO3", "SE3")
SCHEMAS = {"SO3": SCHEMA, "SE3": SE3_SCHEMA}
_WHY_SO3_ONLY = {
    "plant": "the SE(3) closed loops have no model-error variant",
    "disturbance": "the SE(3) closed loops have no model-error variant",
    "waypoints": "the SE(3) nominals are two-point boundary problems",
}


def group_of(doc: dict, source: str) -> tuple[str, dict]:
    """The group of a scenario's tables (``vehicle.group``, default ``"SO3"``) and
    the tables to read: an SO(3) scenario's without its ``group`` key."""
    vehicle = doc.get("vehicle") if isinstance(doc, dict) else None
    if not isinstance(vehicle, dict) or "group" not in vehicle:
        return "SO3", doc
    g = vehicle["group"]
    if not (isinstance(g, str) and g in GROUPS):
        raise ScenarioError(f"{source}: vehicle.group must be one of {list(GROUPS)}, got {g!r}")
    if g == "SE3":
        return g, doc
    doc = copy.copy(doc)
    doc["vehicle"] = {k: v for k, v in vehicle.items() if k != "group"}
    return g, doc


def unknown_message(source: str, group: str, table: str, unknown: list) -> str:
    """The error for keys of ``[table]`` that ``group``'s schema does not have: it
    names the other group whose key one is."""
    where = f"[{table}]" if table else "the top level"
    keys = sorted(SCHEMAS[group].get(table, {})) if table else sorted(SCHEMAS[group])
    other = "SE3" if group == "SO3" else "SO3"
    theirs = SCHEMAS[other].get(table, {}) if table else SCHEMAS[other]
    hint = ""
    for k in unknown:
        if k in theirs or k == "waypoints":
            what = f"[{k}]" if not table else f"{table}.{k}"
            why = _WHY_SO3_ONLY.get(k, f'set vehicle.group = "{other}"' if other == "SE3"
                                    else 'remove vehicle.group = "SE3"')
            hint = f"; {what} is {other.replace('3', '(3)')}-only ({why})"
            break
    return f"{source}: unknown key(s) {sorted(unknown)} in {where} of an {group} scenario; " \
           f"expected {keys}{hint}"


def metric(J: np.ndarray, m: float, offset, J_a, M_a) -> np.ndarray:
    """``rigid_body(J, m, offset) + diag(J_a, M_a)`` (:mod:`sasaki.metrics`), checked
    symmetric positive definite; shape=[6, 6]."""
    from . import metrics, validation

    I = metrics.rigid_body(J, m, offset)  # noqa: E741
    if J_a is not None:
        I[:3, :3] += J_a
    if M_a is not None:
        I[3:, 3:] += M_a
    return validation.spd(I, 6, "the SE(3) metric rigid_body(J, m, offset) + diag(J_a, M_a)")


def check(values: dict, source: str) -> None:
    """The checks across the keys of an SE(3) scenario: its metric is positive definite."""
    try:
        metric(values["J"], values["m"], values.get("body_offset"),
               values.get("added_inertia"), values.get("added_mass"))
    except ValueError as e:
        raise ScenarioError(f"{source}: vehicle: {e}") from None


def pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The 4x4 homogeneous matrix of attitude ``R`` and position ``p``."""
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    return g


def offset_pose(s: Any) -> np.ndarray:
    """``g_d(0)^-1 g(0)``, the initial offset pose of an SE(3) scenario ``s``
    (its rotation ``s.offset_rotation``, its position ``offset_position``)."""
    return pose(s.offset_rotation, s.offset_position)


def bvp_data(s: Any) -> dict[str, Any]:
    """``solve_bvp`` keywords of an SE(3) scenario (the tensions added by the caller):
    poses (4, 4), twists (6,), ``metric`` (6, 6), ``group="SE3"``."""
    return {"T": s.T, "R0": pose(s.R0, s.p0), "RT": pose(s.RT, s.pT),
            "Omega0": np.concatenate([s.Omega0, s.V0]),
            "OmegaT": np.concatenate([s.OmegaT, s.VT]), "metric": s.metric, "group": "SE3"}

