"""The driver of ``python -m sasaki.derive``: the check, the cache keys, the lanes.

* ``--check`` compares every generated file byte for byte and never reads
  the cache: a corrupted copy of ``generated/`` fails it (fast, on the
  comparison function; on the full re-derivation in the slow cold-cache test).
* The cache key of each unit changes exactly when an input it reads changes
  (the functional fingerprint, import closure, templates, tool versions).
* The output does not depend on the number of processes or on the cache:
  a small functional derived on two lanes, then from the cache, gives the
  committed files byte for byte.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sympy")
pytest.importorskip("jinja2")

from sasaki.derive import __main__ as cli  # noqa: E402
from sasaki.derive import cache, driver  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"


def _committed() -> dict[str, str]:
    return {
        p.name: p.read_text() for p in GENERATED.iterdir() if p.is_file() and p.name not in cli.KEEP
    }


# --- the check -------------------------------------------------------------


def test_check_passes_on_an_exact_copy(tmp_path):
    shutil.copytree(GENERATED, tmp_path / "g")
    assert cli.check_folder(_committed(), tmp_path / "g") == []


@pytest.mark.parametrize("name", ["c_cubic.c", "paper_check.json", "manifest.json"])
def test_check_fails_on_one_changed_byte(tmp_path, name):
    shutil.copytree(GENERATED, tmp_path / "g")
    path = tmp_path / "g" / name
    data = bytearray(path.read_bytes())
    i = len(data) // 2
    data[i] = ord("#") if data[i] != ord("#") else ord("$")
    path.write_bytes(bytes(data))
    problems = cli.check_folder(_committed(), tmp_path / "g")
    assert len(problems) == 1 and f"generated/{name}" in problems[0]


def test_check_fails_on_a_missing_and_on_a_stale_file(tmp_path):
    shutil.copytree(GENERATED, tmp_path / "g")
    (tmp_path / "g" / "c_cubic.h").unlink()
    (tmp_path / "g" / "numpy_old.py").write_text("")
    problems = cli.check_folder(_committed(), tmp_path / "g")
    assert problems == [
        "stale file not generated any more: generated/numpy_old.py",
        "missing: generated/c_cubic.h",
    ]


def test_check_never_uses_the_cache(monkeypatch, tmp_path):
    seen = {}

    def fake_render_all(log, workers, store, spent=None):
        seen["store"] = store
        return _committed()

    monkeypatch.setattr(cli, "render_all", fake_render_all)
    monkeypatch.setattr(cli, "unbounded_sympy_cache", lambda: None)
    shutil.copytree(GENERATED, tmp_path / "g")
    assert cli.main(["--check", "--quiet", "--out", str(tmp_path / "g")]) == 0
    assert seen["store"] is None
    (tmp_path / "g" / "equations.md").write_text("changed\n")
    assert cli.main(["--check", "--quiet", "--out", str(tmp_path / "g")]) == 1
    assert cli.main(["--quiet", "--out", str(tmp_path / "h")]) == 0
    assert isinstance(seen["store"], cache.Store)
    # --record: the check derives into an emptied store of its own, and reads nothing else
    rec = tmp_path / "rec"
    rec.mkdir()
    (rec / "stale.pkl").write_bytes(b"old")
    (rec / "notes.txt").write_text("a user's file")  # not the store's: kept
    assert cli.main(["--check", "--quiet", "--record", str(rec), "--out", str(GENERATED)]) == 0
    assert seen["store"].folder == rec and not (rec / "stale.pkl").exists()
    assert (rec / "notes.txt").read_text() == "a user's file"
    with pytest.raises(SystemExit):
        cli.main(["--quiet", "--record", str(rec), "--out", str(tmp_path / "h")])


# --- the functional fingerprint ----------------------------------------------

FUNCTIONALS_SRC = cache.FUNCTIONALS_FILE.read_text()


ALL_FUNCTIONALS = {"sasaki_tso3", "sasaki_t2so3", "cubic_tension", "quintic_tension",
                   "min_command", "geodesic"}


def _fingerprints_after(old: str, new: str) -> set[str]:
    """Functionals whose fingerprint changes when ``old`` (once in the file) becomes ``new``."""
    assert FUNCTIONALS_SRC.count(old) == 1, old
    before = cache._fingerprints_of(FUNCTIONALS_SRC)
    after = cache._fingerprints_of(FUNCTIONALS_SRC.replace(old, new))
    assert set(before) == set(after) == ALL_FUNCTIONALS
    return {f for f in before if before[f] != after[f]}


def test_fingerprint_covers_every_functional():
    from sasaki.derive.functionals import FUNCTIONALS, GROUP_FUNCTIONALS

    assert set(cache.functional_fingerprints()) == set(FUNCTIONALS) | set(GROUP_FUNCTIONALS)


def test_editing_one_entry_changes_only_its_fingerprint():
    assert _fingerprints_after("variation_order=3,", "variation_order=4,") == {"cubic_tension"}


def test_a_longer_line_inside_one_entry_changes_only_its_fingerprint():
    changed = _fingerprints_after('name="quintic_tension",', 'name="quintic_tension",  # note')
    assert changed == {"quintic_tension"}


def test_editing_a_helper_changes_the_fingerprints_of_its_users():
    # _Y is read by E^(2) only; _norm2 by every Lagrangian
    changed = _fingerprints_after("zeta[1] + s.inertia.curvature", "zeta[1] - s.inertia.curvature")
    assert changed == {"sasaki_t2so3"}
    changed = _fingerprints_after(
        "return s.inertia.inner(v, v)", "return 2 * s.inertia.inner(v, v)"
    )
    assert changed == ALL_FUNCTIONALS


def test_editing_shared_code_changes_every_fingerprint():
    changed = _fingerprints_after('("eps", "eps1", "eps2")', '("eps", "eps2", "eps1")')
    assert changed == ALL_FUNCTIONALS
    changed = _fingerprints_after("def space(self, inertia", "def space(self, inertia_")
    assert changed == ALL_FUNCTIONALS


# --- the import closure --------------------------------------------------------


def test_import_closure_follows_imports_inside_functions():
    files = {str(p.relative_to(REPO)) for p in cache.import_closure(["sasaki.derive.pipeline"])}
    # pipeline imports tracking inside first_order_system
    assert {"derive/tracking.py", "derive/functionals.py", "sasaki/layouts.py"} <= files
    assert "derive/paper_check/__init__.py" not in files and "derive/codegen/core.py" not in files


def test_import_closure_contains_every_module_that_loads():
    """Importing the entry modules runs no repository file outside the closure."""
    entries = [
        "sasaki.derive.pipeline",
        "sasaki.derive.codegen",
        "sasaki.derive.tracking",
        "sasaki.derive.paper_check",
        "sasaki.derive.theory",
        "sasaki.derive.equations",
    ]
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in entries)
        + "print('\\n'.join(getattr(m, '__file__', None) or '' for m in [*sys.modules.values()]))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    roots = [REPO / d for d in ("derive", "sasaki", "generated", "templates")]
    loaded = {Path(f).resolve() for f in r.stdout.split()}
    loaded = {p for p in loaded if any(p.is_relative_to(d) for d in roots)}
    assert loaded  # the modules do come from this checkout
    assert loaded <= set(cache.import_closure(entries))


# --- which keys change ---------------------------------------------------------

SYSTEMS_OF_CUBIC = {"render cubic", "render cubic_tension", "render tracking_cubic",
                    "render tracking_cubic_plant"}
# on the other groups: the verified forms of cubic_tension, the systems built from them
# and the equations of those groups
GROUP_UNITS_OF_CUBIC = {*(f"group_forms {g}_cubic_tension" for g in ("SE3", "SE2")),
                        *(f"render {g}_{f}" for g in ("se3", "se2")
                          for f in ("cubic", "cubic_tension")),
                        "render se3_tracking_cubic", "group_equations"}


def _changed_units(monkeypatch, perturb_file=None, functional=None, tool=None) -> set[str]:
    before = {u.name: u.key for u in driver.plan()}
    digests, fingerprints, tools = (
        cache.file_digests,
        cache.functional_fingerprints,
        cache.tool_versions,
    )

    def file_digests(paths):
        out = digests(paths)
        if perturb_file in out:
            out[perturb_file] = "edited"
        return out

    def functional_fingerprints():
        out = dict(fingerprints())
        if functional:
            out[functional] = "edited"
        return out

    monkeypatch.setattr(cache, "file_digests", file_digests)
    monkeypatch.setattr(cache, "functional_fingerprints", functional_fingerprints)
    monkeypatch.setattr(
        cache, "tool_versions", lambda: {**tools(), **({tool: "0"} if tool else {})}
    )
    after = {u.name: u.key for u in driver.plan()}
    assert set(after) == set(before)
    return {n for n in before if before[n] != after[n]}


def test_editing_a_functional_changes_its_units_and_the_ones_reading_all(monkeypatch):
    changed = _changed_units(monkeypatch, "derive/functionals.py", "cubic_tension")
    paper = {n for n in changed if n.startswith("paper_check ")}
    # knot_conditions derives the spline functionals, cubic_tension among them
    assert changed - paper == {"normal_forms cubic_tension", "equations", "knot_conditions",
                               *SYSTEMS_OF_CUBIC, *GROUP_UNITS_OF_CUBIC}
    assert len(paper) == len(driver._labels())


def test_editing_a_template_changes_every_render_only(monkeypatch):
    changed = _changed_units(monkeypatch, "templates/c/system.c.jinja")
    assert changed == {f"render {s}" for s in driver.SYSTEM_NAMES}


def test_editing_the_paper_check_changes_its_units_only(monkeypatch):
    changed = _changed_units(monkeypatch, "derive/paper_check/checks.py")
    assert changed == {f"paper_check {lab}" for lab in driver._labels()}


def test_editing_the_theory_check_changes_its_units_only(monkeypatch):
    changed = _changed_units(monkeypatch, "derive/theory/claims.py")
    assert changed == {f"theory_check {lab}" for lab in driver._theory_labels()}


@pytest.mark.parametrize("path", ["derive/engine.py", "sasaki/layouts.py", "derive/cache.py"])
def test_editing_the_engine_or_driver_changes_everything(monkeypatch, path):
    changed = _changed_units(monkeypatch, path)
    theory = {f"theory_check {lab}" for lab in driver._theory_labels()}
    if path == "derive/engine.py":  # the theory check does not use the SO(3) engine
        assert changed == {u.name for u in driver.plan()} - theory
    else:  # layouts: reached by every unit through the lazy exports of sasaki/__init__.py
        assert len(changed) == len(driver.plan())


def test_a_new_sympy_changes_everything(monkeypatch):
    assert len(_changed_units(monkeypatch, tool="sympy")) == len(driver.plan())


def test_heavy_labels_are_labels_of_the_paper_check():
    # a hint only (a label missing from it runs on the other lane), but a
    # renamed label would silently lose its cached derivations
    assert driver.HEAVY_LABELS <= set(driver._labels())


def test_store_round_trip_and_corrupt_entry(tmp_path):
    store = cache.Store(tmp_path)
    assert store.get("k") == (False, None)
    store.put("k", {"a": "b"})
    assert store.get("k") == (True, {"a": "b"})
    (tmp_path / "k.pkl").write_bytes(b"\x80 truncated")
    assert store.get("k") == (False, None)


# --- lanes and cache give the committed bytes -------------------------------------


@pytest.mark.xdist_group("derive")
def test_two_lanes_and_the_cache_give_the_committed_files(tmp_path):
    """cubic_tension on two processes, then its render again from cached normal forms."""
    units = {u.name: u for u in driver.plan()}
    names = ["normal_forms cubic_tension", "render cubic", "paper_check eq: cubic_tension"]
    parallel = driver.execute([units[n] for n in names], {}, 2, lambda *a: None)
    committed = _committed()
    for name, text in parallel["render cubic"].items():
        assert text == committed[name], name
    store = cache.Store(tmp_path)
    store.put(units[names[0]].key, parallel[names[0]])
    hit, nfs = store.get(units[names[0]].key)
    assert hit
    again = driver.execute([units["render cubic"]], {names[0]: nfs}, 1, lambda *a: None)
    assert again["render cubic"] == parallel["render cubic"]
    import json

    verdicts = {r["label"]: r for r in json.loads(committed["paper_check.json"])}
    assert parallel[names[2]] == verdicts["eq: cubic_tension"]


def test_schedule_respects_dependencies_and_pins():
    calls = []

    def record(name, nfs=None):
        calls.append((name, nfs))
        return name.upper()

    def unit(name, deps=(), lane=None, cost=0.0):
        return driver.Unit(f"normal_forms {name}", name, record, (name,), deps, lane, cost)

    units = [
        unit("b", ("normal_forms a",)),
        unit("a", lane=0),
        unit("c", lane=1),
        unit("d", cost=5.0),
        unit("e", cost=9.0),
    ]
    out = driver.execute(units, {}, 1, lambda *a: None)
    assert out == {f"normal_forms {n}": n.upper() for n in "abcde"}
    # one lane: the costliest ready unit first, ties in the given order; b
    # only once a is done, and given a's value
    assert calls == [("e", None), ("d", None), ("a", None), ("b", {"a": "A"}), ("c", None)]


def test_a_lane_keeps_the_families_it_began_while_other_work_is_ready():
    def unit(name, cost, family=None):
        return driver.Unit(name, name, str, (), (), None, cost, family)

    sched = driver._Schedule([unit("a", 9, "X"), unit("b", 8, "X"), unit("c", 1)], 2)
    assert sched.take(0).name == "a"  # lane 0 begins family X
    assert sched.take(1).name == "c"  # not b, the costlier: X is lane 0's
    assert sched.take(1).name == "b"  # nothing else ready: lane 1 is never idle
    assert sched.take(0) is None


def test_the_families_pair_a_tracking_system_with_its_model_error_variant():
    units = {u.name: u for u in driver.plan()}
    fam = {u.family for n, u in units.items() if n.startswith("render tracking_cubic")}
    assert fam == {"tracking cubic"}
    assert units["render se3_cubic"].family == units["render se3_cubic_tension"].family
    assert units["render se3_cubic"].family == "group_forms SE3_cubic_tension"
    assert units["render cubic"].family is None


@pytest.mark.slow
def test_a_family_on_two_lanes_gives_the_committed_files():
    """A tracking system and its variant (one family) on two lanes: the committed bytes."""
    units = {u.name: u for u in driver.plan()}
    names = ["normal_forms cubic_tension", "render tracking_cubic", "render tracking_cubic_plant"]
    out = driver.execute([units[n] for n in names], {}, 2, lambda *a: None)
    committed = _committed()
    for n in names[1:]:
        for name, text in out[n].items():
            assert text == committed[name], name


#: where ``make test``'s check-generated saves the units it derives (``--record``)
CHECK_RECORD = REPO / ".cache" / "derive-check"


@pytest.mark.slow
def test_cold_and_warm_cache_give_the_committed_files(tmp_path):
    """Every unit on two lanes into an empty cache, then every unit from it.

    The cold pass is ``make test``'s check-generated when its store holds every
    unit of this tree (``--check --record``: derived into an empty store, and
    its files matched the committed ones, or make test failed); otherwise, as
    after an edit since, it runs here.
    """
    folder = tmp_path / "cache"
    cold = None
    recorded = cache.Store(CHECK_RECORD)
    if CHECK_RECORD.is_dir() and all(recorded.get(u.key)[0] for u in driver.plan()):
        shutil.copytree(CHECK_RECORD, folder)
    else:
        cold = driver.render_all(lambda *a: None, 2, cache.Store(folder))
    lines: list[str] = []
    warm = driver.render_all(lambda *a: lines.append(" ".join(map(str, a))), 2,
                             cache.Store(folder))
    n = len(driver.plan())
    assert any(f"{n} of {n} units cached, 0 to compute" in ln for ln in lines), lines
    if cold is not None:
        assert warm == cold
    assert cli.check_folder(warm, GENERATED) == []
    # the same derivation against a copy with one byte changed flags that file, no other
    # (this was a second full re-derivation through ``--check``; the CLI's branch on the
    # result is test_check_never_uses_the_cache's, and `make test` runs the real --check)
    shutil.copytree(GENERATED, tmp_path / "g")
    path = tmp_path / "g" / "numpy_quintic.py"
    path.write_text(path.read_text().replace("def ", "def  ", 1))
    problems = cli.check_folder(warm, tmp_path / "g")
    assert len(problems) == 1 and "generated/numpy_quintic.py" in problems[0], problems
