"""The scenario file's schema: its tables and keys, and the conversion of one value.

:data:`SCHEMA` names, for every key of a TOML scenario, the
:class:`sasaki.scenario.Scenario` field it fills, its kind and its help
line; :func:`_check` validates and converts one value of a kind (numbers
through :mod:`sasaki.validation`, rotations in the forms of
``_ROTATION_FORMS``), raising :class:`sasaki.errors.ScenarioError` with
the key named.  :mod:`sasaki.scenario` builds a scenario from them; its
public names (``NOMINALS``, ``SPLINES``, ``RENAMED_NOMINALS``, ``FIELDS``,
``SCHEMA``, :func:`nominal_name`) are re-exported there.

A nominal is named by its problem of :mod:`sasaki.bvp.problems`: the paper's
quintic is ``natural_quintic_tension`` (W1 free at the ends, W2 = 0 there).
``quintic_tension`` is the *clamped* problem (W1 given) of ``solve_bvp``,
and the name of the generated *system* both problems integrate
(``quintic_tension``, ``tracking_quintic_tension``): as a nominal it is the
old name of ``natural_quintic_tension`` (:data:`RENAMED_NOMINALS`),
accepted for one release with a :class:`sasaki.errors.SasakiDeprecationWarning`.
"""
from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from . import so3, validation
from .errors import SasakiDeprecationWarning, ScenarioError

#: nominal trajectory name (its BVP problem's) -> (BVP problem of
#: :func:`sasaki.solve_bvp`, tracking system of :mod:`sasaki.layouts`)
NOMINALS: dict[str, tuple[str, str]] = {
    # the tracking system is named after the generated system, shared with the clamped problem
    "natural_quintic_tension": ("natural_quintic_tension", "tracking_quintic_tension"),
    "cubic": ("cubic", "tracking_cubic"),
    # the minimum-command trajectory for the scenario's actuator, torques free at the ends
    "min_command": ("min_command", "tracking_min_command"),
}

#: the nominals on SE(3) (``vehicle.group = "SE3"``): those with a closed loop
#: ``se3_tracking_<system>`` (:data:`sasaki.layouts.GROUP_NOMINAL_OF`) -> (BVP
#: problem, closed loop)
SE3_NOMINALS: dict[str, tuple[str, str]] = {
    "natural_quintic_tension": ("natural_quintic_tension", "se3_tracking_quintic_tension"),
    "cubic": ("cubic", "se3_tracking_cubic"),
    "min_command": ("min_command", "se3_tracking_min_command"),
}

#: nominal -> spline problem of :func:`sasaki.solve_spline` (a scenario with
#: ``[[maneuver.waypoints]]``); the same functional as its two-point problem
SPLINES: dict[str, str] = {"natural_quintic_tension": "natural_quintic_tension", "cubic": "cubic"}

#: a nominal's old name -> its name now (accepted for one release: :func:`nominal_name`)
RENAMED_NOMINALS: dict[str, str] = {"quintic_tension": "natural_quintic_tension"}


def nominal_name(name: Any, where: str = "nominal") -> Any:
    """``name``, or the new name of an old nominal name with a deprecation warning.

    Parameters
    ----------
    name : object
        A nominal's name as given (anything else is returned as it is, for
        the caller's own check).
    where : str
        What gave it (``"--nominal"``, ``"sweep.nominals"``), for the message.

    Returns
    -------
    object
        ``RENAMED_NOMINALS[name]`` for an old name, else ``name``.

    Warns
    -----
    SasakiDeprecationWarning
        ``name`` is an old name; the message names the new one.
    """
    new = RENAMED_NOMINALS.get(name) if isinstance(name, str) else None
    if new is None:
        return name
    warnings.warn(
        f"{where}: the nominal {name!r} is now called {new!r} (the natural quintic in "
        f"tension; solve_bvp's {name!r} is the clamped one); write {new!r}, the old name "
        "goes in the next release", SasakiDeprecationWarning, stacklevel=3)
    return new


_ROTATION_FORMS = ('rotation vector (rad), 3x3 rotation matrix, '
                   '{ quaternion = [..], order = "wxyz" | "xyzw" } or { rotvec_deg = [..] }')
# table -> key -> (Scenario field, kind, help)
SCHEMA: dict[str, dict[str, tuple[str, str, str]]] = {
    "": {
        "name": ("name", "str", "short identifier"),
        "description": ("description", "str", "one line"),
    },
    "vehicle": {"J": ("J", "spd", "inertia (kg m^2), symmetric positive definite 3x3")},
    "actuator": {
        "C": ("C", "pos", "time constant in C taudot + tau = K M (s), > 0"),
        "K": ("K", "pos", "gain in C taudot + tau = K M, > 0"),
        "M_max": ("M_max", "pos_or_none", "bound on |M|_2 (radial saturation), > 0; omit for none"),
    },
    "controller": {
        "k_R": ("k_R", "pos", "attitude gain, > 0"),
        "k_Omega": ("k_Omega", "pos", "angular-velocity gain, > 0"),
        "k_tau": ("k_tau", "pos", "torque-error decay rate (1/s), > 0"),
    },
    "maneuver": {
        "T": ("T", "pos", "horizon (s), > 0"),
        "R0": ("R0", "rot", f"R_d(0): {_ROTATION_FORMS}"),
        "RT": ("RT", "rot", f"R_d(T): {_ROTATION_FORMS}"),
        "Omega0": ("Omega0", "vec", "Omega_d(0), body frame (rad/s)"),
        "OmegaT": ("OmegaT", "vec", "Omega_d(T), body frame (rad/s)"),
    },
    "nominal": {
        "trajectories": ("nominals", "nominals", f"list, a subset of {sorted(NOMINALS)}"),
        "eps1": ("eps1", "nonneg", "tension on |Rdot| of the quintic in tension, >= 0"),
        "eps2": ("eps2", "nonneg", "tension on |nabla Rdot| of the quintic in tension, >= 0"),
    },
    "initial_offset": {
        "axis": ("offset_axis", "nonzero_vec", "body-frame axis of R_d(0)^T R(0), nonzero"),
        "angle_deg": ("offset_angle_deg", "real", "angle of R_d(0)^T R(0) about axis (deg)"),
        "Omega": ("offset_Omega", "vec", "Omega(0) - R(0)^T R_d(0) Omega_d(0) (rad/s)"),
        "tau": ("tau0", "vec", "tau(0) (N m)"),
    },
    "output": {
        "samples": ("samples", "int_ge2", "uniform output samples on [0, T], >= 2"),
        "steps_per_sample": ("steps_per_sample", "int_ge1", "CF4 steps between samples, >= 1"),
    },
    # optional tables (printed only when given): the true plant and its disturbance
    "plant": {
        "J": ("plant_J", "spd", "the plant's true inertia (kg m^2), SPD; omitted: vehicle.J"),
        "C": ("plant_C", "pos", "the plant's true actuator time constant (s); omitted: "
                                "actuator.C"),
        "K": ("plant_K", "pos", "the plant's true actuator gain; omitted: actuator.K"),
    },
    "disturbance": {
        "constant": ("disturbance", "vec", "constant torque on the plant, body frame (N m)"),
        "amplitude": ("disturbance_amplitude", "vec",
                      "amplitude a of a torque a sin(2 pi f t), body frame (N m)"),
        "frequency": ("disturbance_frequency", "pos", "its frequency f (Hz), > 0"),
    },
}
_S = SCHEMA
#: the schema of an SE(3) scenario (``vehicle.group = "SE3"``, :mod:`sasaki.scenario_se3`):
#: table -> key -> (Scenario field, kind, help), in the order of a printed file
SE3_SCHEMA: dict[str, dict[str, tuple[str, str, str]]] = {
    "": _S[""],
    "vehicle": {
        "group": ("group", "group", 'the configuration group, "SE3" (omitted: "SO3")'),
        "J": ("J", "spd", "inertia about the centre of mass (kg m^2), SPD 3x3"),
        "m": ("m", "pos", "mass (kg), > 0"),
        "offset": ("body_offset", "vec", "the reference point at c from the centre of "
                                         "mass, body frame (m); omitted: the centre of mass"),
        "added_inertia": ("added_inertia", "sym3",
                          "added inertia J_a of a fluid (kg m^2), symmetric; omitted: none"),
        "added_mass": ("added_mass", "sym3",
                       "added mass M_a of a fluid (kg), symmetric; omitted: none"),
    },
    "actuator": {
        "C": ("C", "pos", "time constant in C wdot + w = K M (s), > 0"),
        "K": ("K", "pos", "gain in C wdot + w = K M, > 0"),
        "M_max": ("M_max", "pos_or_none",
                  "bound on |M|_2 of the six entries (radial saturation), > 0; omit for none"),
    },
    "controller": {
        "k_R": _S["controller"]["k_R"],
        "k_Omega": _S["controller"]["k_Omega"],
        "k_p": ("k_p", "pos", "position gain (N/m), > 0"),
        "k_v": ("k_v", "pos", "velocity gain (N s/m), > 0"),
        "k_tau": ("k_tau", "pos", "wrench-error decay rate (1/s), > 0"),
    },
    "maneuver": {
        **{k: _S["maneuver"][k] for k in ("T", "R0", "RT")},
        "p0": ("p0", "vec", "p_d(0), the reference point's position (m)"),
        "pT": ("pT", "vec", "p_d(T) (m)"),
        **{k: _S["maneuver"][k] for k in ("Omega0", "OmegaT")},
        "V0": ("V0", "vec", "V_d(0), body frame (m/s)"),
        "VT": ("VT", "vec", "V_d(T), body frame (m/s)"),
    },
    "nominal": {
        "trajectories": ("nominals", "se3_nominals", f"list, a subset of {sorted(SE3_NOMINALS)}"),
        "eps1": _S["nominal"]["eps1"],
        "eps2": _S["nominal"]["eps2"],
    },
    "initial_offset": {
        **{k: _S["initial_offset"][k] for k in ("axis", "angle_deg")},
        "position": ("offset_position", "vec",
                     "position of g_d(0)^-1 g(0), body frame of the nominal (m)"),
        "Omega": ("offset_Omega", "vec", "Omega(0) - (Ad_h xi_d(0))_omega (rad/s)"),
        "V": ("offset_V", "vec", "V(0) - (Ad_h xi_d(0))_v, h = g(0)^-1 g_d(0) (m/s)"),
        "tau": ("tau0", "vec", "torque of w(0) (N m)"),
        "force": ("force0", "vec", "force of w(0) (N)"),
    },
    "output": _S["output"],
    # optional tables: the true plant (its metric built as the model's, with the
    # vehicle's added inertia and mass) and a constant disturbance wrench on it
    "plant": {
        "J": ("plant_J", "spd", "the plant's true inertia about its centre of mass (kg m^2), "
                                "SPD 3x3; omitted: vehicle.J"),
        "m": ("plant_m", "pos", "the plant's true mass (kg), > 0; omitted: vehicle.m"),
        "offset": ("plant_offset", "vec", "the true reference-point offset from the centre of "
                                          "mass, body frame (m); omitted: vehicle.offset"),
        "C": _S["plant"]["C"],
        "K": _S["plant"]["K"],
    },
    "disturbance": {
        "constant": _S["disturbance"]["constant"],
        "force": ("disturbance_force", "vec", "constant force on the plant, body frame (N)"),
    },
}

#: tables left out of the TOML and the dict form when none of their keys is given
_OPTIONAL_TABLES = ("plant", "disturbance")
# both groups' fields (a field both have sits at the same key in both)
_LOCATION = {attr: (t, k) for schema in (SCHEMA, SE3_SCHEMA) for t, keys in schema.items()
             for k, (attr, _, _) in keys.items()}
_PLANT_FIELDS = tuple(dict.fromkeys(a for schema in (SCHEMA, SE3_SCHEMA) for t in _OPTIONAL_TABLES
                                     for a, _, _ in schema[t].values()))
_DEFAULTS = {"M_max": None, "samples": 1001, "steps_per_sample": 2, "description": "",
             **dict.fromkeys(_PLANT_FIELDS),
             # SE(3): optional, the centre of mass and no fluid
             **dict.fromkeys(("body_offset", "added_inertia", "added_mass"))}


def _where(table: str, key: str) -> str:
    return f"{table}.{key}" if table else key


#: a field's name in a TOML file and a sweep spec (``"actuator.C"``) -> its attribute
FIELDS: dict[str, str] = {_where(t, k): attr for t, keys in SCHEMA.items()
                          for k, (attr, _, _) in keys.items()}
#: the same over both groups' schemas (``Scenario.with_`` on an SE(3) scenario)
_ALL_FIELDS: dict[str, str] = {_where(t, k): attr for schema in (SCHEMA, SE3_SCHEMA)
                               for t, keys in schema.items() for k, (attr, _, _) in keys.items()}


def _by_attribute(changes: dict[str, Any]) -> dict[str, Any]:
    """``changes`` keyed by attribute names (:data:`FIELDS` maps the TOML names)."""
    out: dict[str, Any] = {}
    for name, v in changes.items():
        attr = _ALL_FIELDS.get(name, name)
        if attr not in _LOCATION:
            raise ScenarioError(
                f"unknown scenario field {name!r}; expected an attribute "
                f"({', '.join(sorted(_LOCATION))}) or a TOML name ({', '.join(_ALL_FIELDS)})")
        if attr in out:
            raise ScenarioError(f"scenario field {attr!r} given twice (as {name!r} too)")
        out[attr] = v
    return out


def _check(kind: str, v: Any, where: str) -> Any:
    """Validate and convert one value of the given kind (see :data:`SCHEMA`).

    Numbers, vectors and matrices go through :mod:`sasaki.validation` (the
    messages of every entry point), after :func:`sasaki.validation.plain_numbers`:
    in a file, ``true`` or ``"2.0"`` is not a number.
    """
    try:
        return _convert(kind, v, where)
    except ScenarioError:
        raise
    except ValueError as e:
        msg = str(e)  # every message names the field, even one from numpy
        raise ScenarioError(msg if where in msg else f"{where}: {msg}") from None


_NUMERIC = {
    "real": validation.finite_scalar,
    "pos": validation.positive,
    "nonneg": validation.nonnegative,
    "vec": validation.vector3,
    "nonzero_vec": validation.nonzero_vector3,
    "spd": validation.inertia,
}
_EXPECTED = {"vec": "a real 3-vector", "nonzero_vec": "a real 3-vector", "spd": "a 3x3 matrix"}


def _convert(kind: str, v: Any, where: str) -> Any:
    if kind == "str":
        if not isinstance(v, str):
            raise ScenarioError(f"{where} must be a string, got {v!r}")
        return v
    if kind == "pos_or_none":
        return None if v is None else _convert("pos", v, where)
    if kind in _NUMERIC:
        v = validation.plain_numbers(v, where, _EXPECTED.get(kind, "a real number"))
        return _NUMERIC[kind](v, where)
    if kind in ("int_ge1", "int_ge2"):
        return validation.integer(v, where, int(kind[-1]))
    if kind == "rot":
        return _rotation(v, where)
    if kind == "rot_object":  # Scenario.with_: any form of validation.rotation_like
        return validation.rotation_like(v, where)
    if kind == "group":  # "SO3" is read by sasaki.scenario_se3.group_of
        if v != "SE3":
            raise ScenarioError(f'{where} must be "SE3" or "SO3", got {v!r}')
        return v
    if kind == "sym3":
        from .metrics import added_block

        v = validation.plain_numbers(v, where, "a real 3x3 matrix")
        return added_block(v, where)
    if kind in ("nominals", "se3_nominals"):
        allowed = NOMINALS if kind == "nominals" else SE3_NOMINALS
        if not (isinstance(v, (list, tuple)) and v and all(isinstance(x, str) for x in v)):
            raise ScenarioError(f"{where} must be a nonempty list of names, got {v!r}")
        v = [nominal_name(x, where) for x in v]
        bad = [x for x in v if x not in allowed]
        if bad or len(set(v)) != len(v):
            on = "" if kind == "nominals" else " (the nominals with an SE(3) closed loop)"
            raise ScenarioError(
                f"{where} must be distinct names from {sorted(allowed)}{on}, got {list(v)!r}"
            )
        return tuple(v)
    raise AssertionError(kind)  # pragma: no cover


def _rotation(v: Any, where: str) -> np.ndarray:
    """A rotation field in one of the forms of :data:`_ROTATION_FORMS`, as a matrix."""
    if isinstance(v, dict):
        return _rotation_table(v, where)
    v = validation.plain_numbers(v, where, "a rotation vector or a 3x3 rotation matrix")
    try:
        shape = np.shape(v)
    except ValueError:  # ragged nested lists
        shape = None
    if shape == (4,):
        raise ScenarioError(
            f"{where} has 4 numbers, a quaternion whose order is not stated: write "
            f'{{ quaternion = {list(v)}, order = "wxyz" }} (scalar first) or '
            f'order = "xyzw" (scalar last)'
        )
    if shape not in ((3,), (3, 3)):
        raise ScenarioError(f"{where} must be a {_ROTATION_FORMS}, got {v!r}")
    return validation.rotation_like(v, where)


def _rotation_table(v: dict, where: str) -> np.ndarray:
    """``{ quaternion = [..], order = ".." }`` or ``{ rotvec_deg = [..] }``."""
    forms = '{ quaternion = [..], order = "wxyz" | "xyzw" } or { rotvec_deg = [..] }'
    unknown = sorted(set(v) - {"quaternion", "order", "rotvec_deg"})
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown} in the rotation table; "
                            f"expected {forms}")
    if not v or "rotvec_deg" in v and len(v) > 1:
        raise ScenarioError(f"{where}: a rotation table is {forms}, got keys {sorted(v)}")
    if "rotvec_deg" in v:
        r = validation.plain_numbers(v["rotvec_deg"], f"{where}.rotvec_deg", "a real 3-vector")
        return so3.exp(np.radians(validation.vector3(r, f"{where}.rotvec_deg")))
    if "quaternion" not in v or "order" not in v:
        missing = "quaternion" if "order" in v else "order"
        raise ScenarioError(f'{where}: missing {missing} (a quaternion is written '
                            f'{{ quaternion = [..], order = "wxyz" | "xyzw" }})')
    order = v["order"]
    if not (isinstance(order, str) and order in so3.QUATERNION_ORDERS):
        raise ScenarioError(f'{where}.order must be "wxyz" (scalar first) or "xyzw" '
                            f"(scalar last), got {order!r}")
    q = validation.plain_numbers(v["quaternion"], f"{where}.quaternion", "4 real numbers")
    if np.shape(q) != (4,):
        raise ScenarioError(f"{where}.quaternion must be 4 real numbers, got {q!r}")
    return validation.rotation_like(so3.Quaternion(q, order), where)


def _check_disturbance(values: dict, source: str) -> None:
    """A sinusoidal disturbance needs both its amplitude and its frequency."""
    a, f = values.get("disturbance_amplitude"), values.get("disturbance_frequency")
    if (a is None) != (f is None):
        given, missing = ("amplitude", "frequency") if f is None else ("frequency", "amplitude")
        raise ScenarioError(f"{source}: disturbance.{missing} is missing: a sinusoidal "
                            f"disturbance needs both amplitude and frequency "
                            f"(disturbance.{given} is given)")


#: key -> (kind, help) of one ``[[maneuver.waypoints]]`` table
_WAYPOINT_KEYS = {
    "t": ("real", "time (s): 0 for the first waypoint, then strictly increasing"),
    "R": ("rot", f"attitude: {_ROTATION_FORMS}"),
    "Omega": ("vec", "body velocity (rad/s); omit to leave it free"),
}


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):  # an inline table (a rotation's quaternion form); keys are bare names
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)  # pragma: no cover
