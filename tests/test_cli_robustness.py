"""The command line as a careless or hostile user drives it: backends, output paths, Ctrl-C.

Every mistake must end in one line on stderr and a non-zero exit code before
any computing; nothing may be left behind (no temporary files, no result of
another run that looks like this one).
"""
from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _cli_helpers import one_line

from sasaki import experiment
from sasaki import scenario as S
from sasaki.backends import build
from sasaki.cli import main

REPO_ROOT = Path(__file__).resolve().parents[1]
#: a scenario that runs in well under a second (both nominals, coarse samples)
QUICK = S.PAPER.with_(samples=101)


def _cli(*argv: str, env: dict | None = None, cwd: Path | None = None):
    full_env = {**os.environ, "PYTHONPATH": str(REPO_ROOT), **(env or {})}
    return subprocess.run([sys.executable, "-m", "sasaki.cli", *argv], capture_output=True,
                          text=True, env=full_env, cwd=cwd, timeout=300)


# ---------------------------------------------------------------------------
# --backend is the backend of every step, or refused up front
# ---------------------------------------------------------------------------
def test_backend_c_without_a_compiler_is_refused_before_any_work(tmp_path, monkeypatch,
                                                                 capsys, no_compute):
    out = tmp_path / "o"
    r = _cli("paper", "--backend", "c", "--out", str(out), env={"CC": "/nonexistent"})
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    assert "--backend c" in line and "compiler" in line
    assert "numpy backend" not in r.stderr  # no fallback message for an explicit choice
    assert not out.exists() and r.stdout == ""
    # in process, with every solve a test failure: the refusal comes before the work
    monkeypatch.setenv("CC", "/nonexistent")
    assert main(["paper", "--backend", "c", "--out", str(out)]) == 2
    assert "compiler" in one_line(capsys.readouterr().err)
    assert not out.exists()


def test_sasaki_backend_c_without_a_compiler_is_refused(tmp_path):
    r = _cli("plan", "--out", str(tmp_path / "n.npz"),
             env={"CC": "/nonexistent", "SASAKI_BACKEND": "c"})
    assert r.returncode == 2, r.stderr
    assert "SASAKI_BACKEND=c" in one_line(r.stderr)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_one_backend_for_every_solve_and_simulation(monkeypatch, backend):
    """Every system the run loads (two boundary problems, two tracking systems)
    uses the same backend: the named one, or what ``auto`` resolves to once."""
    import sasaki.dynamics
    from sasaki.backends import resolve_backend

    loads = []
    real = sasaki.dynamics.load_system

    def spy(name, backend="auto", directory=None):
        loads.append((name, backend))
        return real(name, backend, directory)

    monkeypatch.setattr(sasaki.dynamics, "load_system", spy)
    experiment.run(QUICK.with_(nominals=["natural_quintic_tension", "cubic"]), None,
                   backend=backend)
    expected = "numpy" if backend == "numpy" else resolve_backend("auto")
    assert len(loads) >= 4
    assert {b for _, b in loads} == {expected}, loads


def test_plan_uses_the_named_backend(tmp_path):
    from sasaki.bvp import load_solution

    out = tmp_path / "c.npz"
    assert main(["plan", "--nominal", "cubic", "--backend", "numpy", "--out", str(out),
                 "--quiet"]) == 0
    assert load_solution(out).info["backend"] == "numpy"


def test_fallback_notice_is_one_line(tmp_path):
    r = _cli("plan", "--nominal", "cubic", "--out", str(tmp_path / "n.npz"),
             env={"CC": "/nonexistent", "SASAKI_BACKEND": "auto"})
    assert r.returncode == 0, r.stderr
    line = one_line(r.stderr)
    assert line.startswith("sasaki plan: no C compiler") and "numpy backend" in line


def test_bad_sasaki_backend_is_one_line(tmp_path):
    r = _cli("paper", "--out", str(tmp_path / "o"), env={"SASAKI_BACKEND": "gpu"})
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert "SASAKI_BACKEND" in line and "'gpu'" in line and "auto, c, numpy" in line


# ---------------------------------------------------------------------------
# output locations: checked before computing, one line, nothing left behind
# ---------------------------------------------------------------------------
def _unwritable_dir(tmp_path: Path) -> Path:
    """An existing directory in which no file can be created."""
    if os.geteuid() != 0:
        d = tmp_path / "ro"
        d.mkdir()
        d.chmod(0o500)
        return d
    if Path("/proc").is_dir():  # root may write anywhere on a normal file system
        return Path("/proc")
    pytest.skip("no unwritable directory for root")


def _dir_mistakes(tmp_path: Path) -> dict[str, str]:
    f = tmp_path / "a_file"
    f.write_text("keep me\n")
    return {
        "existing file": str(f),
        "under a file": str(f / "sub"),
        "empty string": "",
        "unwritable": str(_unwritable_dir(tmp_path) / "results"),
        "unwritable itself": str(_unwritable_dir(tmp_path)),
    }


@pytest.mark.parametrize("command", ["paper", "simulate"])
@pytest.mark.parametrize("mistake", ["existing file", "under a file", "empty string",
                                     "unwritable", "unwritable itself"])
def test_bad_out_dir_is_refused_before_computing(tmp_path, monkeypatch, capsys, no_compute,
                                                 command, mistake):
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    out = _dir_mistakes(tmp_path)[mistake]
    # an explicit backend: without a compiler, auto adds its one-line fallback notice
    argv = [command, "--out", out, "--quiet", "--backend", "numpy"]
    if command == "simulate":
        argv += ["--scenario", "paper"]
    assert main(argv) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"sasaki {command}: ")
    assert list(work.iterdir()) == []  # nothing written into the current directory
    assert (tmp_path / "a_file").read_text() == "keep me\n"
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name]


@pytest.mark.parametrize("mistake", ["directory", "under a file", "empty string", "unwritable"])
def test_bad_plan_out_is_refused_before_computing(tmp_path, monkeypatch, capsys, no_compute,
                                                  mistake):
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    (work / "d").mkdir()
    f = tmp_path / "a_file"
    f.write_text("")
    out = {
        "directory": "d",
        "under a file": str(f / "n.npz"),
        "empty string": "",
        "unwritable": str(_unwritable_dir(tmp_path) / "n.npz"),
    }[mistake]
    assert main(["plan", "--out", out, "--quiet", "--backend", "numpy"]) == 2
    one_line(capsys.readouterr().err)
    assert [p.name for p in work.iterdir()] == ["d"]
    assert list((work / "d").iterdir()) == []


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_manifest_lists_exactly_this_runs_files(tmp_path):
    out = tmp_path / "o"
    experiment.run(QUICK, out, plots=True)
    first = json.loads((out / "run.json").read_text())
    import sasaki

    assert first["sasaki"] == sasaki.__version__
    names = {p.name for p in out.iterdir()} - {"run.json"}
    assert set(first["files"]) == names
    assert {"tracking_errors.png", "weighted_L2.pdf", "summary.json"} <= names
    assert all(_sha(out / n) == h for n, h in first["files"].items())

    # a user's note, and an old-run file the user edited since: both are not ours to remove
    (out / "notes.txt").write_text("mine\n")
    (out / "weighted_L2.png").write_bytes(b"edited by hand")
    experiment.run(QUICK, out, plots=False)
    second = json.loads((out / "run.json").read_text())
    left = {p.name for p in out.iterdir()}
    assert "tracking_errors.png" not in left and "tracking_errors.pdf" not in left
    assert "weighted_L2.pdf" not in left
    assert {"notes.txt", "weighted_L2.png"} <= left
    assert set(second["files"]) == left - {"run.json", "notes.txt", "weighted_L2.png"}
    assert all(_sha(out / n) == h for n, h in second["files"].items())


def test_interrupted_rerun_does_not_look_complete(tmp_path, monkeypatch):
    from sasaki import plot

    out = tmp_path / "o"
    experiment.run(QUICK, out, plots=False)
    assert (out / "run.json").exists() and (out / "summary.json").exists()

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plot, "figures", interrupt)
    with pytest.raises(KeyboardInterrupt):
        experiment.run(QUICK.with_(samples=201), out, plots=True)
    names = {p.name for p in out.iterdir()}
    assert "run.json" not in names and "summary.json" not in names
    assert not [n for n in names if ".tmp" in n]


# ---------------------------------------------------------------------------
# Ctrl-C
# ---------------------------------------------------------------------------
def test_ctrl_c_during_paper(tmp_path):
    out = tmp_path / "o"
    work = tmp_path / "cwd"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    # an explicit backend: without a compiler, auto adds its fallback notice to stderr
    backend = "c" if build.have_compiler() else "numpy"
    # SIGINT as at a terminal: a shell without job control starts background jobs with
    # it ignored, and Python keeps an ignored SIGINT ignored (the run then finishes)
    proc = subprocess.Popen([sys.executable, "-m", "sasaki.cli", "paper", "--out", str(out),
                             "--backend", backend],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=work,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # the command creates --out once its checks pass, just before it computes
    deadline = time.monotonic() + 120
    while not out.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, (proc.returncode, stderr)
    assert one_line(stderr) == "sasaki paper: interrupted"
    assert stdout == ""
    assert not (out / "summary.json").exists() and not (out / "run.json").exists()
    for d in (out, work):
        assert not [p.name for p in d.iterdir() if ".tmp" in p.name], list(d.iterdir())


def test_ctrl_c_in_process(tmp_path, monkeypatch, capsys):
    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(experiment, "plan", interrupt)
    assert main(["simulate", "--scenario", "paper", "--out", str(tmp_path / "o")]) == 130
    assert one_line(capsys.readouterr().err) == "sasaki simulate: interrupted"


# ---------------------------------------------------------------------------
# small things
# ---------------------------------------------------------------------------
def test_check_help_has_a_description():
    r = _cli("check", "--help")
    assert r.returncode == 0
    paragraphs = r.stdout.split("\n\n")
    assert paragraphs[0].startswith("usage: sasaki check")
    assert not paragraphs[1].startswith("options"), r.stdout
    assert "paper_check.md" in paragraphs[1]


def test_non_utf8_scenario_is_one_line(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes(S.to_toml(S.PAPER).encode() + "# café\n".encode("latin-1"))
    r = _cli("simulate", "--scenario", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2  # bad input
    line = one_line(r.stderr)
    assert "ScenarioError" in line and str(f) in line and "UTF-8" in line


@pytest.mark.skipif(not build.have_compiler(), reason="no C compiler")
def test_compile_errors_are_one_line(tmp_path, monkeypatch, capsys):
    """A compiler that runs but fails prints its command, not its whole stderr."""
    from sasaki.errors import CompilationError

    def broken(*a, **k):
        raise CompilationError(["cc", "x.c"], "x.c:1: error: one\nx.c:2: error: two\n")

    monkeypatch.setattr(experiment, "plan", broken)
    assert main(["paper", "--out", str(tmp_path / "o")]) == 1
    assert "CompilationError" in one_line(capsys.readouterr().err)


@pytest.mark.skipif(not build.have_compiler(), reason="no C compiler")
def test_a_compile_is_announced_once_with_its_cache_path(tmp_path, monkeypatch, caplog):
    """A first compile says at INFO (``sasaki`` logger) what it compiles and where the
    library is cached; a second load of the same source finds it and says nothing."""
    import logging

    monkeypatch.setenv("SASAKI_CACHE_DIR", str(tmp_path / "cache"))
    caplog.set_level(logging.INFO, logger="sasaki")
    source = "int sasaki_answer(void) { return 42; }\n"
    lib = build.build_shared(source, "c_announced")
    notices = [r for r in caplog.records if r.getMessage().startswith("compiling ")]
    assert len(notices) == 1, [r.getMessage() for r in caplog.records]
    assert notices[0].levelno == logging.INFO
    message = notices[0].getMessage()
    assert "c_announced" in message and str(lib) in message
    assert str(tmp_path / "cache") in message
    caplog.clear()
    assert build.build_shared(source, "c_announced") == lib
    assert not [r for r in caplog.records if r.getMessage().startswith("compiling ")]
