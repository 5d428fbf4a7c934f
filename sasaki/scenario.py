"""Tracking scenarios: the paper's experiment and any user's, as TOML.

A scenario holds everything one run of :func:`sasaki.experiment.run` needs:
the vehicle (``J``), the actuator (``C``, ``K``, ``M_max``), the gains, the
boundary data of the nominal trajectories, the tension parameters, the
initial tracking offset and the output grid.  :data:`PAPER` is the paper's
section "Numerical Simulations" (values from the paper and its published
scripts); ``sasaki scenario show paper`` prints it as TOML, which is also
the template for a user's own file::

    [vehicle]
    J = [[0.082, 0.0, 0.0], [0.0, 0.0845, 0.0], [0.0, 0.0, 0.1377]]   # kg m^2, SPD

Rotations (``maneuver.R0``, ``maneuver.RT``) take one of four forms::

    RT = [1.71, -0.86, 1.37]                                  # rotation vector r (rad), exp(hat(r))
    RT = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]] # rotation matrix
    RT = { quaternion = [0.924, 0.383, 0.0, 0.0], order = "wxyz" }  # unit quaternion
    RT = { rotvec_deg = [98.2, -49.1, 78.6] }                 # rotation vector in degrees

A quaternion states its component order, ``"wxyz"`` (scalar first) or
``"xyzw"`` (scalar last, scipy's): four bare numbers are refused.  Its norm
must be within 1e-6 of 1 (it is then normalised).  Validation
errors (:class:`sasaki.errors.ScenarioError`) name the field and the form
expected; an unknown table or key is an error, never ignored.

Instead of two end states, ``[maneuver]`` may list waypoints, one
``[[maneuver.waypoints]]`` table each: the nominals are then the splines of
:func:`sasaki.solve_spline` through them (:data:`SPLINES`)::

    [[maneuver.waypoints]]
    t = 0.0                        # s; the first is 0, then strictly increasing
    R = [0.0, 0.0, 0.0]            # any rotation form above
    Omega = [0.8, -0.6, 0.4]       # optional body velocity (rad/s); omitted: free

    [[maneuver.waypoints]]
    t = 1.0
    R = { rotvec_deg = [40.0, -20.0, 30.0] }

Model error and disturbance: the optional ``[plant]`` table gives the true
plant's ``J``, ``C``, ``K`` where they differ from those the nominals and the
controller assume (``[vehicle]``, ``[actuator]``), and ``[disturbance]`` a
torque ``constant + amplitude sin(2 pi frequency t)`` on the plant (body
frame, N m; frequency in Hz).  Without them nothing changes::

    [plant]
    J = [[0.09, 0.0, 0.0], [0.0, 0.08, 0.0], [0.0, 0.0, 0.15]]
    C = 0.9
    [disturbance]
    constant = [0.01, 0.0, -0.02]
    amplitude = [0.0, 0.05, 0.0]
    frequency = 0.5

The horizon ``T`` is the last waypoint's ``t``; the end velocities are the
first and last waypoints' ``Omega`` (omitted: a natural end), so ``T``,
``R0``, ``RT``, ``Omega0`` and ``OmegaT`` are not given with waypoints.

A scenario on SE(3) says ``group = "SE3"`` in ``[vehicle]`` and adds the mass,
the positions, the body velocities, the position gains and offsets
(:mod:`sasaki.scenario_se3`; the built-ins ``se3-docking`` and ``se3-auv``);
its ``[plant]`` has ``J``, ``m``, ``offset``, ``C``, ``K`` and its ``[disturbance]`` a
constant wrench, ``constant`` (N m) and ``force`` (N).
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from . import scenario_se3, so3
from .errors import ScenarioError
from .scenario_schema import (
    _DEFAULTS,
    _LOCATION,
    _OPTIONAL_TABLES,
    _PLANT_FIELDS,
    _WAYPOINT_KEYS,
    FIELDS,
    NOMINALS,
    RENAMED_NOMINALS,
    SCHEMA,
    SE3_SCHEMA,
    SPLINES,
    _by_attribute,
    _check,
    _check_disturbance,
    _toml_value,
    _where,
    nominal_name,
)
from .scenario_se3 import SCHEMAS

__all__ = ["Scenario", "Waypoints", "PAPER", "NOMINALS", "SPLINES", "RENAMED_NOMINALS", "FIELDS",
           "SCHEMA", "load", "loads", "builtin", "to_toml", "BUILTIN", "nominal_name"]

def _same(a: Any, b: Any) -> bool:
    """Value equality of two fields: arrays by shape and entries (NaN equal to NaN)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                and a.shape == b.shape and np.array_equal(a, b, equal_nan=True))
    return a == b


def _hashable(v: Any) -> Any:
    """A field for :func:`hash`: an array as its shape and bytes, -0.0 and NaN written
    alike (equal in :func:`_same`)."""
    if not isinstance(v, np.ndarray):
        return v
    a = np.asarray(v, dtype=float) + 0.0  # -0.0 + 0.0 is 0.0
    a[np.isnan(a)] = np.nan
    return (a.shape, a.tobytes())


class _Value:
    """Value semantics for a frozen dataclass holding arrays: read-only copies of its
    arrays, ``==`` and :func:`hash` by the fields :attr:`_VALUE_FIELDS`."""

    _VALUE_FIELDS: tuple[str, ...] = ()
    #: set by ``@dataclass`` on the subclasses (what :func:`dataclasses.fields` reads)
    __dataclass_fields__: ClassVar[dict[str, Any]]

    def _freeze(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):  # a copy: the caller's array stays the caller's
                v = np.array(v)
                v.setflags(write=False)
                object.__setattr__(self, f.name, v)

    __post_init__ = _freeze

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)  # an unpickled array is writable again: freeze it
        self._freeze()

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(_same(getattr(self, n), getattr(other, n)) for n in self._VALUE_FIELDS)

    def __hash__(self) -> int:
        return hash(tuple(_hashable(getattr(self, n)) for n in self._VALUE_FIELDS))


@dataclass(frozen=True, eq=False)
class Waypoints(_Value):
    """The ``[[maneuver.waypoints]]`` of a scenario (a value: read-only arrays,
    compared and hashed by their entries, not by ``given``).

    Attributes
    ----------
    times : ndarray, shape=[N + 1]
        Knot times (s), ``times[0] = 0``, strictly increasing.
    rotations : ndarray, shape=[N + 1, 3, 3]
        Attitudes at the knots.
    velocities : ndarray, shape=[N + 1, 3]
        Body velocities (rad/s); NaN rows where free.
    given : tuple of dict
        Each waypoint's table as written (printed back by :func:`to_toml`).
    """

    times: np.ndarray
    rotations: np.ndarray
    velocities: np.ndarray
    given: tuple = ()

    def spline_velocities(self) -> dict[str, Any]:
        """``Omega0``, ``OmegaT`` (None where free) and the interior ``velocities``
        ``{index: (3,)}`` of :func:`sasaki.solve_spline`."""
        v = self.velocities
        free = np.isnan(v).any(axis=1)
        return {
            "Omega0": None if free[0] else v[0],
            "OmegaT": None if free[-1] else v[-1],
            "velocities": {i: v[i] for i in range(1, len(v) - 1) if not free[i]},
        }


Waypoints._VALUE_FIELDS = ("times", "rotations", "velocities")


@dataclass(frozen=True, eq=False)
class Scenario(_Value):
    """One tracking experiment.  Arrays: ``J`` (3, 3); rotations (3, 3);
    vectors (3,).  See :data:`SCHEMA` for each field's meaning and units.

    A value: its arrays are read-only copies, ``==`` compares every field but
    ``extra`` (the rotations' forms as written) by value, and it is hashable.
    """

    name: str
    description: str
    J: np.ndarray
    C: float
    K: float
    M_max: float | None
    k_R: float
    k_Omega: float
    k_tau: float
    T: float
    R0: np.ndarray
    RT: np.ndarray
    Omega0: np.ndarray | None
    OmegaT: np.ndarray | None
    nominals: tuple[str, ...]
    eps1: float
    eps2: float
    offset_axis: np.ndarray
    offset_angle_deg: float
    offset_Omega: np.ndarray
    tau0: np.ndarray
    samples: int = 1001
    steps_per_sample: int = 2
    extra: dict = field(default_factory=dict, compare=False, repr=False)
    #: the ``[[maneuver.waypoints]]``; None for a two-point manoeuvre.  With
    #: them ``T`` is the last time, ``R0``/``RT`` the end attitudes and
    #: ``Omega0``/``OmegaT`` the end velocities (None where free).
    waypoints: Waypoints | None = field(default=None, compare=False, repr=False)
    #: ``[plant]``: the true plant where it differs from the model the nominals
    #: and the controller assume (None: the same as ``J``, ``C``, ``K``)
    plant_J: np.ndarray | None = None
    plant_C: float | None = None
    plant_K: float | None = None
    #: ``[disturbance]``: a torque ``d + a sin(2 pi f t)`` (N m, body frame) on the plant
    disturbance: np.ndarray | None = None
    disturbance_amplitude: np.ndarray | None = None
    disturbance_frequency: float | None = None
    #: the configuration group, ``"SO3"`` or ``"SE3"`` (:mod:`sasaki.scenario_se3`;
    #: the fields below are SE(3)'s, None on SO(3))
    group: str = "SO3"
    #: ``[vehicle]``: mass (kg), reference-point offset ``c`` (m), added inertia, added mass
    m: float | None = None
    body_offset: np.ndarray | None = None
    added_inertia: np.ndarray | None = None
    added_mass: np.ndarray | None = None
    #: ``[maneuver]``: end positions (m) and body velocities (m/s)
    p0: np.ndarray | None = None
    pT: np.ndarray | None = None
    V0: np.ndarray | None = None
    VT: np.ndarray | None = None
    #: ``[controller]``: position and velocity gains
    k_p: float | None = None
    k_v: float | None = None
    #: ``[initial_offset]``: position (m), velocity (m/s) and force (N) offsets
    offset_position: np.ndarray | None = None
    offset_V: np.ndarray | None = None
    force0: np.ndarray | None = None
    #: ``[plant]`` on SE(3): the true mass (kg) and reference-point offset (m)
    plant_m: float | None = None
    plant_offset: np.ndarray | None = None
    #: ``[disturbance]`` on SE(3): a constant force (N, body frame) besides the torque
    disturbance_force: np.ndarray | None = None

    @property
    def model_error(self) -> bool:
        """Whether the plant differs from the model (a ``[plant]`` or
        ``[disturbance]`` entry given): then :mod:`sasaki.tracking` simulates
        the model-error variant of the closed loop (:data:`sasaki.layouts.PLANT_OF`)."""
        return any(getattr(self, a) is not None for a in _PLANT_FIELDS)

    @functools.cached_property
    def offset_rotation(self) -> np.ndarray:
        """``exp(hat(angle * axis))``, the body-frame attitude offset, shape=[3, 3], read-only
        (computed once: every tracking run of a sweep point reads it)."""
        n = self.offset_axis / np.linalg.norm(self.offset_axis)
        E = so3.exp(math.radians(self.offset_angle_deg) * n)
        E.setflags(write=False)
        return E

    def __getstate__(self) -> dict:
        # a copy or an unpickled scenario computes its own cache (its own read-only array)
        state = self.__dict__.copy()
        for cached in ("offset_rotation", "metric"):
            state.pop(cached, None)
        return state

    @functools.cached_property
    def metric(self) -> np.ndarray:
        """The metric of the nominals, the controller and every norm: ``J`` on SO(3),
        shape=[3, 3]; on SE(3) ``rigid_body(J, m, offset) + diag(J_a, M_a)``
        (:func:`sasaki.scenario_se3.metric`), shape=[6, 6], read-only (computed once:
        a sweep point's boundary problems, tracking runs and norms read it ten times)."""
        if self.group == "SO3":
            return self.J
        if self.m is None:  # the schema requires vehicle.m on SE(3)
            raise ScenarioError(f"scenario {self.name!r}: vehicle.m is missing "
                                "(a body on SE(3) needs its mass, kg)")
        I = scenario_se3.metric(self)  # noqa: E741
        I.setflags(write=False)
        return I

    @property
    def n_steps(self) -> int:
        return (self.samples - 1) * self.steps_per_sample

    def bvp_data(self, nominal: str | None = None) -> dict[str, Any]:
        """Keyword arguments of :func:`sasaki.solve_bvp` for this scenario's nominals.

        ``T``, ``R0``, ``RT``, ``Omega0``, ``OmegaT``, ``J`` (on SE(3) the poses
        (4, 4), the twists (6,), ``metric`` and ``group="SE3"``); for
        ``nominal="natural_quintic_tension"`` also ``eps1`` and ``eps2``, for
        ``"min_command"`` the actuator's ``C`` and ``K``.
        Arrays: rotations (3, 3), velocities (3,), ``J`` (3, 3).  The old
        name ``"quintic_tension"`` is accepted with a deprecation warning
        (:func:`nominal_name`).
        """
        nominal = nominal_name(nominal, "bvp_data")
        if self.waypoints is not None:
            raise ScenarioError(f"scenario {self.name!r} has maneuver.waypoints: its "
                                "nominals are splines (Scenario.spline_data)")
        if self.group == "SE3":
            d = scenario_se3.bvp_data(self)
        else:
            d = {"T": self.T, "R0": self.R0, "RT": self.RT, "Omega0": self.Omega0,
                 "OmegaT": self.OmegaT, "J": self.J}
        if nominal == "natural_quintic_tension":
            d.update(eps1=self.eps1, eps2=self.eps2)
        elif nominal == "min_command":
            d.update(C=self.C, K=self.K)
        return d

    def spline_data(self, nominal: str) -> dict[str, Any]:
        """Arguments of :func:`sasaki.solve_spline` for ``nominal`` of a waypoint scenario.

        ``problem`` (:data:`SPLINES`), ``times`` (N + 1,), ``rotations``
        (N + 1, 3, 3), ``J`` (3, 3), ``Omega0``/``OmegaT`` ((3,) or None: a
        natural end), ``velocities`` ({index: (3,)}), and for
        ``"natural_quintic_tension"`` ``eps1``, ``eps2`` (its old name
        ``"quintic_tension"`` with a deprecation warning).
        """
        nominal = nominal_name(nominal, "spline_data")
        if self.waypoints is None:
            raise ScenarioError(f"scenario {self.name!r} has no maneuver.waypoints")
        if nominal not in SPLINES:
            raise ScenarioError(f"nominal {nominal!r} has no spline; expected one of "
                                f"{sorted(SPLINES)}")
        w = self.waypoints
        d = {"problem": SPLINES[nominal], "times": w.times, "rotations": w.rotations,
             "J": self.J, **w.spline_velocities()}
        if nominal == "natural_quintic_tension":
            d.update(eps1=self.eps1, eps2=self.eps2)
        return d

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed, validated again (a rotation in any form of
        :func:`sasaki.validation.rotation_like`, or a TOML form).

        A field is named by its attribute (``C``, ``plant_J``, ``nominals``) or as
        in a TOML file and a sweep spec (``actuator.C``, ``plant.J``,
        ``nominal.trajectories``: :data:`FIELDS`).
        """
        changes = _by_attribute(changes)
        doc = _to_tables(self, rotations_as_matrices=True)
        for attr, v in changes.items():
            table, key = _LOCATION[attr]
            sub = doc if not table else doc.setdefault(table, {})
            if v is None:
                sub.pop(key, None)
            elif _LOCATION_KIND.get(attr) == "rot" and not isinstance(v, (list, tuple, dict)):
                # a Quaternion or a scipy Rotation as well: its matrix
                sub[key] = _check("rot_object", v, attr).tolist()
            else:
                sub[key] = v.tolist() if isinstance(v, np.ndarray) else v
        return _from_tables(doc, f"{self.name} (modified)")

    def to_dict(self) -> dict:
        """Nested plain-Python form (the TOML tables), JSON-serialisable."""
        return copy.deepcopy(_to_tables(self))  # a caller's edit reaches no scenario


# every field but the rotations' forms as written (printing only)
Scenario._VALUE_FIELDS = tuple(f.name for f in dataclasses.fields(Scenario) if f.name != "extra")

#: a field's kind (either group's schema: a field both have is of one kind)
_LOCATION_KIND = {attr: kind for schema in SCHEMAS.values() for keys in schema.values()
                  for attr, kind, _ in keys.values()}


def _top_level(doc: dict, schema: dict, group: str, source: str) -> None:
    """The top level of a scenario's tables: its tables are tables, no unknown key."""
    for key, v in doc.items():
        if key in schema and key:
            if not isinstance(v, dict):
                raise ScenarioError(f"{source}: [{key}] must be a table, got {v!r}")
            continue
        if key not in schema[""]:
            if group == "SE3" or key in SE3_SCHEMA:
                raise ScenarioError(scenario_se3.unknown_message(source, group, "", [key]))
            raise ScenarioError(
                f"{source}: unknown key {key!r}; expected {sorted(schema[''])} "
                f"or tables {sorted(k for k in schema if k)}"
            )


def _from_tables(doc: dict, source: str = "<scenario>") -> Scenario:
    if not isinstance(doc, dict):
        raise ScenarioError(f"{source}: expected a table of tables, got {type(doc).__name__}")
    group, doc = scenario_se3.group_of(doc, source)
    schema = SCHEMAS[group]
    values: dict[str, Any] = {}
    _top_level(doc, schema, group, source)
    for table, keys in schema.items():
        sub = doc if not table else doc.get(table, {})
        if table == "maneuver" and "waypoints" in sub and group == "SO3":
            values.update(_waypoint_fields(sub, source))
            continue
        if table:
            unknown = sorted(set(sub) - set(keys))
            if unknown and (group == "SE3" or set(unknown) & set(SE3_SCHEMA.get(table, {}))):
                raise ScenarioError(scenario_se3.unknown_message(source, group, table, unknown))
            if unknown:
                raise ScenarioError(
                    f"{source}: unknown key(s) {unknown} in [{table}]; expected {sorted(keys)}"
                )
        for key, (attr, kind, help_) in keys.items():
            where = _where(table, key)
            if key not in sub:
                if attr in _DEFAULTS:
                    values[attr] = _DEFAULTS[attr]
                    continue
                raise ScenarioError(f"{source}: missing {where} ({help_})")
            values[attr] = _check(kind, sub[key], f"{source}: {where}")
            if kind == "rot":  # printed back as given, not as log(exp(r))
                values.setdefault("extra", {})[attr] = copy.deepcopy(sub[key])
    _check_disturbance(values, source)
    if group == "SE3":
        scenario_se3.check(values, source)
    if values.get("waypoints") is not None and not set(values["nominals"]) <= set(SPLINES):
        raise ScenarioError(
            f"{source}: nominal.trajectories: with maneuver.waypoints the nominals are "
            f"splines, a subset of {sorted(SPLINES)}; got {list(values['nominals'])!r}"
        )
    return Scenario(**values)


def _waypoint_fields(sub: dict, source: str) -> dict[str, Any]:
    """The maneuver fields of a ``[[maneuver.waypoints]]`` table list (see the module doc)."""
    where = f"{source}: maneuver"
    other = sorted(set(sub) - {"waypoints"})
    if other:
        raise ScenarioError(
            f"{where}: {other} cannot be given with maneuver.waypoints (T is the last "
            "waypoint's t, R0/RT the first/last R, Omega0/OmegaT the first/last Omega)"
        )
    wps = sub["waypoints"]
    if not (isinstance(wps, list) and all(isinstance(w, dict) for w in wps)):
        raise ScenarioError(f"{where}.waypoints must be a list of tables ([[maneuver.waypoints]] "
                            f"with t, R and optionally Omega), got {wps!r}")
    if len(wps) < 2:
        raise ScenarioError(f"{where}.waypoints must list at least 2 waypoints, got {len(wps)}")
    times: list[float] = []
    rots, vels = [], []
    for i, w in enumerate(wps):
        wi = f"{where}.waypoints[{i}]"
        unknown = sorted(set(w) - set(_WAYPOINT_KEYS))
        if unknown:
            raise ScenarioError(f"{wi}: unknown key(s) {unknown}; expected "
                                f"{sorted(_WAYPOINT_KEYS)}")
        for key in ("t", "R"):
            if key not in w:
                raise ScenarioError(f"{wi}: missing {key} ({_WAYPOINT_KEYS[key][1]})")
        t = _check("real", w["t"], f"{wi}.t")
        if i == 0 and t != 0.0:
            raise ScenarioError(f"{wi}.t must be 0 (the run starts at t = 0), got {t!r}")
        if i > 0 and not t > times[-1]:
            raise ScenarioError(f"{wi}.t = {t!r} must be greater than waypoints[{i - 1}].t = "
                                f"{times[-1]!r} (times strictly increasing)")
        times.append(t)
        rots.append(_check("rot", w["R"], f"{wi}.R"))
        vels.append(_check("vec", w["Omega"], f"{wi}.Omega") if "Omega" in w
                    else np.full(3, np.nan))
    way = Waypoints(np.array(times), np.array(rots), np.array(vels),
                    tuple(copy.deepcopy(w) for w in wps))
    ends = way.spline_velocities()
    return {"T": times[-1], "R0": way.rotations[0], "RT": way.rotations[-1],
            "Omega0": ends["Omega0"], "OmegaT": ends["OmegaT"], "waypoints": way}


def _waypoint_tables(w: Waypoints) -> list[dict]:
    """The ``[[maneuver.waypoints]]`` tables of ``w`` as written: ``Scenario.with_``
    keeps them too (they read back to the same matrices, bit for bit)."""
    return [copy.deepcopy(given) for given in w.given]


def _to_tables(s: Scenario, rotations_as_matrices: bool = False) -> dict:
    out: dict[str, Any] = {}
    for table, keys in SCHEMAS[s.group].items():
        sub: dict[str, Any] = {}
        if table == "maneuver" and s.waypoints is not None:
            out[table] = {"waypoints": _waypoint_tables(s.waypoints)}
            continue
        for key, (attr, kind, _) in keys.items():
            v = getattr(s, attr)
            if v is None:
                continue
            if kind == "rot" and not rotations_as_matrices:
                v = s.extra.get(attr, so3.log(v))
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, tuple):
                v = list(v)
            sub[key] = v
        if table and (sub or table not in _OPTIONAL_TABLES):
            out[table] = sub
        elif not table:
            out.update(sub)
    return out


def to_toml(s: Scenario) -> str:
    """The scenario as TOML with a comment per key; :func:`loads` reads it back exactly."""
    d = _to_tables(s)
    lines = [f"# sasaki tracking scenario {s.name!r} (see `sasaki scenario show --help`)"]
    for table, keys in SCHEMAS[s.group].items():
        if table in _OPTIONAL_TABLES and table not in d:
            continue
        if table:
            lines += ["", f"[{table}]"]
        sub = d if not table else d[table]
        if "waypoints" in sub:
            lines += _toml_waypoints(sub["waypoints"])
            continue
        for key, (_, _, help_) in keys.items():
            if key not in sub:
                lines.append(f"# {key} = ...  # {help_}")
                continue
            lines.append(f"{key} = {_toml_value(sub[key])}  # {help_}")
    return "\n".join(lines) + "\n"


def _toml_waypoints(tables: list[dict]) -> list[str]:
    """``[[maneuver.waypoints]]`` tables under ``[maneuver]``, a comment on the first's keys."""
    lines = ["# T, R0, RT, Omega0, OmegaT: from the waypoints (first/last t, R, Omega)"]
    for i, w in enumerate(tables):
        lines += ["", "[[maneuver.waypoints]]"]
        for key in _WAYPOINT_KEYS:
            if key in w:
                note = f"  # {_WAYPOINT_KEYS[key][1]}" if i == 0 else ""
                lines.append(f"{key} = {_toml_value(w[key])}{note}")
    return lines


def loads(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate a TOML scenario."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{source}: not valid TOML: {e}") from None
    return _from_tables(doc, source)


def load(path: str | Path) -> Scenario:
    """Read a TOML scenario file, or a built-in name (:data:`BUILTIN`: ``paper``,
    ``waypoints``, and on SE(3) ``se3-docking``, ``se3-auv``).

    Parameters
    ----------
    path : str or pathlib.Path
        A UTF-8 TOML file (its tables: the scenario TOML reference of the
        documentation), or the name of a built-in scenario.

    Returns
    -------
    Scenario
        Validated and read-only; a built-in name returns that scenario itself.

    Raises
    ------
    sasaki.errors.ScenarioError
        No such file, a file that is not UTF-8 or not valid TOML, or a value the
        schema refuses (the message names the key and the fix).

    Examples
    --------
    >>> import sasaki
    >>> sasaki.load_scenario("paper").T
    2.0
    """
    if str(path) in BUILTIN:
        return BUILTIN[str(path)]
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(
            f"scenario {str(path)!r}: no such file, and not a built-in ({sorted(BUILTIN)})"
        )
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(
            f"{p}: not UTF-8 text (byte {e.start}: {e.object[e.start:e.end]!r}); "
            "TOML files are UTF-8"
        ) from None
    return loads(text, str(p))


# Where the paper's numbers come from.  This is their one definition: tests
# and benchmarks take them from here (tests/test_scenario.py checks them
# against the sources below).  "Paper" is the LaTeX source of Camarinha &
# Goodman (arXiv:2606.18905), section "Numerical Simulations", by line:
#
#   J = diag(0.082, 0.0845, 0.1377)        paper line 607 (display), the
#                                          quadrotor inertia of [Lee]
#   C = 0.75, K = 0.15                     paper line 613
#   eps1 = 0.01, eps2 = 0.5                paper line 613
#   nominals: natural quintic in tension   paper line 615 (Omega^(2) = 0 at
#     (free accelerations) vs Riemannian   0 and T) and line 605 (cubic baseline)
#     cubic, J-left-invariant metric
#
# The paper prints nothing else; the rest was fixed for the project's
# reproduction of the experiment, after the authors' published scripts
# (JacobRGoodman/Optimal-Control-of-Rigid-Body-with-Actuator-Dynamics):
#
#   T = 2.0, 1001 samples                  the scripts' boundary-condition file
#                                          (README: "T": 2.0, "N": 1001)
#   initial offset: 25 deg about body y,   the scripts' README command
#     Omega offset (0.3, -0.2, 0.1),       (--R0-rotvec-deg 0 25 0
#     tau(0) = 0                           --Omega0-offset 0.3 -0.2 0.1 --tau0-mode zero)
#   R0 = I; RT = exp(hat(r)) with          chosen here; r is 135 deg about an axis:
#     r = (1.7138793021181438,             r = (3 pi / 4) a / |a|, a = (2, -1, 1.6)
#          -0.8569396510590719, 1.371103441694515)
#   Omega0 = (0.8, -0.6, 0.4),             chosen here
#     OmegaT = (-0.7, 1.1, -0.6)
#   k_R = 2.3, k_Omega = 2.1, k_tau = 1.6, chosen here; with them the scripts'
#     M_max = 8.0                          committed paper_metric_summary.txt is
#                                          reproduced (final L2 of u 2.38449 there,
#                                          2.38451 here)
#   steps_per_sample = 2 (CF4, h = 1 ms)   sasaki's choice: h = 0.5 ms changes
#                                          every summary entry by < 1e-6 relative
#
#: The paper's experiment (section "Numerical Simulations"; sources above).
PAPER = _from_tables(
    {
        "name": "paper",
        "description": (
            "Camarinha & Goodman, Numerical Simulations: natural quintic in tension vs "
            "Riemannian cubic as nominal for tracking with first-order actuator dynamics"
        ),
        "vehicle": {"J": [[0.082, 0.0, 0.0], [0.0, 0.0845, 0.0], [0.0, 0.0, 0.1377]]},
        "actuator": {"C": 0.75, "K": 0.15, "M_max": 8.0},
        "controller": {"k_R": 2.3, "k_Omega": 2.1, "k_tau": 1.6},
        "maneuver": {
            "T": 2.0,
            "R0": [0.0, 0.0, 0.0],
            "RT": [1.7138793021181438, -0.8569396510590719, 1.371103441694515],
            "Omega0": [0.8, -0.6, 0.4],
            "OmegaT": [-0.7, 1.1, -0.6],
        },
        "nominal": {"trajectories": ["natural_quintic_tension", "cubic"], "eps1": 0.01,
                    "eps2": 0.5},
        "initial_offset": {
            "axis": [0.0, 1.0, 0.0],
            "angle_deg": 25.0,
            "Omega": [0.3, -0.2, 0.1],
            "tau": [0.0, 0.0, 0.0],
        },
        "output": {"samples": 1001, "steps_per_sample": 2},
    },
    "built-in paper",
)



def _shipped() -> dict[str, Scenario]:
    """The package data of ``sasaki.scenarios`` (``scenarios/``) by file stem."""
    from importlib import resources

    try:
        folder = resources.files("sasaki.scenarios")
    except ModuleNotFoundError:  # a source tree on sys.path, not installed: its folder
        folder = Path(__file__).resolve().parents[1] / "scenarios"
    if not folder.is_dir():
        return {}
    names = sorted(f.name[:-5] for f in folder.iterdir() if f.name.endswith(".toml"))
    return {n: loads(folder.joinpath(f"{n}.toml").read_text(encoding="utf-8"), f"built-in {n}")
            for n in names}


#: the built-in scenarios by name: :data:`PAPER` and the shipped files (``waypoints``,
#: ``se3-docking``, ``se3-auv``)
BUILTIN: dict[str, Scenario] = {"paper": PAPER, **_shipped()}


def builtin(name: str) -> Scenario:
    """A built-in scenario by name."""
    try:
        return BUILTIN[name]
    except KeyError:
        raise ScenarioError(
            f"unknown built-in scenario {name!r}; expected one of {sorted(BUILTIN)}"
        ) from None
