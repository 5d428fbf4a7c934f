"""The command line's exit codes: one map (``sasaki.cli.EXIT_CODES``), every command on it.

Each command is driven as a user would (``python -m sasaki.cli`` in a fresh
process) with one bad input: it must exit 2 (bad usage or input) with one
line on stderr that names what was wrong, before any work.  ``build`` without
a compiler exits as its help says; ``check`` without its report returns the
map's code for a failed computation; ``sasaki --help`` lists the map and
``sasaki --version`` prints the installed version.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _cli_helpers import one_line

import sasaki
from sasaki import cli
from sasaki.scenario import PAPER, to_toml

REPO_ROOT = Path(__file__).resolve().parents[1]


def _cli(*argv: str, env: dict | None = None, cwd: Path | None = None):
    full_env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-m", "sasaki.cli", *argv], capture_output=True,
                          text=True, env=full_env, cwd=cwd, timeout=300)


def _bad_scenario(tmp_path: Path) -> Path:
    """The paper's scenario with a negative actuator time constant."""
    f = tmp_path / "bad.toml"
    f.write_text(to_toml(PAPER).replace("C = 0.75", "C = -0.75"))
    assert "C = -0.75" in f.read_text()
    return f


#: command -> (argv with one bad input, a word the error line must contain)
def _cases(tmp_path: Path) -> dict[str, tuple[list[str], str]]:
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory\n")
    missing = str(tmp_path / "missing.toml")
    return {
        "paper": (["paper", "--out", str(a_file)], str(a_file)),
        "simulate": (["simulate", "--scenario", missing, "--out", str(tmp_path / "o")],
                     missing),
        "optimum": (["optimum", "--scenario", missing, "--out", str(tmp_path / "o")], missing),
        "plan": (["plan", "--scenario", str(_bad_scenario(tmp_path)),
                  "--out", str(tmp_path / "n.npz")], "actuator.C"),
        "plan --nominal": (["plan", "--nominal", "septic"], "septic"),
        "sweep": (["sweep", missing, "--out", str(tmp_path / "o")], missing),
        "sweep plot": (["sweep", "plot", str(tmp_path / "not_a_sweep")], "not_a_sweep"),
        "build": (["build", "--jobs", "3"], "--jobs"),
        "scenario show": (["scenario", "show", "no_such_scenario"], "no_such_scenario"),
        "check": (["check", "extra"], "extra"),
        "no command": ([], "command"),
        "unknown command": (["simulat"], "simulat"),
        "sweep-plot": (["sweep-plot", str(tmp_path)], "sweep plot"),
    }


@pytest.mark.parametrize("case", ["paper", "simulate", "optimum", "plan", "plan --nominal",
                                  "sweep", "sweep plot", "build", "scenario show", "check",
                                  "no command", "unknown command", "sweep-plot"])
def test_a_bad_input_exits_2_with_one_line(tmp_path, case):
    argv, named = _cases(tmp_path)[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    r = _cli(*argv, cwd=tmp_path)
    assert r.returncode == cli.USAGE_ERROR == 2, (r.returncode, r.stderr)
    line = one_line(r.stderr)
    assert named in line, line
    assert line.startswith("sasaki"), line
    assert r.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_derive_without_its_extra_exits_2_with_one_line(monkeypatch, capsys):
    """``sasaki derive`` needs sympy and jinja2: without them, a usage error naming the
    extra (a module set to None in ``sys.modules`` is one ``find_spec`` does not find)."""
    monkeypatch.setitem(sys.modules, "sympy", None)
    assert cli.main(["derive"]) == cli.USAGE_ERROR
    line = one_line(capsys.readouterr().err)
    assert "sympy" in line and "sasaki[derive]" in line


def test_build_without_a_compiler_exits_as_its_help_says(tmp_path):
    r = _cli("build", env={"CC": str(tmp_path / "no_cc")}, cwd=tmp_path)
    assert r.returncode == cli.USAGE_ERROR, r.stderr
    line = one_line(r.stderr)
    assert "compiler" in line and "no_cc" in line
    assert r.stdout == ""
    help_text = " ".join(_cli("build", "--help").stdout.split())
    assert "Without a working C compiler ($CC, default cc) it exits 2" in help_text


def test_check_without_its_report_is_a_failed_computation(tmp_path, monkeypatch, capsys):
    import sasaki.generated

    monkeypatch.setattr(sasaki.generated, "__file__", str(tmp_path / "__init__.py"))
    code = cli.main(["check"])
    assert code == cli.FAILED == 1
    line = one_line(capsys.readouterr().err)
    assert str(tmp_path / "paper_check.md") in line and "sasaki derive" in line


def test_exit_code_maps_each_kind_of_error():
    from sasaki.errors import BVPConvergenceError, MemoryLimitError, ScenarioError

    assert cli.exit_code(KeyboardInterrupt()) == cli.INTERRUPTED == 130
    assert cli.exit_code(ScenarioError("x")) == cli.USAGE_ERROR
    assert cli.exit_code(ImportError("x")) == cli.USAGE_ERROR
    assert issubclass(MemoryLimitError, ValueError)
    assert cli.exit_code(BVPConvergenceError("x")) == cli.FAILED
    assert cli.exit_code(FloatingPointError("x")) == cli.FAILED
    assert cli.exit_code(OSError("x")) == cli.FAILED


def test_help_lists_the_exit_codes():
    r = _cli("--help")
    assert r.returncode == 0
    status = r.stdout.split("exit status (every command):")[1]
    codes = [int(line.split()[0]) for line in status.splitlines()
             if line.strip() and line.strip().split()[0].isdigit()]
    assert codes == [0, 1, 2, 130, 143]
    assert set(codes) == set(cli.EXIT_CODES)
    for word in ("failed", "bad usage", "interrupted", "terminated"):
        assert word in status


def test_version_is_the_installed_version():
    r = _cli("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"sasaki {sasaki.__version__}"
    assert sasaki.__version__[0].isdigit()


def test_sweep_plot_is_one_command():
    """``sasaki sweep plot`` is the command; the help lists no second spelling."""
    r = _cli("--help")
    listed = [line.split()[0] for line in r.stdout.splitlines()
              if line.startswith("    ") and line.split()]
    assert "sweep-plot" not in r.stdout
    assert listed.count("sweep") == 2  # `sweep` and `sweep plot`
    r = _cli("sweep", "plot", "--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: sasaki sweep plot ")


@pytest.mark.parametrize("how, code", [("kill -TERM $$", 143), ("kill -INT $$", 130),
                                       ("exit 2", 2), ("exit 7", 1)])
def test_derive_passes_on_the_derivations_end_on_the_map(tmp_path, monkeypatch, how, code):
    """``sasaki derive`` runs ``python -m sasaki.derive`` (here a stand-in interpreter that
    ends as told): a signal or an exit status off the map becomes the map's code."""
    fake = tmp_path / "python"
    fake.write_text(f"#!/bin/sh\n{how}\n")
    fake.chmod(0o755)
    monkeypatch.setattr(sys, "executable", str(fake))
    assert cli.main(["derive"]) == code
