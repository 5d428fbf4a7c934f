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

    [plant]                     # optional: the true plant, each key omitted = the model's
    J = [[...]]                 # kg m^2 about its centre of mass
    m = 102.0                   # kg
    offset = [0.0, 0.0, 0.03]   # m, the true reference-point offset
    C = 0.06                    # s
    K = 0.95

    [disturbance]               # optional: a constant wrench on the plant, body frame
    constant = [0.0, 0.0, 0.1]  # torque (N m)
    force = [1.0, 0.0, 0.0]     # N

The metric is ``I = rigid_body(J, m, offset) + diag(J_a, M_a)``
(:mod:`sasaki.metrics`; the added blocks at the reference point), the plant's
``Ip`` the same of the ``[plant]`` values (:func:`plant_params`).  The nominals
are those SE(3) has closed loops for (:data:`SE3_NOMINALS`).  SO(3) only:
``[[maneuver.waypoints]]`` and a sinusoidal disturbance (``amplitude``,
``frequency``); an SE(3) key on an SO(3) scenario, or the reverse, is an error
that says which group has it.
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
    "amplitude": "the SE(3) closed loops take a constant disturbance wrench: "
                 "disturbance.constant and disturbance.force",
    "frequency": "the SE(3) closed loops take a constant disturbance wrench: "
                 "disturbance.constant and disturbance.force",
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


def build_metric(J: np.ndarray, m: float, offset, J_a, M_a,
                 name: str = "the SE(3) metric rigid_body(J, m, offset) + diag(J_a, M_a)"
                 ) -> np.ndarray:
    """``rigid_body(J, m, offset) + diag(J_a, M_a)`` (:mod:`sasaki.metrics`), checked
    symmetric positive definite (``name`` in the message); shape=[6, 6]."""
    from . import metrics, validation

    I = metrics.rigid_body(J, m, offset)  # noqa: E741
    if J_a is not None:
        I[:3, :3] += J_a
    if M_a is not None:
        I[3:, 3:] += M_a
    return validation.spd(I, 6, name)


def check(values: dict, source: str) -> None:
    """The checks across the keys of an SE(3) scenario: its metric and its plant's are
    positive definite."""
    for table, which in (("vehicle", metric), ("plant", plant_metric)):
        try:
            which(_Values(values))
        except ValueError as e:
            raise ScenarioError(f"{source}: {table}: {e}") from None


class _Values:
    """The fields of a scenario's checked values as attributes (None where absent)."""

    def __init__(self, values: dict):
        self._values = values

    def __getattr__(self, attr: str) -> Any:
        return self._values.get(attr)


def metric(s: Any) -> np.ndarray:
    """The model's metric of an SE(3) scenario ``s``: :func:`build_metric` of its
    ``J``, ``m``, ``body_offset``, ``added_inertia``, ``added_mass``; shape=[6, 6]."""
    return build_metric(s.J, s.m, s.body_offset, s.added_inertia, s.added_mass)


def plant_metric(s: Any) -> np.ndarray:
    """The true plant's metric ``Ip`` of an SE(3) scenario ``s``: :func:`build_metric`
    of ``plant_J``, ``plant_m``, ``plant_offset`` (each None: the model's) with the
    vehicle's added inertia and mass; shape=[6, 6]."""
    def either(attr: str, model: str) -> Any:
        v = getattr(s, attr)
        return getattr(s, model) if v is None else v

    return build_metric(either("plant_J", "J"), either("plant_m", "m"),
                        either("plant_offset", "body_offset"), s.added_inertia, s.added_mass,
                        "the plant's metric rigid_body(plant.J, plant.m, plant.offset) + "
                        "diag(J_a, M_a)")


def plant_params(s: Any, I: np.ndarray) -> dict[str, float]:  # noqa: E741
    """The plant parameters of an SE(3) closed loop (:data:`sasaki.layouts.SE3_PLANT_PARAMS`)
    for scenario ``s`` whose model metric is ``I`` (6, 6): ``Ip`` (:func:`plant_metric`;
    ``I`` itself when ``[plant]`` changes none of J, m, offset) and its inverse by
    entries, ``C_p``, ``K_p`` (``plant.C``, ``plant.K``, else the model's) and the
    wrench ``d = (disturbance.constant, disturbance.force)`` (zero where not given)."""
    same = s.plant_J is None and s.plant_m is None and s.plant_offset is None
    Ip = I if same else plant_metric(s)
    Ipinv = np.linalg.inv(Ip)
    out = {}
    for i in range(6):
        for j in range(i, 6):
            out[f"Ip_{i}{j}"], out[f"Ipinv_{i}{j}"] = float(Ip[i, j]), float(Ipinv[i, j])
    out["C_p"] = s.C if s.plant_C is None else s.plant_C
    out["K_p"] = s.K if s.plant_K is None else s.plant_K
    zero = np.zeros(3)
    d = np.concatenate([zero if s.disturbance is None else s.disturbance,
                        zero if s.disturbance_force is None else s.disturbance_force])
    out.update({f"d_{k}": float(d[k]) for k in range(6)})
    return out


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

