"""Sweep specifications: which scenarios a sweep runs (TOML, validated like scenarios).

A spec names a base scenario and either grid axes or random sampling::

    [sweep]
    base = "paper"                 # a built-in scenario or a scenario file (relative to the spec)
    nominals = ["natural_quintic_tension", "cubic"]   # default: every nominal the base can have
    time_limit = 20.0              # s, the point's budget, shared by its solves (default:
                                   # sasaki.defaults.TIME_LIMIT)
    batch = 64                     # points per task (default: sweep.run.DEFAULT_BATCH)
    max_points = 1000000           # refuse a larger sweep (default: MAX_POINTS)
    bound = true                   # also the minimum-command bound (default: false;
                                   # sasaki.sweep.point)

    [set]                          # fixed for every point: any scenario field, "table.key"
    "output.samples" = 501

    [grid]                         # the full product of the axes, the first varying slowest
    "actuator.C" = { values = [0.25, 0.75, 1.5] }
    "nominal.eps2" = { range = [0.1, 3.0], count = 4, spacing = "log" }

or, instead of ``[grid]``::

    [random]
    method = "sobol"               # "uniform", "lhs" (Latin hypercube) or "sobol" (scipy.stats.qmc)
    count = 64
    seed = 1
    [random.axes]
    "actuator.C" = { range = [0.1, 2.0], spacing = "log" }
    rotation_angle_deg = { range = [0.0, 170.0] }

An axis is a scenario field (``"table.key"`` as in the scenario TOML, a
vector's component as ``"maneuver.Omega0[1]"``) or a derived quantity of
:data:`DERIVED`.  A point sets its axes in a fixed order, whatever their
order in the file: whole fields, then vector components (on the vector the
point has by then), then the derived axes in the order of :data:`DERIVED`.
A field the point does not read (:data:`UNREAD`) is refused, and so is a
``[set]`` entry that an axis would overwrite.  A base scenario with
``[[maneuver.waypoints]]`` sweeps its splines (:data:`sasaki.scenario.SPLINES`).
A base on SE(3) (``vehicle.group = "SE3"``) sweeps SE(3)'s nominals
(:data:`sasaki.scenario_schema.SE3_NOMINALS`); its field axes are its schema's
(:data:`sasaki.scenario_schema.SE3_SCHEMA`: ``"maneuver.pT[1]"``, ``"vehicle.m"``, ...)
and its derived axes those of :data:`_AXES` that name SE(3) among their groups
(:func:`derived_axes`; :mod:`sasaki.sweep.axes_se3`); an axis of the other group is
refused, naming the allowed ones.
The nominals are named as in :data:`sasaki.scenario.NOMINALS`; the old name
``quintic_tension`` is read as ``natural_quintic_tension`` with a
:class:`sasaki.errors.SasakiDeprecationWarning` (the result columns are
``natural_quintic_tension.<what>``).

The points are generated batch by batch, never as a list
(:mod:`sasaki.sweep.sampling`); a spec of more than ``max_points`` (in
``[sweep]``, default :data:`MAX_POINTS`) is refused before any work.  The
axis order is kept in the normalised spec (``doc["axes"]``).  Every error is
a :class:`SpecError` naming the field.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from .. import scenario as sc
from .. import so3, validation
from ..defaults import TIME_LIMIT
from ..errors import InputError, ScenarioError
from . import axes_se3
from .sampling import MAX_LHS, MAX_SOBOL, GridPoints, Points, RandomPoints

__all__ = ["SpecError", "SweepSpec", "DERIVED", "UNREAD", "axis_unit", "MAX_POINTS", "load_spec",
           "loads_spec", "apply_point"]

#: the most points a spec may describe unless its ``[sweep] max_points`` says otherwise
MAX_POINTS = 10**8


class SpecError(InputError):
    """A malformed sweep spec; the message names the field."""


@dataclass(frozen=True)
class _Derived:
    """A derived axis: its help (with its unit in parentheses, :func:`axis_unit`),
    the scenario fields :func:`derived_changes` reads for it, and the groups of the
    base scenarios it acts on."""

    help: str
    reads: tuple[str, ...]
    groups: tuple[str, ...] = ("SO3",)


_ROT, _J, _BOTH = ("R0", "RT"), ("J", "plant_J"), ("SO3", "SE3")
_P, _SE3 = ("p0", "pT"), ("SE3",)
#: the derived axes, in the order they act (after the field axes): the one table.
#: The rotation and angular-speed axes act on both groups (on SE(3) on the pose's
#: attitude and the twist's angular part), the translation, linear-speed and
#: added-mass axes on SE(3) (:mod:`sasaki.sweep.axes_se3`), the rest on SO(3).
_AXES: dict[str, _Derived] = {
    "rotation_angle_deg": _Derived("angle of R0^T RT (deg), about the base's axis (or "
                                   "rotation_axis)", _ROT, _BOTH),
    "rotation_axis_azimuth_deg": _Derived("azimuth of the manoeuvre's rotation axis in the "
                                          "body x-y plane (deg)", _ROT, _BOTH),
    "rotation_axis_elevation_deg": _Derived("elevation of that axis above the x-y plane (deg)",
                                            _ROT, _BOTH),
    "speed0": _Derived("|Omega0| (rad/s), >= 0, direction kept (x if the base's is zero)",
                       ("Omega0",), _BOTH),
    "speedT": _Derived("|OmegaT| (rad/s), >= 0, direction kept (x if the base's is zero)",
                       ("OmegaT",), _BOTH),
    "translation_distance": _Derived("|pT - p0| (m), >= 0, p0 and the direction kept (x if "
                                     "the base's is zero)", _P, _SE3),
    "translation_azimuth_deg": _Derived("azimuth of pT - p0 in the x-y plane of the "
                                        "positions' frame (deg)", _P, _SE3),
    "translation_elevation_deg": _Derived("elevation of pT - p0 above that x-y plane (deg)",
                                          _P, _SE3),
    "linear_speed0": _Derived("|V0| (m/s), >= 0, direction kept (body x if the base's is "
                              "zero)", ("V0",), _SE3),
    "linear_speedT": _Derived("|VT| (m/s), >= 0, direction kept (body x if the base's is "
                              "zero)", ("VT",), _SE3),
    "added_mass_anisotropy": _Derived("sway/surge ratio M_a[1,1] / M_a[0,0] of the diagonal "
                                      "added mass, > 0, its trace and heave/sway ratio kept",
                                      ("added_mass",), _SE3),
    "inertia_scale": _Derived("factor on vehicle.J (and on plant.J if given)", _J),
    "inertia_anisotropy": _Derived("ratio of the largest to the smallest principal moment of "
                                   "vehicle.J, >= 1 (principal axes and geometric mean kept)",
                                   _J),
    **{f"plant_J_error_{ij}": _Derived(f"plant J_{ij} = J_{ij} + e sqrt(J_ii J_jj) (relative "
                                       f"error)", _J, _BOTH)
       for ij in ("00", "11", "22", "01", "02", "12")},
    "plant_C_error": _Derived("plant C = C (1 + e)", ("C",), _BOTH),
    "plant_K_error": _Derived("plant K = K (1 + e)", ("K",), _BOTH),
    "plant_m_error": _Derived("plant m = m (1 + e) (relative error)", ("m", "plant_m"), _SE3),
    **{f"plant_offset_error_{a}": _Derived(f"plant offset_{a} = offset_{a} + e (m): the "
                                           f"centre of mass misplaced along body {a}",
                                           ("body_offset", "plant_offset"), _SE3)
       for a in "xyz"},
}
#: derived axis -> help (:data:`_AXES`).  Each acts on the scenario after the field axes.
DERIVED: dict[str, str] = {k: a.help for k, a in _AXES.items()}
#: scenario fields a sweep point does not read -> what to use instead
UNREAD: dict[str, str] = {
    "nominal.trajectories": "a point runs the spec's nominals; give them as [sweep] nominals",
}
_SPACINGS = ("lin", "log")
_METHODS = ("uniform", "lhs", "sobol")
_SWEEP_KEYS = {"base", "nominals", "time_limit", "batch", "max_points", "bound"}
_COMPONENT = re.compile(r"^([a-z_]+)\.([A-Za-z_0-9]+)\[([0-2])\]$")


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep.

    Attributes
    ----------
    doc : dict
        The spec's tables, normalised (what the fingerprint hashes).
    base : Scenario
        The base scenario with ``[set]`` applied.
    nominals : tuple of str
    time_limit : float
        Seconds per boundary-value solve.
    batch : int or None
        Points per task (None: chosen by the runner).
    axes : tuple of str
        Axis names, in column order (the spec's).
    points : Points
        ``{axis: value}`` per point, the point id the index, generated on
        demand (:mod:`sasaki.sweep.sampling`; ``len``, an index, a slice,
        ``take(start, stop)``).
    bound : bool
        Whether each point also solves the minimum-command bound
        (``[sweep] bound = true``, :mod:`sasaki.sweep.point`).
    """

    doc: dict
    base: sc.Scenario
    nominals: tuple[str, ...]
    time_limit: float
    batch: int | None
    axes: tuple[str, ...]
    points: Points
    bound: bool = False

    @property
    def group(self) -> str:
        """The base scenario's group, ``"SO3"`` or ``"SE3"`` (the table's summary columns)."""
        return self.base.group

    @property
    def fingerprint(self) -> str:
        """sha256 of the normalised spec (base scenario included as its tables)."""
        text = json.dumps(self.doc, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def scenario(self, i: int) -> sc.Scenario:
        """The scenario of point ``i`` (:func:`apply_point`)."""
        return apply_point(self.base, self.points[i])

    def axis_types(self) -> dict[str, str]:
        """Axis -> ``"float"`` if every value is a number, else ``"str"`` (as JSON)."""
        return self.points.axis_types()


#: the units the scenario's help (:data:`sasaki.scenario.SCHEMA`, and SE(3)'s
#: :data:`sasaki.scenario_schema.SE3_SCHEMA`) and :data:`DERIVED` give
_UNITS = ("kg m^2", "rad/s", "N m", "1/s", "Hz", "deg", "rad", "s", "m", "m/s", "kg", "N/m",
          "N s/m", "N")


def _schema(group: str) -> dict:
    """The scenario schema of ``group`` (:data:`sasaki.scenario_se3.SCHEMAS`)."""
    from ..scenario_se3 import SCHEMAS

    return SCHEMAS[group]


def axis_unit(name: str) -> str:
    """The unit of axis ``name`` as its help documents it (``"s"``, ``"rad/s"``,
    ``"deg"``, ``"m"``, ...), ``""`` for a ratio or an undocumented one."""
    if name in DERIVED:
        text = DERIVED[name]
    else:
        loc = _COMPONENT.match(name)
        table, key = (loc.group(1), loc.group(2)) if loc else (name.split(".", 1) + [""])[:2]
        entry = sc.SCHEMA.get(table, {}).get(key) or _schema("SE3").get(table, {}).get(key)
        text = (entry or ("", "", ""))[2]
    found = [u for u in re.findall(r"\(([^()]*)\)", text) if u in _UNITS]
    return found[0] if found else ""


def _fail(where: str, msg: str) -> SpecError:
    return SpecError(f"{where}: {msg}")


def _field_location(name: str, group: str = "SO3") -> tuple[str, str, int | None] | None:
    """``(attribute, kind, component)`` of a scenario-field axis of a ``group`` base,
    None if not one."""
    m = _COMPONENT.match(name)
    comp: int | None = None
    if m:
        table, key, comp = m.group(1), m.group(2), int(m.group(3))
    else:
        table, key = name.split(".", 1) if "." in name else ("", name)
    entry = _schema(group).get(table, {}).get(key)
    if entry is None or (table == "" and "." not in name):
        return None
    attr, kind, _ = entry
    if comp is not None and kind not in ("vec", "nonzero_vec"):
        return None
    return attr, kind, comp


def _location(name: str, group: str = "SO3") -> tuple[str, str, int | None]:
    """:func:`_field_location` of an axis already checked to be a field's."""
    loc = _field_location(name, group)
    if loc is None:
        raise SpecError(f"{name!r} is not a scenario field of an {group} scenario")
    return loc


def derived_axes(group: str) -> tuple[str, ...]:
    """The derived axes (:data:`DERIVED`) that act on a base scenario of ``group``."""
    return tuple(k for k, a in _AXES.items() if group in a.groups)


def _check_axis_name(name: str, where: str, group: str = "SO3") -> None:
    if name in UNREAD:
        raise _fail(where, f"{name} is not read by a sweep point: {UNREAD[name]}")
    allowed = derived_axes(group)
    if name in allowed or _field_location(name, group) is not None:
        return
    fields = sorted(f"{t}.{k}" for t, keys in _schema(group).items() if t for k in keys
                    if k != "group")
    what = (f"{name!r} is not an axis of an {group} base" if name in DERIVED
            or _field_location(name, "SE3" if group == "SO3" else "SO3") is not None
            else f"unknown axis {name!r}")
    raise _fail(where, f"{what}; expected a scenario field ({', '.join(fields)}; "
                       f"a vector component as 'maneuver.Omega0[1]') or a derived axis "
                       f"({', '.join(allowed)})")


def _number(v: Any, where: str) -> float:
    try:
        v = validation.plain_numbers(v, where, "a real number")
        return validation.finite_scalar(v, where)
    except ValueError as e:
        raise SpecError(str(e)) from None


def _range(d: dict, where: str) -> tuple[float, float, str]:
    r = d.get("range")
    if not (isinstance(r, list) and len(r) == 2):
        raise _fail(f"{where}.range", f"must be [low, high], got {r!r}")
    lo, hi = (_number(x, f"{where}.range") for x in r)
    if not lo < hi:
        raise _fail(f"{where}.range", f"needs low < high, got {r!r}")
    spacing = d.get("spacing", "lin")
    if spacing not in _SPACINGS:
        raise _fail(f"{where}.spacing", f"must be one of {list(_SPACINGS)}, got {spacing!r}")
    if spacing == "log" and lo <= 0:
        raise _fail(f"{where}.range", f"log spacing needs low > 0, got {r!r}")
    return lo, hi, spacing


def _grid_axis(name: str, d: Any, where: str) -> list | tuple:
    """A grid axis: its ``values`` (a list), or ``(lo, hi, count, spacing)`` of a range."""
    if not isinstance(d, dict):
        raise _fail(where, f"must be a table {{ values = [..] }} or {{ range = [lo, hi], "
                           f"count = n, spacing = \"lin\" | \"log\" }}, got {d!r}")
    if "values" in d:
        if set(d) != {"values"}:
            raise _fail(where, f"values cannot be given with {sorted(set(d) - {'values'})}")
        vals = d["values"]
        if not (isinstance(vals, list) and vals):
            raise _fail(f"{where}.values", f"must be a nonempty list, got {vals!r}")
        return copy.deepcopy(vals)
    unknown = sorted(set(d) - {"range", "count", "spacing"})
    if unknown:
        raise _fail(where, f"unknown key(s) {unknown}; expected values, or range, count, spacing")
    lo, hi, spacing = _range(d, where)
    try:
        n = validation.integer(d.get("count"), f"{where}.count", 1)
    except ValueError as e:
        raise SpecError(str(e)) from None
    return lo, hi, n, spacing


def _grid_points(g: Any, where: str, group: str) -> tuple[GridPoints, dict]:
    if not (isinstance(g, dict) and g):
        raise _fail(where, f"must be a nonempty table of axes, got {g!r}")
    defs = {}
    for name, a in g.items():
        _check_axis_name(name, f"{where}.{name}", group)
        defs[name] = _grid_axis(name, a, f"{where}.{name}")
    norm = {a: d if isinstance(d, list) else {"range": [d[0], d[1]], "count": d[2],
                                                "spacing": d[3]}
            for a, d in defs.items()}
    return GridPoints(defs), norm


def _random_points(d: Any, where: str, group: str) -> tuple[RandomPoints, dict]:
    if not isinstance(d, dict):
        raise _fail(where, f"must be a table, got {d!r}")
    unknown = sorted(set(d) - {"method", "count", "seed", "axes"})
    if unknown:
        raise _fail(where, f"unknown key(s) {unknown}; expected method, count, seed, axes")
    method = d.get("method", "uniform")
    if method not in _METHODS:
        raise _fail(f"{where}.method", f"must be one of {list(_METHODS)}, got {method!r}")
    try:
        n = validation.integer(d.get("count"), f"{where}.count", 1)
        seed = validation.integer(d.get("seed", 0), f"{where}.seed", 0)
    except ValueError as e:
        raise SpecError(str(e)) from None
    if method == "lhs" and n > MAX_LHS:
        raise _fail(f"{where}.count", f"a Latin hypercube of {n} points is more than {MAX_LHS} "
                                      "(its samples are made whole); use method = \"sobol\"")
    if method == "sobol" and n > MAX_SOBOL:
        raise _fail(f"{where}.count", f"scipy's Sobol sequence has {MAX_SOBOL} points, got {n}")
    axes = d.get("axes")
    if not (isinstance(axes, dict) and axes):
        raise _fail(f"{where}.axes", f"must be a nonempty table of axes, got {axes!r}")
    ranges = {}
    for name, a in axes.items():
        w = f"{where}.axes.{name}"
        _check_axis_name(name, w, group)
        if not isinstance(a, dict) or sorted(set(a) - {"range", "spacing"}):
            raise _fail(w, 'must be { range = [lo, hi], spacing = "lin" | "log" }, '
                           f"got {a!r}")
        ranges[name] = _range(a, w)
    norm = {"method": method, "count": n, "seed": seed,
            "axes": {a: {"range": list(r[:2]), "spacing": r[2]} for a, r in ranges.items()}}
    return RandomPoints(method, n, seed, ranges), norm


def _sweep_table(doc: dict, source: str, folder: Path) -> tuple[sc.Scenario, dict]:
    d = doc.get("sweep")
    if not isinstance(d, dict):
        raise _fail(source, "missing the [sweep] table (base = \"paper\" or a scenario file)")
    unknown = sorted(set(d) - _SWEEP_KEYS)
    if unknown:
        raise _fail(f"{source}: sweep", f"unknown key(s) {unknown}; expected {sorted(_SWEEP_KEYS)}")
    base = d.get("base")
    if not isinstance(base, str):
        raise _fail(f"{source}: sweep.base", f"must be a built-in scenario name or a file, "
                                             f"got {base!r}")
    try:
        path = base if base in sc.BUILTIN else str(folder / base)
        scen = sc.load(path)
    except ScenarioError as e:
        raise _fail(f"{source}: sweep.base", str(e)) from None
    return scen, d


def _normalised(doc: dict, base: sc.Scenario, settings: dict, sampling: tuple,
                axes: list[str]) -> dict:
    return {"base": base.to_dict(), "set": doc.get("set", {}), **settings,
            sampling[0]: sampling[1], "axes": axes}


def _settings(d: dict, base: sc.Scenario, where: str) -> tuple[dict, int]:
    """The normalised ``nominals``, ``time_limit``, ``batch`` and ``bound`` (only when
    true: a spec without it keeps its fingerprint), and ``max_points`` (a guard, not
    part of the sweep's identity)."""
    from ..scenario_schema import SE3_NOMINALS

    default = (tuple(SE3_NOMINALS) if base.group == "SE3" else
               tuple(sc.NOMINALS) if base.waypoints is None else tuple(sc.SPLINES))
    noms = d.get("nominals", list(default))
    if isinstance(noms, list):
        noms = [sc.nominal_name(n, f"{where}.nominals") for n in noms]
    if not (isinstance(noms, list) and noms and all(n in default for n in noms)
            and len(set(noms)) == len(noms)):
        raise _fail(f"{where}.nominals", f"must be distinct names from {list(default)}, "
                                         f"got {noms!r}")
    try:
        tl = validation.positive(validation.plain_numbers(d.get("time_limit", TIME_LIMIT),
                                 f"{where}.time_limit"), f"{where}.time_limit")
        batch = (None if "batch" not in d
                 else validation.integer(d["batch"], f"{where}.batch", 1))
        most = validation.integer(d.get("max_points", MAX_POINTS), f"{where}.max_points", 1)
    except ValueError as e:
        raise SpecError(str(e)) from None
    out = {"nominals": list(noms), "time_limit": tl, "batch": batch}
    bound = d.get("bound", False)
    if not isinstance(bound, bool):
        raise _fail(f"{where}.bound", f"must be true or false, got {bound!r}")
    if bound and base.waypoints is not None:
        raise _fail(f"{where}.bound", "the minimum-command bound is a two-point boundary "
                                      "problem; a base with maneuver.waypoints has none")
    if bound:
        out["bound"] = True
    return out, most


def _apply_set(base: sc.Scenario, fixed: Any, where: str) -> sc.Scenario:
    if not isinstance(fixed, dict):
        raise _fail(where, f"must be a table of scenario fields, got {fixed!r}")
    for name in fixed:
        if name in UNREAD or (name not in derived_axes(base.group)
                              and _field_location(name, base.group) is None):
            _check_axis_name(name, f"{where}.{name}", base.group)
    try:
        return apply_point(base, fixed)
    except (ScenarioError, ValueError) as e:
        raise _fail(where, str(e)) from None


def _check_overwrites(fixed: dict, axes: tuple[str, ...], source: str, group: str) -> None:
    """Refuse a ``[set]`` entry that an axis sets again (the same name, or a component
    of a vector the axis sets whole): the point would never see it."""
    whole = {_location(a, group)[0]: a for a in axes
             if a not in DERIVED and _COMPONENT.match(a) is None}
    for name in fixed:
        loc = _field_location(name, group) if name not in DERIVED else None
        other = name if name in axes else (
            whole.get(loc[0]) if loc is not None and loc[2] is not None else None)
        if other is not None:
            raise _fail(f"{source}: set.{name}", f"is overwritten by the axis {other!r}; "
                                                 "leave it out of [set], or out of the axes")


def _sampling(doc: dict, source: str, most: int, group: str) -> tuple[Points, tuple]:
    """The points of ``[grid]`` or ``[random]`` and their normalised table, refused
    before any point is made if there are more than ``most``."""
    if ("grid" in doc) == ("random" in doc):
        raise _fail(source, "give exactly one of [grid] and [random]")
    points: Points
    if "grid" in doc:
        points, norm = _grid_points(doc["grid"], f"{source}: grid", group)
        sampling = ("grid", norm)
        what = "grid: " + " x ".join(f"{n} of {a}" for a, n in zip(points.axes, points.sizes))
    else:
        points, norm = _random_points(doc["random"], f"{source}: random", group)
        sampling, what = ("random", norm), "random.count"
    if len(points) > most:
        raise _fail(source, f"{len(points)} points ({what}) are more than sweep.max_points = "
                            f"{most}; lower the counts, or raise max_points in [sweep]")
    return points, sampling


def loads_spec(text: str, source: str = "<spec>", folder: Path | None = None) -> SweepSpec:
    """Parse and validate a sweep spec (see the module doc); ``folder`` resolves ``base``."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SpecError(f"{source}: not valid TOML: {e}") from None
    unknown = sorted(set(doc) - {"sweep", "set", "grid", "random"})
    if unknown:
        raise _fail(source, f"unknown table(s) {unknown}; expected sweep, set, and grid or random")
    base, d = _sweep_table(doc, source, folder or Path("."))
    settings, most = _settings(d, base, f"{source}: sweep")
    base = _apply_set(base, doc.get("set", {}), f"{source}: set")
    points, sampling = _sampling(doc, source, most, base.group)
    _check_overwrites(doc.get("set", {}), points.axes, source, base.group)
    spec = SweepSpec(_normalised(doc, base, settings, sampling, list(points.axes)), base,
                     tuple(settings["nominals"]), settings["time_limit"], settings["batch"],
                     points.axes, points, bound=settings.get("bound", False))
    _check_values(spec, source)
    return spec


#: a grid range of at most this many values has each checked (:func:`_check_values`);
#: a longer one, its two ends
_CHECK_ALL = 1000


def _check_values(spec: SweepSpec, source: str) -> None:
    """Each grid value, and each end of a random range, set alone on the base: a value
    the scenario refuses is a spec error naming the axis (an impossible combination,
    or a boundary problem without a solution, is a failed row instead)."""
    if "grid" in spec.doc:
        tests = []
        for a, d in spec.doc["grid"].items():
            grid = cast(GridPoints, spec.points)
            vals = (d if isinstance(d, list) else grid.values(a) if d["count"] <= _CHECK_ALL
                    else d["range"])
            tests += [(f"grid.{a}", a, v) for v in vals]
    else:
        tests = [(f"random.axes.{a}", a, v) for a, d in spec.doc["random"]["axes"].items()
                 for v in d["range"]]
    for where, axis, v in tests:
        try:
            apply_point(spec.base, {axis: v})
        except (ScenarioError, ValueError) as e:
            raise _fail(f"{source}: {where}", f"value {v!r}: {e}") from None


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec file (see the module doc)."""
    p = Path(path)
    if not p.is_file():
        raise SpecError(f"sweep spec {str(path)!r}: no such file")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise SpecError(f"sweep spec {str(path)!r}: not UTF-8 text (byte {e.object[e.start]:#04x} "
                        f"at offset {e.start}); save it as UTF-8") from None
    except OSError as e:
        raise SpecError(f"sweep spec {str(path)!r}: cannot read it ({e.strerror or e})") from None
    return loads_spec(text, str(p), p.parent)


def apply_point(base: sc.Scenario, point: dict) -> sc.Scenario:
    """``base`` with the axes of ``point`` set, whatever their order in ``point``: whole
    fields, then vector components, then :data:`DERIVED` in its order.

    Where the derived axes read no field that an axis sets (:data:`_DERIVED_READS`),
    both are validated in one :meth:`~sasaki.scenario.Scenario.with_`: the same
    scenario, except that a rotation axis keeps its given form for printing
    (``Scenario.extra``; two steps print it as a matrix).

    Raises :class:`sasaki.errors.ScenarioError` (or ``ValueError``) for an
    impossible value; the message names the axis (a field's before a derived one's).
    """
    changes: dict[str, Any] = {}
    # whole fields first, then components: a component acts on its vector's new value
    fields = sorted((k for k in point if k not in DERIVED),
                    key=lambda k: _COMPONENT.match(k) is not None)
    for name in fields:
        v = point[name]
        attr, kind, comp = _location(name, base.group)
        if comp is not None:
            vec = changes.get(attr, getattr(base, attr))
            vec = np.zeros(3) if vec is None else np.array(vec, dtype=float)
            vec[comp] = _number(v, name)
            v = vec
        changes[attr] = v
    derived = {k: float(point[k]) for k in DERIVED if k in point}
    for k in derived:
        if base.group not in _AXES[k].groups:
            raise ScenarioError(f"{k} is not an axis of an {base.group} base; its derived "
                                f"axes are {', '.join(derived_axes(base.group))}")
    reads = _derived_reads(derived)
    if derived and reads is not None and not reads & changes.keys():
        # the derived axes read only base fields no axis changes: one validation.
        # On any error the two steps below run, so the message names the axis that
        # fails first, fields before derived ones.
        try:
            dch = derived_changes(base, derived)
            if not dch.keys() & changes.keys():  # else the derived value wins, in two steps
                return base.with_(**changes, **dch)
        except Exception:
            pass
    s = base.with_(**changes) if changes else base
    ch = derived_changes(s, derived) if derived else {}
    return s.with_(**ch) if ch else s


#: derived axis -> the scenario fields :func:`derived_changes` reads for it (:data:`_AXES`)
_DERIVED_READS: dict[str, tuple[str, ...]] = {k: a.reads for k, a in _AXES.items()}


def _derived_reads(derived: dict[str, float]) -> set[str] | None:
    """The fields :func:`derived_changes` reads for the axes ``derived``; None if an
    axis is not in :data:`_AXES` (then :func:`apply_point` takes two steps)."""
    out: set[str] = set()
    for k in derived:
        if k not in _DERIVED_READS:
            return None
        out.update(_DERIVED_READS[k])
    return out


def derived_changes(s: sc.Scenario, d: dict[str, float]) -> dict[str, Any]:
    """The scenario fields that the derived axes ``d`` (:data:`DERIVED`) set on ``s``."""
    ch: dict[str, Any] = {}
    if any(k.startswith("rotation_") for k in d):
        ch["RT"] = _rotation_end(s, d)
    ch.update(axes_se3.magnitudes(s, d, (("speed0", "Omega0"), ("speedT", "OmegaT")), "rad/s"))
    if any(k in d for k in axes_se3.AXES):
        ch.update(axes_se3.changes(s, d))
    J = s.J
    if "inertia_anisotropy" in d:
        J = _anisotropic(J, d["inertia_anisotropy"])
    if "inertia_scale" in d:
        J = J * d["inertia_scale"]
        if s.plant_J is not None:
            ch["plant_J"] = s.plant_J * d["inertia_scale"]
    if J is not s.J:
        ch["J"] = J
    errs = {k[-2:]: v for k, v in d.items() if k.startswith("plant_J_error_")}
    if errs:
        Jp = np.array(ch.get("plant_J", s.plant_J if s.plant_J is not None else J), dtype=float)
        for ij, e in errs.items():
            i, j = int(ij[0]), int(ij[1])
            Jp[i, j] = Jp[j, i] = Jp[i, j] + e * math.sqrt(J[i, i] * J[j, j])
        ch["plant_J"] = Jp
    for k, attr, nom in (("plant_C_error", "plant_C", s.C), ("plant_K_error", "plant_K", s.K)):
        if k in d:
            ch[attr] = nom * (1.0 + d[k])
    return ch


def _rotation_end(s: sc.Scenario, d: dict[str, float]) -> np.ndarray:
    """``RT = R0 exp(angle n)`` for the derived rotation axes (the base's where not given)."""
    r = so3.log(s.R0.T @ s.RT)
    angle = float(np.linalg.norm(r))
    n = r / angle if angle > 0 else np.array([1.0, 0.0, 0.0])
    if "rotation_axis_azimuth_deg" in d or "rotation_axis_elevation_deg" in d:
        az = math.radians(d.get("rotation_axis_azimuth_deg", math.degrees(math.atan2(n[1], n[0]))))
        el = math.radians(d.get("rotation_axis_elevation_deg",
                                math.degrees(math.asin(max(-1.0, min(1.0, n[2]))))))
        n = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    angle = math.radians(d.get("rotation_angle_deg", math.degrees(angle)))
    return s.R0 @ so3.exp(angle * n)


def _anisotropic(J: np.ndarray, ratio: float) -> np.ndarray:
    """``J`` with principal moments ``g (lam / g)^p`` (``g`` their geometric mean), ``p``
    making max/min equal ``ratio``; an isotropic ``J`` spreads as ``g (1/r, 1, r)^(1/2)``."""
    if not ratio >= 1.0:
        raise ScenarioError(f"inertia_anisotropy must be >= 1, got {ratio!r}")
    lam, V = np.linalg.eigh(J)
    g = float(np.exp(np.log(lam).mean()))
    spread = math.log(lam[-1] / lam[0])
    if spread < 1e-12:
        new = g * np.sqrt(np.array([1.0 / ratio, 1.0, ratio]))
    else:
        new = g * (lam / g) ** (math.log(ratio) / spread)
    return (V * new) @ V.T
