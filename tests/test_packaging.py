"""Packaging: the wheel installs only the ``sasaki`` namespace and imports
without the repository on ``sys.path``; the editable install maps
``sasaki.derive`` / ``sasaki.generated`` / ``sasaki.scenarios`` onto the repository's
folders (``make install`` again after pyproject's package-dir changes).

The wheel tests build with pip (build isolation fetches setuptools from the
package index) and create a virtual environment, so they are ``slow``.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

IMPORTS = (
    "import sasaki, sasaki.layouts, sasaki.so3, sasaki.derive, sasaki.generated, sasaki.templates"
)


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 900) -> str:
    proc = subprocess.run(
        cmd, cwd=cwd, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
        timeout=timeout,
    )
    if proc.returncode != 0:
        pytest.fail(
            f"command failed ({proc.returncode}): {' '.join(map(str, cmd))}\n"
            f"--- stdout\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}"
        )
    return proc.stdout


#: Not copied into the build tree: VCS data, environments, build artefacts.
_IGNORE = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "results", "*.egg-info", "__pycache__",
    ".pytest_cache", ".ruff_cache", ".cache",
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory, repo_root, clean_env) -> Path:
    # Build from a copy: an in-tree build would leave build/ in the checkout,
    # and a stale build/lib can leak deleted files into later wheels.
    tmp = tmp_path_factory.mktemp("wheel")
    src, out = tmp / "src", tmp / "dist"
    shutil.copytree(repo_root, src, ignore=_IGNORE)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(out), str(src)],
         cwd=tmp, env=clean_env)
    wheels = sorted(out.glob("sasaki-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.mark.slow
def test_wheel_contains_only_the_sasaki_namespace(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    stray = [n for n in names if not (n.startswith("sasaki/") or n.startswith("sasaki-"))]
    assert not stray, f"files outside sasaki/ in {wheel.name}: {stray}"
    for required in ("sasaki/layouts.py", "sasaki/so3.py", "sasaki/derive/__init__.py",
                     "sasaki/generated/__init__.py", "sasaki/templates/__init__.py",
                     "sasaki/templates/c/kernels/shoot.h", "sasaki/py.typed",
                     "sasaki/scenarios/__init__.py", "sasaki/scenarios/waypoints.toml"):
        assert required in names, f"{required} missing from {wheel.name}"


def _source_modules(repo_root: Path) -> set[str]:
    """Every module of the source tree, as its path inside the wheel."""
    roots = {"sasaki": "sasaki", "derive": "sasaki/derive", "generated": "sasaki/generated",
             "templates": "sasaki/templates", "scenarios": "sasaki/scenarios"}
    out = set()
    for folder, prefix in roots.items():
        for p in (repo_root / folder).rglob("*.py"):
            if "__pycache__" not in p.parts:
                out.add(f"{prefix}/{p.relative_to(repo_root / folder).as_posix()}")
    return out


@pytest.mark.slow
def test_wheel_has_every_module_of_the_source_tree(wheel, repo_root):
    """A subpackage missing from pyproject's explicit package list is caught here."""
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    missing = sorted(_source_modules(repo_root) - names)
    assert not missing, f"modules missing from {wheel.name}: {missing}"


@pytest.mark.slow
def test_wheel_imports_in_a_fresh_venv(wheel, tmp_path, clean_env):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path, env=clean_env)
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "--no-deps", str(wheel)], cwd=tmp_path, env=clean_env)
    _run([str(py), "-m", "pip", "install", "numpy"], cwd=tmp_path, env=clean_env)
    # cwd is a scratch directory and PYTHONPATH is unset, so only the
    # installed wheel can provide these modules.
    where = _run(
        [str(py), "-c", IMPORTS + "; print(sasaki.derive.__file__)"], cwd=tmp_path, env=clean_env
    ).strip()
    assert Path(where).is_relative_to(venv), where
    # the shipped scenarios are built-in names of the installed package
    shown = _run([str(py), "-c", "from sasaki import scenario; "
                  "print(sorted(scenario.BUILTIN)); print(scenario.load('waypoints').T)"],
                 cwd=tmp_path, env=clean_env).split("\n")
    builtins = "['paper', 'se3-auv', 'se3-docking', 'waypoints']"
    assert shown[0] == builtins and float(shown[1]) > 0.0, shown


def test_editable_install_points_into_the_repository(repo_root, tmp_path, clean_env):
    py = repo_root / ".venv" / "bin" / "python"
    if not py.exists():
        pytest.skip("no .venv in the repository (run `make install`)")
    out = _run(
        [str(py), "-c",
         "import sasaki.derive, sasaki.generated, sasaki.scenarios; "
         "print(sasaki.derive.__file__); print(sasaki.generated.__file__); "
         "print(sasaki.scenarios.__file__)"],
        cwd=tmp_path, env=clean_env, timeout=120,
    ).split()
    derive_file, generated_file, scenarios_file = map(Path, out)
    assert derive_file.resolve().parent == (repo_root / "derive").resolve(), derive_file
    assert generated_file.resolve().parent == (repo_root / "generated").resolve(), generated_file
    assert scenarios_file.resolve().parent == (repo_root / "scenarios").resolve(), scenarios_file
