"""``sasaki paper`` / ``simulate`` / ``plan`` / ``scenario show``: outputs and failures."""
from __future__ import annotations

import json
import stat
import subprocess
import sys

import numpy as np
import pytest

from sasaki import scenario as S
from sasaki.cli import main
from sasaki.tracking import SUMMARY_KEYS


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out), "--quiet"]) == 0
    return out


def test_paper_writes_every_output(paper_dir):
    names = {p.name for p in paper_dir.iterdir()}
    for f in (
        "summary.json",
        "summary.md",
        "tracking.npz",
        "tracking_natural_quintic_tension.csv",
        "tracking_cubic.csv",
        "nominal_natural_quintic_tension.npz",
        "nominal_cubic.npz",
        "tracking_errors.png",
        "tracking_errors.pdf",
        "weighted_L2.png",
        "weighted_L2.pdf",
    ):
        assert f in names, f
    assert not [n for n in names if n.endswith(".tmp") or ".tmp." in n]
    # every result file has the permissions of a plain open() (nominal_*.npz included)
    plain = paper_dir.parent / "plain-open-mode"
    plain.write_text("")
    modes = {n: stat.S_IMODE((paper_dir / n).stat().st_mode) for n in names}
    assert set(modes.values()) == {stat.S_IMODE(plain.stat().st_mode)}, modes
    s = json.loads((paper_dir / "summary.json").read_text())
    for nominal in ("natural_quintic_tension", "cubic"):
        assert set(SUMMARY_KEYS) <= set(s[nominal])
        assert all(np.isfinite(s[nominal][k]) for k in SUMMARY_KEYS)
    assert s["scenario"] == S.PAPER.to_dict()
    assert {"sasaki", "numpy", "scipy", "python"} <= set(s["versions"])
    assert all(c["holds"] for c in s["paper_claims"])
    assert s["paper_claims_tested_on"] == "the paper's scenario"
    assert "\n## The paper's claims\n" in (paper_dir / "summary.md").read_text()
    assert (paper_dir / "tracking_errors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (paper_dir / "weighted_L2.pdf").read_bytes()[:5] == b"%PDF-"


def test_csv_and_npz_agree_with_summary(paper_dir):
    s = json.loads((paper_dir / "summary.json").read_text())
    z = np.load(paper_dir / "tracking.npz")
    for nominal in ("natural_quintic_tension", "cubic"):
        t = z[f"{nominal}/t"]
        assert len(t) >= 1001 and t[0] == 0.0 and t[-1] == S.PAPER.T
        assert np.allclose(np.diff(t), t[1] - t[0], rtol=1e-12)
        data = np.genfromtxt(paper_dir / f"tracking_{nominal}.csv", delimiter=",", names=True)
        assert data["u_L2_J"][-1] == s[nominal]["u_L2_J"]
        assert data["M_L2_J"][-1] == s[nominal]["M_L2_J"]
        assert data["eR_J"].max() == s[nominal]["max_eR_J"]
        assert z[f"{nominal}/etau_J"][-1] == s[nominal]["final_etau_J"]


def test_nominal_file_reloads(paper_dir):
    from sasaki.bvp import load_solution

    sol = load_solution(paper_dir / "nominal_natural_quintic_tension.npz")
    s = json.loads((paper_dir / "summary.json").read_text())
    y0 = s["nominal_solutions"]["natural_quintic_tension"]["y0"]
    assert np.allclose(sol.y0, y0, rtol=0, atol=0)


def test_simulate_a_scenario_file(tmp_path):
    text = S.to_toml(S.PAPER).replace('trajectories = ["natural_quintic_tension", "cubic"]',
                                      'trajectories = ["cubic"]')
    text = text.replace("samples = 1001", "samples = 201")
    f = tmp_path / "mine.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(f), "--out", str(out), "--no-plots", "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert "cubic" in s and "natural_quintic_tension" not in s
    assert s["paper_claims"] == []
    assert not (out / "tracking_errors.png").exists()


def test_the_papers_claims_on_another_scenario_say_so(tmp_path, capsys):
    """On a user's scenario the paper's claims are checked but labelled as tested on
    this scenario, in the printed table, summary.md and summary.json alike."""
    mine = S.PAPER.with_(name="mine", samples=401, k_R=4.0)
    f = tmp_path / "mine.toml"
    f.write_text(S.to_toml(mine))
    out = tmp_path / "out"
    assert main(["simulate", "--scenario", str(f), "--out", str(out), "--no-plots"]) == 0
    printed = capsys.readouterr().out.splitlines()
    heading = "The paper's claims, tested on this scenario (not the paper's)"
    at = printed.index(heading + ":")
    verdicts = [line for line in printed if line.strip().startswith(("holds:", "FAILS:"))]
    assert len(verdicts) == 4 and all(printed.index(v) > at for v in verdicts)
    s = json.loads((out / "summary.json").read_text())
    assert s["paper_claims_tested_on"] == "this scenario (not the paper's)"
    assert len(s["paper_claims"]) == 4
    md = (out / "summary.md").read_text()
    assert f"\n## {heading}\n" in md and "\n## The paper's claims\n" not in md


def test_the_paper_with_the_optimum_is_still_the_papers_scenario():
    from sasaki.experiment import is_paper

    assert is_paper(S.PAPER)
    assert is_paper(S.PAPER.with_(nominals=["natural_quintic_tension", "cubic", "min_command"]))
    assert not is_paper(S.PAPER.with_(k_R=4.0))
    assert not is_paper(S.PAPER.with_(samples=101))


def test_bad_scenario_fails_cleanly(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(S.to_toml(S.PAPER).replace("T = 2.0", "T = -2.0"))
    assert main(["simulate", "--scenario", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "maneuver.T must be a finite number > 0, got -2.0" in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_interrupted_run_leaves_no_summary(tmp_path, monkeypatch):
    from sasaki import experiment, plot

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(plot, "figures", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        experiment.run(S.PAPER.with_(nominals=["cubic"], samples=201), tmp_path)
    names = {p.name for p in tmp_path.iterdir()}
    assert "summary.json" not in names and "summary.md" not in names
    assert not [n for n in names if ".tmp" in n]


def test_scenario_show_round_trips(capsys):
    assert main(["scenario", "show", "paper"]) == 0
    out = capsys.readouterr().out
    assert S.loads(out).to_dict() == S.PAPER.to_dict()
    assert main(["scenario", "show", "nope"]) == 2  # bad input


def test_plan_saves_a_solution(tmp_path):
    out = tmp_path / "c.npz"
    assert main(["plan", "--nominal", "cubic", "--out", str(out), "--quiet"]) == 0
    from sasaki.bvp import load_solution

    sol = load_solution(out)
    assert sol.residual_history[-1] <= 1e-10


def test_help_of_every_command():
    """Every command's ``--help``: its usage line, then a description, exit 0."""
    commands = ["paper", "simulate", "optimum", "plan", "check", "derive", "sweep",
                "sweep plot", "build", "scenario show"]
    for cmd in commands:
        r = subprocess.run([sys.executable, "-m", "sasaki.cli", *cmd.split(), "--help"],
                           capture_output=True, text=True)
        assert r.returncode == 0 and r.stderr == "", (cmd, r.stderr)
        assert r.stdout.startswith(f"usage: sasaki {cmd} "), (cmd, r.stdout[:200])
        description = r.stdout.split("\n\n")[1]
        assert not description.startswith(("options:", "positional")), (cmd, r.stdout)
    r = subprocess.run([sys.executable, "-m", "sasaki.cli", "derive", "--help"],
                       capture_output=True, text=True)
    assert "python -m sasaki.derive" in r.stdout  # where its arguments go
    r = subprocess.run([sys.executable, "-m", "sasaki.cli", "scenario", "show", "--help"],
                       capture_output=True, text=True)
    assert "TOML" in r.stdout


def test_progress_only_on_a_terminal(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "sasaki.cli", "simulate", "--scenario", "paper", "--out",
         str(tmp_path), "--no-plots"],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # stderr is a pipe: no progress lines
    assert "u_L2_J" in r.stdout


def test_build_prepares_every_library(capsys, caplog):
    """``sasaki build`` reports each system ready, and leaves each one's library in the
    build cache: building its source again finds it there and compiles nothing."""
    import logging

    from sasaki.backends import build, generated_dir
    from sasaki.layouts import SYSTEM_NAMES

    if not build.have_compiler():
        pytest.skip("no C compiler")
    assert main(["build"]) == 0
    ready = [line.split(":")[0] for line in capsys.readouterr().out.splitlines()
             if line.endswith(" s)") and ": ready (" in line]
    assert ready == list(SYSTEM_NAMES)
    caplog.set_level(logging.INFO, logger="sasaki")
    for name in SYSTEM_NAMES:
        lib = build.build_shared((generated_dir() / f"c_{name}.c").read_text(), f"c_{name}")
        assert lib.is_file() and lib.parent == build.cache_dir(), name
    assert not [r.getMessage() for r in caplog.records if "compiling" in r.getMessage()]


@pytest.mark.slow
def test_summary_matches_the_independent_baseline(paper_dir):
    """benchmarks/paper_baseline.py shares no code with sasaki (hand-written
    equations, solve_bvp at tol 1e-3 in a log chart, spline nominal, CG4 at
    dt = 2e-3): its summary must agree to its own accuracy, ~1e-4."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "paper_baseline.py"
    spec = importlib.util.spec_from_file_location("paper_baseline", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["paper_baseline"] = mod
    spec.loader.exec_module(mod)
    ref = mod.run()
    ours = json.loads((paper_dir / "summary.json").read_text())
    for nominal in ("natural_quintic_tension", "cubic"):
        for k in SUMMARY_KEYS:
            rel = abs(ours[nominal][k] - ref[nominal][k]) / abs(ref[nominal][k])
            assert rel < 1e-4, (nominal, k, rel)
