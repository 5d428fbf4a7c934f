"""What ``python -m sasaki.derive`` computes, on which process, and what it may reuse.

The work is split into units, each a pure function of its inputs (the keys
of :mod:`sasaki.derive.cache`):

``normal_forms <functional>``
    derive the functional, fit and verify its normal forms
    (:func:`sasaki.derive.pipeline.normal_forms`); the value is the picklable
    dict of :class:`~sasaki.derive.normal_form.NormalForm`;
``render <system>``
    the numpy and C files of one system, printed from the normal forms of its
    functional (for a tracking system: of its nominal's);
``group_forms <group>_<functional>``
    the SO(3) normal forms of ``functional`` verified on ``group`` (SE3,
    SE2) against the engine's derivation there
    (:func:`sasaki.derive.lie.systems.verified_forms`), for each group
    system whose family is a case of it, and the spline knot conditions of a
    spline functional on the group (:mod:`sasaki.derive.lie.knots`);
``group_equations``
    ``equations_se3.md``, ``equations_se2.md`` (:mod:`sasaki.derive.lie.equations`)
    and ``knot_conditions_groups.json`` (:mod:`sasaki.derive.lie.knots`) from
    every ``group_forms``;
``render <group system>``
    the generated files of one system of :data:`~sasaki.layouts.GROUP_SYSTEMS`,
    printed from its verified normal form (numpy and C; the C includes the
    group's kernel ``templates/c/kernels/group_se3.h`` or ``group_se2.h``);
``render <SE(3) closed loop>``
    the generated files of one system of
    :data:`~sasaki.layouts.GROUP_TRACKING_SYSTEMS`, its nominal printed from
    the nominal's verified normal form (:mod:`sasaki.derive.lie.tracking`);
``render <group>_min_command``
    the minimum-command system on the group (:data:`~sasaki.layouts.GROUP_COMMAND_SYSTEMS`),
    built and verified exactly against the engine's derivation there
    (:func:`sasaki.derive.lie.min_command.verify_group`), then printed;
``paper_check <label>``
    one verdict of :func:`sasaki.derive.paper_check.run`;
``theory_check <label>``
    the rows of one claim of :func:`sasaki.derive.theory.run` (every test
    manifold), independent of the SO(3) derivations;
``equations``
    ``equations.md`` and ``equations.tex``;
``knot_conditions``
    ``knot_conditions.json``, the spline knot and natural-end conditions
    (:mod:`sasaki.derive.knots`).

Units run on two *lanes*, single-process pools whose sympy caches persist
from task to task: T^(2)SO(3), by far the costliest derivation, and the
paper-check labels that read it run on one lane, the other functionals and
their labels on the other (so each label finds its derivations cached), and
the renders go to whichever lane is idle.  An idle lane takes the costliest
ready unit: normal forms first, then renders by the size of their last C
file (a render costs about its output), then the rest.  Every unit is
deterministic given its inputs, so the output
does not depend on the lanes, the order, or which units came from the cache.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing as mp
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from math import inf
from pathlib import Path

from sasaki.layouts import (
    GROUP_COMMAND_SYSTEMS,
    GROUP_NOMINAL_OF,
    GROUP_SYSTEMS,
    GROUP_TRACKING_SYSTEMS,
    NOMINAL_OF,
    SYSTEM_NAMES,
)

from . import cache, timings

REPO = cache.REPO
GENERATED = REPO / "generated"
TEMPLATES = REPO / "templates"
#: Sources of the driver itself: every unit's key includes them.
DRIVER_FILES = (Path(__file__), Path(cache.__file__))
#: The costliest functional, given a lane of its own.
HEAVY = "sasaki_t2so3"
#: Paper-check labels that read the derivation of :data:`HEAVY`.  A hint for
#: placing them on its lane; a label missing here only runs slower.
HEAVY_LABELS = frozenset({"geodesic_T2M", "corollary_2jet", "geodesic_T2SO3"})

Log = Callable[..., None]


def unbounded_sympy_cache() -> None:
    """Let sympy's cache grow without bound, unless ``$SYMPY_CACHE_SIZE`` is set.

    With its default of 1000 entries the cache thrashes on these expressions:
    unbounded, the largest render (T^(2)SO(3)) takes a third less CPU time
    for ~0.1 GB more memory.  The cache memoises pure functions, so the
    output is the same.  Effective only before sympy is first imported.
    """
    os.environ.setdefault("SYMPY_CACHE_SIZE", "none")


def _nf(functional: str) -> dict:
    from .pipeline import normal_forms

    return normal_forms(functional)


def _render(system: str, nfs: dict) -> dict[str, str]:
    from . import codegen
    from .pipeline import first_order_system, seed_normal_forms

    seed_normal_forms(nfs)
    return codegen.render(first_order_system(system))


def _group_forms(group: str, functional: str, nfs: dict | None = None) -> dict:
    """``{"forms": system -> verified terms, "knots": the spline knot conditions or None}``:
    one process, so the knots read the derivations the verification cached."""
    from .knots import SPLINE_FUNCTIONALS
    from .lie import knots
    from .lie.systems import verified_forms

    forms = verified_forms(group, functional, (nfs or {}).get(functional))
    spline = functional in SPLINE_FUNCTIONALS
    return {"forms": forms, "knots": knots.knot_conditions(group, functional) if spline else None}


def _render_group(system: str, forms: dict) -> dict[str, str]:
    from . import codegen
    from .lie.systems import group_system

    (terms,) = [v["forms"][system] for v in forms.values() if system in v["forms"]]
    return codegen.render(group_system(system, terms))


def _render_group_tracking(system: str, forms: dict | None = None) -> dict[str, str]:
    """The generated files of an SE(3) closed loop, its nominal built from its
    verified normal form (:mod:`sasaki.derive.lie.tracking`); the minimum-command
    nominal's system is the one its own unit verifies (:func:`_render_group_command`)."""
    from . import codegen
    from .lie.min_command import group_min_command_system
    from .lie.systems import group_system
    from .lie.tracking import se3_tracking_system

    nominal = GROUP_NOMINAL_OF[system]
    if nominal in GROUP_COMMAND_SYSTEMS:
        return codegen.render(se3_tracking_system(system, group_min_command_system("SE3")))
    (terms,) = [v["forms"][nominal] for v in (forms or {}).values() if nominal in v["forms"]]
    return codegen.render(se3_tracking_system(system, group_system(nominal, terms)))


def _render_group_command(group: str) -> dict[str, str]:
    """The minimum-command system on ``group``: built, verified exactly against the
    engine (:func:`sasaki.derive.lie.min_command.verify_group`, and its natural condition
    :func:`~sasaki.derive.lie.min_command.verify_group_natural`), rendered."""
    from . import codegen
    from .lie.min_command import group_min_command_system, verify_group, verify_group_natural

    built = group_min_command_system(group)
    verify_group(group, built)
    verify_group_natural(group)
    return codegen.render(built)


def _group_equations(units: dict) -> dict[str, str]:
    from .lie import equations, knots

    out = equations.files({s: t for v in units.values() for s, t in v["forms"].items()})
    # units: "<group>_<functional>" (the unit's name after "group_forms ") -> its value
    found = {tuple(u.split("_", 1)): v["knots"] for u, v in units.items()
             if v["knots"] is not None}
    out.update(knots.knot_conditions_json(found))
    return out


def _group_units(nf_key: dict[str, str], templates: list[Path]) -> list[Unit]:
    """The ``group_forms`` and ``render`` units of :data:`GROUP_SYSTEMS`, and the
    ``render`` units of :data:`~sasaki.layouts.GROUP_TRACKING_SYSTEMS` and
    :data:`~sasaki.layouts.GROUP_COMMAND_SYSTEMS`."""
    from .functionals import FUNCTIONALS
    from .lie.systems import FAMILY_FUNCTIONAL, split

    code = ["sasaki.derive.lie.systems", "sasaki.derive.lie.knots"]
    units, form_key = [], {}
    for s in GROUP_SYSTEMS:
        group, family = split(s)
        f = FAMILY_FUNCTIONAL[family][0]
        name = f"group_forms {group}_{f}"
        if name not in form_key:
            after = [nf_key[f]] if f in FUNCTIONALS else []
            deps = (f"normal_forms {f}",) if f in FUNCTIONALS else ()
            form_key[name] = cache.unit_key(name, code, f, after, data=DRIVER_FILES)
            units.append(Unit(name, form_key[name], _group_forms, (group, f), deps, cost=inf))
        key = cache.unit_key(f"render {s}", code + ["sasaki.derive.codegen"], f,
                             [form_key[name]], [*templates, *DRIVER_FILES])
        c_file = GENERATED / f"c_{s}.c"
        cost = c_file.stat().st_size if c_file.exists() else 0.0
        units.append(Unit(f"render {s}", key, _render_group, (s,), (name,), cost=cost,
                          family=name))
    for s in GROUP_TRACKING_SYSTEMS:
        loop_code = ["sasaki.derive.lie.tracking", "sasaki.derive.tracking",
                     "sasaki.derive.codegen"]
        c_file = GENERATED / f"c_{s}.c"
        cost = c_file.stat().st_size if c_file.exists() else 0.0
        if GROUP_NOMINAL_OF[s] in GROUP_COMMAND_SYSTEMS:  # no normal form: built directly
            key = cache.unit_key(f"render {s}", ["sasaki.derive.lie.min_command", *loop_code],
                                 "min_command", (), [*templates, *DRIVER_FILES])
            units.append(Unit(f"render {s}", key, _render_group_tracking, (s,), cost=cost))
            continue
        group, family = split(GROUP_NOMINAL_OF[s])
        f = FAMILY_FUNCTIONAL[family][0]
        name = f"group_forms {group}_{f}"
        key = cache.unit_key(f"render {s}", code + loop_code, f, [form_key[name]],
                             [*templates, *DRIVER_FILES])
        units.append(Unit(f"render {s}", key, _render_group_tracking, (s,), (name,), cost=cost,
                          family=name))
    for s in GROUP_COMMAND_SYSTEMS:
        group = split(s)[0]
        key = cache.unit_key(f"render {s}", ["sasaki.derive.lie.min_command",
                                              "sasaki.derive.codegen"],
                             "min_command", (), [*templates, *DRIVER_FILES])
        c_file = GENERATED / f"c_{s}.c"
        cost = c_file.stat().st_size if c_file.exists() else inf
        units.append(Unit(f"render {s}", key, _render_group_command, (group,), cost=cost))
    key = cache.unit_key("group_equations", ["sasaki.derive.lie.equations",
                                             "sasaki.derive.lie.knots"], None,
                         sorted(form_key.values()), DRIVER_FILES)
    units.append(Unit("group_equations", key, _group_equations, (), tuple(form_key)))
    return units


def _paper(label: str) -> dict:
    from . import paper_check

    (result,) = paper_check.run([label])
    return result


def _theory(label: str) -> list[dict]:
    from . import theory

    return theory.check(label)


def _theory_labels() -> tuple[str, ...]:
    from . import theory

    return tuple(theory.LABELS)


def _equations(nfs: dict) -> dict[str, str]:
    from . import equations
    from .pipeline import seed_normal_forms

    seed_normal_forms(nfs)
    return {"equations.md": equations.markdown(), "equations.tex": equations.latex()}


@dataclass
class Unit:
    """One cacheable piece of work: ``fn(*args, {functional: normal forms of deps})``."""

    name: str
    key: str
    fn: Callable
    args: tuple
    deps: tuple[str, ...] = ()  # units whose values (normal forms) it takes
    lane: int | None = None  # pinned lane; None: any idle lane
    cost: float = 0.0  # the costliest ready unit runs first
    #: units of one family share derivatives (a lane's sympy cache): a lane
    #: prefers the families it began, or none began yet
    family: str | None = None


def _knots() -> dict[str, str]:
    from . import knots

    return knots.knot_conditions_json()


def _labels() -> tuple[str, ...]:
    from . import paper_check

    return tuple(paper_check.LABELS)


def plan() -> list[Unit]:
    """Every unit of ``generated/``, with its cache key."""
    from .functionals import FUNCTIONALS
    from .pipeline import functional_of

    code = ["sasaki.derive.pipeline"]
    render_code = code + ["sasaki.derive.codegen", "sasaki.derive.tracking"]
    templates = [p for p in TEMPLATES.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    units = []
    for f in sorted(FUNCTIONALS, key=lambda n: (n == HEAVY, n)):
        key = cache.unit_key(f"normal_forms {f}", code, f, data=DRIVER_FILES)
        # first: every render waits for normal forms
        units.append(Unit(f"normal_forms {f}", key, _nf, (f,), lane=int(f == HEAVY), cost=inf))
    nf_key = {u.args[0]: u.key for u in units}
    for s in SYSTEM_NAMES:
        if s in GROUP_SYSTEMS or s in GROUP_TRACKING_SYSTEMS or s in GROUP_COMMAND_SYSTEMS:
            continue  # their units: _group_units
            continue
        f = functional_of(s)[0].name
        key = cache.unit_key(
            f"render {s}", render_code, f, [nf_key[f]], [*templates, *DRIVER_FILES]
        )
        c_file = GENERATED / f"c_{s}.c"
        cost = c_file.stat().st_size if c_file.exists() else 0.0
        # a tracking system and its model-error variant differentiate the same
        # closed loop: on one lane, the second finds half its Jacobian cached
        family = f"tracking {NOMINAL_OF[s]}" if s in NOMINAL_OF else None
        units.append(Unit(f"render {s}", key, _render, (s,), (f"normal_forms {f}",), cost=cost,
                          family=family))
    units += _group_units(nf_key, templates)
    paper_key = cache.unit_key("paper_check", ["sasaki.derive.paper_check"], data=DRIVER_FILES)
    for lab in _labels():
        key = cache.sha_bytes(f"{paper_key} {lab}".encode())
        units.append(Unit(f"paper_check {lab}", key, _paper, (lab,), lane=int(lab in HEAVY_LABELS)))
    theory_key = cache.unit_key("theory_check", ["sasaki.derive.theory"], data=DRIVER_FILES)
    for lab in _theory_labels():
        key = cache.sha_bytes(f"{theory_key} {lab}".encode())
        units.append(Unit(f"theory_check {lab}", key, _theory, (lab,)))
    key = cache.unit_key("knot_conditions", ["sasaki.derive.knots"], data=DRIVER_FILES)
    units.append(Unit("knot_conditions", key, _knots, ()))
    key = cache.unit_key("equations", ["sasaki.derive.equations"], data=DRIVER_FILES)
    deps = tuple(f"normal_forms {f}" for f in sorted(nf_key))
    units.append(Unit("equations", key, _equations, (), deps, lane=0))
    return units


class Lane:
    """A one-process pool whose derivation caches persist from unit to unit.

    Not ``parallel``: this process, running each unit as it is submitted.
    """

    def __init__(self, parallel: bool):
        ctx = mp.get_context("fork")
        self.pool = cf.ProcessPoolExecutor(1, mp_context=ctx) if parallel else None
        self.busy: cf.Future | None = None

    def submit(self, fn: Callable, *args) -> cf.Future:
        if self.pool is not None:
            self.busy = self.pool.submit(fn, *args)
            return self.busy
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as e:  # noqa: B036 - re-raised by result()
            fut.set_exception(e)
        self.busy = fut
        return fut

    def idle(self) -> bool:
        return self.busy is None or self.busy.done()

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)


@dataclass
class _Schedule:
    units: list[Unit]
    lanes: int
    done: dict[str, object] = field(default_factory=dict)
    running: dict[cf.Future, Unit] = field(default_factory=dict)
    home: dict[str, int] = field(default_factory=dict)  # family -> the lane that began it

    def ready(self, u: Unit) -> bool:
        return all(d in self.done for d in u.deps)

    def take(self, lane: int) -> Unit | None:
        """The costliest ready unit ``lane`` may run (pinned to it or to none), or None.

        Of a family another lane began, only when no other unit is ready (a
        lane is never idle while a unit it may run is ready).  Ties go to the
        earlier unit of :func:`plan`.
        """
        ready = [
            u
            for u in self.units
            if (u.lane is None or min(u.lane, self.lanes - 1) == lane) and self.ready(u)
        ]
        if not ready:
            return None
        own = [u for u in ready if self.home.get(u.family, lane) == lane]  # type: ignore[arg-type]
        choice = max(own or ready, key=lambda u: u.cost)  # max keeps the first of equals
        if choice.family is not None:
            self.home.setdefault(choice.family, lane)
        self.units.remove(choice)
        return choice


def execute(
    units: list[Unit],
    known: dict[str, object],
    workers: int,
    log: Log,
    on_done: Callable[[Unit, object], None] | None = None,
    spent: dict[str, timings.Timing] | None = None,
) -> dict:
    """Run ``units`` (their deps are in ``known`` or among them); name -> value.

    ``on_done(unit, value)`` is called as each finishes, so that a failure
    later on keeps what was computed.  ``spent`` receives each unit's
    :class:`~sasaki.derive.timings.Timing`.
    """
    t0 = time.perf_counter()
    lanes = [Lane(workers > 1) for _ in range(2 if workers > 1 else 1)]
    sched = _Schedule(list(units), len(lanes), dict(known))
    try:
        while sched.units or sched.running:
            for i, lane in enumerate(lanes):
                u = sched.take(i) if lane.idle() else None
                if u is not None:
                    # "normal_forms <functional>" -> {functional: its normal forms}
                    nfs = {d.split(" ", 1)[1]: sched.done[d] for d in u.deps}
                    args = (*u.args, nfs) if u.deps else u.args
                    sched.running[lane.submit(timings.timed, u.fn, *args)] = u
            if not sched.running:
                raise RuntimeError(f"no unit can run: {[u.name for u in sched.units]}")
            finished, _ = cf.wait(list(sched.running), return_when=cf.FIRST_COMPLETED)
            for fut in finished:
                u = sched.running.pop(fut)
                sched.done[u.name], t = fut.result()
                if spent is not None:
                    spent[u.name] = t
                if on_done is not None:
                    on_done(u, sched.done[u.name])
                log(f"  {u.name} ({time.perf_counter() - t0:.1f} s)")
    finally:
        for lane in lanes:
            lane.close()
    return {u.name: sched.done[u.name] for u in units}


def _assemble(values: dict[str, object]) -> dict[str, str]:
    """The generated files from the values of every unit."""
    out: dict[str, str] = {}
    results = [values[f"paper_check {lab}"] for lab in _labels()]
    from . import paper_check

    out["paper_check.json"] = json.dumps(results, indent=2, sort_keys=True) + "\n"
    out["paper_check.md"] = paper_check.to_markdown(results)
    from . import theory

    rows = [r for lab in _theory_labels() for r in values[f"theory_check {lab}"]]  # type: ignore[union-attr]
    out["theory_check.json"] = theory.to_json(rows)
    out["theory_check.md"] = theory.to_markdown(rows)
    out.update(values["equations"])  # type: ignore[arg-type]
    out.update(values["knot_conditions"])  # type: ignore[arg-type]
    out.update(values["group_equations"])  # type: ignore[arg-type]
    for s in dict.fromkeys((*SYSTEM_NAMES, *GROUP_SYSTEMS)):
        out.update(values[f"render {s}"])  # type: ignore[arg-type]
    return out


def _manifest(out: dict[str, str]) -> str:
    import jinja2
    import sympy

    manifest = {
        "note": "generated by sasaki.derive (python -m sasaki.derive), DO NOT EDIT",
        "outputs": {k: cache.sha_bytes(v.encode()) for k, v in sorted(out.items())},
        "inputs": _inputs(),
        "versions": {"sympy": sympy.__version__, "jinja2": jinja2.__version__},
    }
    return json.dumps(manifest, indent=2, sort_keys=True) + "\n"


def _inputs() -> dict[str, str]:
    """sha256 of every input of ``generated/``: the derivation, every template
    file (the C kernel headers too) and the runtime modules the derivation
    imports (layouts, tableaux, the C source digest, ...)."""
    own = [p for p in sorted((REPO / "derive").rglob("*.py")) if "__pycache__" not in p.parts]
    runtime = {
        m for p in own for m in cache.imported(p)
        if m.startswith("sasaki.") and not m.startswith("sasaki.derive")
    }
    files = own + sorted(p for p in TEMPLATES.rglob("*") if p.is_file() and p.suffix != ".pyc")
    files += sorted(f for f in map(cache.module_file, runtime) if f is not None)
    return {str(p.relative_to(REPO)): cache.sha_bytes(p.read_bytes()) for p in files}


def render_all(
    log: Log = print,
    workers: int | None = None,
    store: cache.Store | None = None,
    spent: dict[str, timings.Timing] | None = None,
) -> dict[str, str]:
    """Every generated file, name -> contents.

    With a ``store``, units whose key it holds are taken from it and the
    others are computed and added; without one, everything is computed
    (``--check``).  ``workers`` (default: up to 2 CPUs) only changes the
    time taken.  ``spent`` receives the :class:`~sasaki.derive.timings.Timing`
    of each unit computed.
    """
    workers = workers or min(2, os.cpu_count() or 1)
    units = plan()
    known: dict[str, object] = {}
    if store is not None:
        for u in units:
            hit, value = store.get(u.key)
            if hit:
                known[u.name] = value
    todo = [u for u in units if u.name not in known]
    log(f"  {len(units) - len(todo)} of {len(units)} units cached, {len(todo)} to compute")
    save = None if store is None else (lambda u, value: store.put(u.key, value))
    values = {**known, **execute(todo, known, workers, log, save, spent)} if todo else known
    if store is not None:
        store.prune()
    out = _assemble(values)
    out["manifest.json"] = _manifest(out)
    return out
