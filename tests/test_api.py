"""The public namespace: ``sasaki.<name>`` for every solver, data type and error."""
from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import sasaki

REPO = Path(__file__).resolve().parents[1]

#: what the namespace must offer (beside the error classes, checked apart)
PUBLIC = ("load_system", "integrate", "solve_bvp", "solve_spline", "solve_min_command",
          "simulate", "Scenario", "load_scenario", "BVPSolution", "SplineSolution",
          "Quaternion", "__version__")


def _run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, cwd=REPO).stdout


def test_import_is_light():
    out = _run("import sys, sasaki; print(sorted(m for m in sys.modules "
               "if m.split('.')[0] in ('scipy', 'matplotlib', 'sasaki')))")
    assert out.strip() == "['sasaki']"


def test_reading_a_solver_imports_it():
    out = _run("import sys, sasaki; sasaki.solve_bvp; print('sasaki.bvp' in sys.modules)")
    assert out.strip() == "True"


@pytest.mark.parametrize("name", PUBLIC)
def test_public_names_are_exported(name):
    assert name in sasaki.__all__
    assert name in dir(sasaki)


@pytest.mark.parametrize("name", sorted(set(sasaki.__all__)))
def test_every_exported_name_resolves(name):
    value = getattr(sasaki, name)
    assert value is not None
    if name != "__version__":
        assert getattr(value, "__name__", name) in (name, "load")  # load_scenario is load


def test_exports_are_the_modules_objects():
    from sasaki import bvp, ocp, scenario, so3, spline, tracking

    assert sasaki.solve_bvp is bvp.solve_bvp
    assert sasaki.solve_spline is spline.solve_spline
    assert sasaki.solve_min_command is ocp.solve_min_command
    assert sasaki.simulate is tracking.simulate
    assert sasaki.load_scenario is scenario.load
    assert sasaki.Quaternion is so3.Quaternion
    assert sasaki.load_scenario("paper") is scenario.PAPER


def test_every_error_class_is_exported():
    import inspect

    from sasaki import errors

    classes = {n for n, c in vars(errors).items()
               if inspect.isclass(c) and issubclass(c, BaseException)
               and c.__module__ == errors.__name__}
    assert classes and classes <= set(sasaki.__all__)
    for name in ("OCPConvergenceError", "SpecError", "StoreError", "OutputPathError",
                 "StaleLibraryError"):
        assert issubclass(getattr(sasaki, name), Exception)


def test_unknown_name_raises_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="'no_such_solver'"):
        sasaki.no_such_solver  # noqa: B018


def test_version_is_the_distributions():
    from importlib import metadata

    assert sasaki.__version__ == metadata.version("sasaki")
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    assert sasaki.__version__ == pyproject["project"]["version"]


def test_version_from_pyproject_when_not_installed():
    # as a source tree on sys.path that no installed distribution describes
    code = ("import importlib.metadata as m\n"
            "def missing(name):\n"
            "    raise m.PackageNotFoundError(name)\n"
            "m.version = missing\n"
            "import sasaki\n"
            "print(sasaki.__version__)\n")
    out = _run(code)
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    assert out.strip() == pyproject["project"]["version"]


def test_every_sasaki_error_derives_from_sasaki_error():
    from sasaki import errors

    for name in errors.__all__:
        cls = getattr(errors, name)
        if issubclass(cls, Exception) and not issubclass(cls, Warning):
            assert issubclass(cls, sasaki.SasakiError), name
    assert issubclass(sasaki.OCPConvergenceError, sasaki.SasakiError)


def test_input_errors_stay_value_errors():
    assert issubclass(sasaki.InputError, ValueError)
    assert issubclass(sasaki.ScenarioError, sasaki.InputError)
    assert issubclass(sasaki.ConvergenceError, RuntimeError)
    assert issubclass(sasaki.BVPConvergenceError, sasaki.ConvergenceError)
    assert issubclass(sasaki.AccuracyError, FloatingPointError)
    assert issubclass(sasaki.CompilationError, RuntimeError)


def test_one_except_catches_a_bad_scenario_and_a_failed_solve():
    import numpy as np

    with pytest.raises(sasaki.SasakiError, match="no_such_scenario"):
        sasaki.load_scenario("no_such_scenario")
    # a budget no solve fits in: the ladder stops before its first step, on any machine
    with pytest.raises(sasaki.SasakiError, match="time limit"):
        sasaki.solve_bvp("cubic", T=1.0, R0=np.eye(3), RT=[0.1, 0.2, 3.0], Omega0=np.zeros(3),
                         OmegaT=np.zeros(3), J=np.eye(3), time_limit=1e-9)


# one home each: the derive cache writes through sasaki.fileio


def test_derive_cache_write_is_atomic_and_leaves_no_temporary(tmp_path):
    from sasaki.derive import cache

    store = cache.Store(tmp_path)
    store.put("a", {"x": 1})
    assert store.get("a") == (True, {"x": 1})
    blocked = tmp_path / "b.pkl"  # a directory where the entry goes: the rename fails
    blocked.mkdir()
    (blocked / "keep").write_text("")
    with pytest.raises(OSError):
        store.put("b", 2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pkl", "b.pkl"]
    assert store.get("a") == (True, {"x": 1})


def test_derive_cache_clear_removes_stray_temporaries(tmp_path):
    from sasaki.derive import cache

    store = cache.Store(tmp_path)
    store.put("a", 1)
    strays = [".a.0123456789ab.tmp.pkl", ".a.pkl.4242.tmp"]  # fileio's form, the earlier one
    for name in [*strays, "notes.txt"]:
        (tmp_path / name).write_bytes(b"")
    store.clear()
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_type_checkers_see_the_same_exports():
    import ast

    tree = ast.parse(Path(sasaki.__file__).read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If)
                 and getattr(n.test, "id", "") == "TYPE_CHECKING")
    seen = {a.asname: (f"sasaki.{n.module}", a.name) for n in block.body for a in n.names}
    assert seen == sasaki._EXPORTS


# one home each: the connection nabla in sasaki.so3


def _old_nabla(J, Jinv, a, b):
    """The formula sasaki.command held before so3 became the connection's home."""
    Ja, Jb = a @ J.T, b @ J.T
    return 0.5 * (np.cross(a, b) - (np.cross(Ja, b) + np.cross(Jb, a)) @ Jinv.T)


def _random_inertia(rng):
    A = rng.normal(size=(3, 3))
    return A @ A.T + 0.1 * np.eye(3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nabla_is_the_earlier_formula_bit_for_bit(seed):
    from sasaki import command, so3

    rng = np.random.default_rng(seed)
    J = _random_inertia(rng)
    a, b = rng.normal(size=(2, 200, 3))
    old = _old_nabla(J, np.linalg.inv(J), a, b)
    assert np.array_equal(so3.nabla(J, a, b), old)
    assert not hasattr(command, "nabla")  # the connection has one runtime home, so3
    # the feed-forward command, as it was computed
    W2 = rng.normal(size=(200, 3))
    C, K = 0.75, 0.15
    old_M = (C * (W2 - old) + b) @ J.T / K
    assert np.array_equal(command.command(J, C, K, a, b, W2), old_M)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nabla_matrix_is_vectorised_over_leading_axes(seed):
    from sasaki import so3

    rng = np.random.default_rng(seed)
    J = _random_inertia(rng)
    a, b = rng.normal(size=(2, 4, 5, 3))
    N = so3.nabla_matrix(J, a)
    assert N.shape == (4, 5, 3, 3)
    for i in np.ndindex(4, 5):  # each matrix bit for bit the one of its vector alone
        assert np.array_equal(N[i], so3.nabla_matrix(J, a[i]))
    Nb = (N @ b[..., None])[..., 0]
    np.testing.assert_allclose(Nb, so3.nabla(J, a, b), rtol=0, atol=1e-13 * np.abs(Nb).max())
    assert so3.nabla(J, a[0, 0], b).shape == (4, 5, 3)  # leading axes broadcast


# one registry of code targets


def test_render_renders_exactly_the_registered_targets(monkeypatch):
    import _toy_systems as toys

    from sasaki.derive import codegen
    from sasaki.derive.codegen import targets

    data = codegen.prepare(toys.toy_system("cubic_tension"))
    base = codegen.render(data.system, data)
    assert list(base) == ["numpy_cubic_tension.py", "c_cubic_tension.c", "c_cubic_tension.h"]

    class Copy(targets.NumpyTarget):  # a second numpy module under another name
        def files(self, name):
            return [(self.config.template, f"copy_{name}.py")]

    monkeypatch.setitem(targets.TARGETS, "copy", Copy)
    out = codegen.render(data.system, data)
    assert list(out) == [*base, "copy_cubic_tension.py"]
    assert {k: out[k] for k in base} == base
    assert out["copy_cubic_tension.py"] == base["numpy_cubic_tension.py"]
    monkeypatch.delitem(targets.TARGETS, "c")
    assert list(codegen.render(data.system, data)) == [
        "numpy_cubic_tension.py", "copy_cubic_tension.py"]


# the package's data: py.typed and the shipped scenarios


def test_package_is_typed():
    from importlib import resources

    assert resources.files("sasaki").joinpath("py.typed").is_file()


def test_shipped_scenarios_are_built_in():
    from sasaki import scenario

    shipped = sorted(p.stem for p in (REPO / "scenarios").glob("*.toml"))
    assert shipped and set(shipped) <= set(scenario.BUILTIN)
    for name in shipped:
        assert sasaki.load_scenario(name) == scenario.load(REPO / "scenarios" / f"{name}.toml")
    assert sasaki.load_scenario("waypoints").waypoints is not None


def test_cli_shows_a_shipped_scenario_from_any_folder(tmp_path):
    from sasaki import scenario

    proc = subprocess.run([sys.executable, "-m", "sasaki.cli", "scenario", "show", "waypoints"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert scenario.loads(proc.stdout) == scenario.BUILTIN["waypoints"]


# the bit-identity harness (benchmarks/bit_identity.py): its comparison


def _harness():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bit_identity",
                                                  REPO / "benchmarks" / "bit_identity.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bit_identity_compare_reports_every_difference(tmp_path, capsys):
    import json

    bi = _harness()
    case = {"ok": True, "states_sha256": "aa", "stages": [{"stage": "newton", "iterations": 5}]}
    a = {"cases": {"p/one": case, "p/two": case}}
    b = {"cases": {"p/one": {**case, "states_sha256": "ab"},
                   "p/two": {**case, "stages": [{"stage": "newton", "iterations": 6}]},
                   "p/three": case}}
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    assert bi.main(["--compare", str(pa), str(pa)]) == 0
    assert "0 difference(s)" in capsys.readouterr().out
    assert bi.main(["--compare", str(pa), str(pb)]) == 1
    out = capsys.readouterr().out
    assert "p/one: states_sha256" in out and "p/two: stages" in out
    assert "p/three: only in B" in out and "3 difference(s)" in out


def test_bit_identity_stage_records_leave_out_the_wall_time():
    from sasaki.bvp.stages import Stage, StageRecord

    bi = _harness()
    r = StageRecord(Stage.NEWTON, 1.25, float("nan"), True, 3, 2, iterations=7, c_status=(0,))
    d = bi._stage_json(r)
    assert "seconds" not in d and d["stage"] == "newton" and d["residual"] is None
    assert d == bi._stage_json(StageRecord(Stage.NEWTON, 9.5, float("nan"), True, 3, 2,
                                           iterations=7, c_status=(0,)))
