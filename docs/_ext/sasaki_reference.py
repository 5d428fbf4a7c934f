"""The file-format references, generated from the tables the parsers read.

* ``.. scenario-schema::`` renders :data:`sasaki.scenario_schema.SCHEMA`
  (every table and key: the TOML name, its type, unit, default and meaning)
  and the ``[[maneuver.waypoints]]`` keys;
* ``.. sweep-spec::`` renders the keys of a sweep spec's tables
  (:mod:`sasaki.sweep.spec`), the field axes (every scenario field a point
  reads) and the derived axes of ``_AXES``.

Each is read when the site is built, so the pages cannot drift from the
parsers; a kind of value, or a ``[sweep]`` key, that this module does not
describe stops the build (:class:`KeyError`) rather than rendering a blank.
The generators return reStructuredText lines (:func:`scenario_lines`,
:func:`sweep_lines`), which ``tests/test_docs.py`` reads too.
"""
from __future__ import annotations

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList

#: a schema kind (the second entry of a SCHEMA row) -> the type a reader writes
KINDS = {
    "str": "string",
    "real": "number",
    "pos": "number > 0",
    "pos_or_none": "number > 0, or omitted",
    "nonneg": "number >= 0",
    "vec": "3-vector",
    "nonzero_vec": "nonzero 3-vector",
    "spd": "3x3 matrix, symmetric positive definite",
    "int_ge1": "integer >= 1",
    "int_ge2": "integer >= 2",
    "rot": "rotation (see below)",
    "nominals": "list of strings",
}

#: ``[sweep]`` key -> (type, meaning); the defaults are read from the code
_SWEEP_KEYS = {
    "base": ("string", "a built-in scenario name or a scenario file, relative to the spec"),
    "nominals": ("list of strings", "the nominals each point runs"),
    "time_limit": ("number > 0", "the point's budget (s), shared by its solves"),
    "batch": ("integer >= 1", "points per task"),
    "max_points": ("integer >= 1", "refuse a larger sweep before any work"),
    "bound": ("boolean", "also solve each point's minimum-command bound and each nominal's "
                         "feed-forward cost (columns bound.*, <nominal>.ff_cost)"),
}
#: ``[random]`` key -> (type, meaning)
_RANDOM_KEYS = {
    "method": ("string", "how the points are drawn (uniform, Latin hypercube, scipy's Sobol)"),
    "count": ("integer >= 1", "number of points"),
    "seed": ("integer >= 0", "seed of the generator"),
    "axes": ("table", 'axis -> { range = [lo, hi], spacing = "lin" | "log" }'),
}


_SPECIAL = str.maketrans({c: "\\" + c for c in "\\|*_`"})


def _cell(text: object) -> str:
    """One table cell: an inline literal as is, prose with rST's markup escaped."""
    s = str(text).replace("\n", " ")
    return s if s.startswith("``") else (s.translate(_SPECIAL) or "--")


def _table(title: str, header: list[str], rows: list[list[object]]) -> list[str]:
    """A ``list-table`` directive, every cell one line."""
    lines = [f".. list-table:: {title}", "   :header-rows: 1", "", ]
    for row in [header, *rows]:
        lines.append(f"   * - {_cell(row[0])}")
        lines.extend(f"     - {_cell(c)}" for c in row[1:])
    return [*lines, ""]


def _literal(name: str) -> str:
    return f"``{name}``"


def _default(attr: str, defaults: dict) -> str:
    if attr not in defaults:
        return "required"
    value = defaults[attr]
    return "omitted" if value is None else _literal(repr(value))


def scenario_lines() -> list[str]:
    """The scenario TOML reference: one table per TOML table of ``SCHEMA``."""
    from sasaki import scenario_schema as schema
    from sasaki.sweep.spec import axis_unit

    out: list[str] = []
    for table, keys in schema.SCHEMA.items():
        rows = []
        for key, (attr, kind, help_) in keys.items():
            where = f"{table}.{key}" if table else key
            unit = "rad (as a rotation vector)" if kind == "rot" else axis_unit(where)
            rows.append([_literal(key), KINDS[kind], unit,
                         _default(attr, schema._DEFAULTS), help_])
        title = f"[{table}]" if table else "top level (before any table)"
        out += _table(title, ["key", "type", "unit", "default", "meaning"], rows)
    units = {"t": "s", "R": "rad (as a rotation vector)", "Omega": "rad/s"}
    rows = [[_literal(k), KINDS[kind], units.get(k, ""),
             "required" if k in ("t", "R") else "omitted", help_]
            for k, (kind, help_) in schema._WAYPOINT_KEYS.items()]
    out += _table("[[maneuver.waypoints]] (instead of T, R0, RT, Omega0, OmegaT)",
                  ["key", "type", "unit", "default", "meaning"], rows)
    out += ["A rotation is written as one of: " + _cell(schema._ROTATION_FORMS) + ".", ""]
    return out


def _sweep_defaults() -> dict[str, str]:
    from sasaki import scenario as sc
    from sasaki.defaults import TIME_LIMIT
    from sasaki.sweep.run import DEFAULT_BATCH
    from sasaki.sweep.spec import MAX_POINTS

    return {"base": "required",
            "nominals": f"every nominal the base can have ({', '.join(sc.NOMINALS)}; "
                        f"with waypoints {', '.join(sc.SPLINES)})",
            "time_limit": _literal(repr(TIME_LIMIT)),
            "batch": f"chosen by the runner ({DEFAULT_BATCH})",
            "max_points": _literal(f"{MAX_POINTS:.0e}"),
            "bound": _literal("false")}


def sweep_lines() -> list[str]:
    """The sweep spec reference: the ``[sweep]`` and ``[random]`` keys, the axis
    forms, the field axes and the derived axes."""
    from sasaki import scenario as sc
    from sasaki.sweep import spec

    defaults = _sweep_defaults()
    rows = [[_literal(k), *_SWEEP_KEYS[k][:1], defaults[k], _SWEEP_KEYS[k][1]]
            for k in sorted(spec._SWEEP_KEYS)]
    out = _table("[sweep]", ["key", "type", "default", "meaning"], rows)
    spacing = " | ".join(f'"{s}"' for s in spec._SPACINGS)
    out += ["``[set]`` fixes any scenario field for every point (``\"table.key\" = value``). "
            "A ``[grid]`` axis is ``{ values = [..] }`` or ``{ range = [lo, hi], count = n, "
            f"spacing = {spacing} }}`` (default ``\"lin\"``); the grid is the full product "
            "of its axes, the first varying slowest.", ""]
    methods = ", ".join(f'``"{m}"``' for m in spec._METHODS)
    rows = [[_literal(k), t, _literal('"uniform"') if k == "method" else
             (_literal("0") if k == "seed" else "required"),
             f"{_cell(m)}: {methods}" if k == "method" else m]
            for k, (t, m) in _RANDOM_KEYS.items()]
    out += _table("[random] (instead of [grid])", ["key", "type", "default", "meaning"], rows)
    rows = [[_literal(name), spec.axis_unit(name), sc.SCHEMA[name.split(".")[0]]
             [name.split(".", 1)[1]][2]] for name in sc.FIELDS
            if "." in name and name not in spec.UNREAD]
    out += _table("field axes (a vector's component as \"table.key[i]\", i = 0, 1, 2)",
                  ["axis", "unit", "meaning"], rows)
    from sasaki.scenario_schema import SE3_SCHEMA

    rows = [[_literal(f"{t}.{k}"), spec.axis_unit(f"{t}.{k}"), SE3_SCHEMA[t][k][2]]
            for t, keys in SE3_SCHEMA.items() if t for k in keys
            if k not in sc.SCHEMA.get(t, {}) and k != "group"]
    out += _table("SE(3)-only field axes (a base with vehicle.group = \"SE3\")",
                  ["axis", "unit", "meaning"], rows)
    rows = [[_literal(k), spec.axis_unit(k), a.help, ", ".join(a.reads), ", ".join(a.groups)]
            for k, a in spec._AXES.items()]
    out += _table("derived axes, in the order they act (after the field axes)",
                  ["axis", "unit", "meaning", "scenario fields it sets", "bases"], rows)
    out += ["Not an axis: " + "; ".join(f"``{k}`` ({v})" for k, v in spec.UNREAD.items())
            + ".", ""]
    return out


class _Generated(Directive):
    """Parse the generator's reStructuredText in place of the directive."""

    lines: staticmethod

    def run(self) -> list[nodes.Node]:
        node = nodes.container()
        self.state.nested_parse(StringList(self.lines(), source=self.name), 0, node)
        return node.children


class ScenarioSchema(_Generated):
    """``.. scenario-schema::``: :func:`scenario_lines`."""

    lines = staticmethod(scenario_lines)


class SweepSpec(_Generated):
    """``.. sweep-spec::``: :func:`sweep_lines`."""

    lines = staticmethod(sweep_lines)


def setup(app):
    app.add_directive("scenario-schema", ScenarioSchema)
    app.add_directive("sweep-spec", SweepSpec)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
