"""``sasaki plan --waypoints`` and ``sasaki simulate`` on a waypoint scenario, as a user runs them.

Each command runs for real on the shipped ``scenarios/waypoints.toml``; a
mistake ends in one line on stderr and a non-zero exit before any work.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from _cli_helpers import one_line

from sasaki import scenario as S
from sasaki.cli import main

REPO_ROOT = Path(__file__).resolve().parents[1]
SHIPPED = REPO_ROOT / "scenarios" / "waypoints.toml"


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("nominal", ["cubic", "natural_quintic_tension"])
def test_plan_waypoints_writes_solution_samples_and_figure(tmp_path, capsys, nominal):
    from sasaki.spline import load_spline

    out = tmp_path / "spline"
    assert main(["plan", "--waypoints", str(SHIPPED), "--nominal", nominal,
                 "--out", str(out)]) == 0
    stem = f"spline_{nominal}"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"{stem}.{e}" for e in ("npz", "csv", "png", "pdf"))
    assert f"wrote {out / stem}.npz" in capsys.readouterr().out
    assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"

    sol = load_spline(out / f"{stem}.npz")
    sc = S.load(SHIPPED)
    assert sol.problem == S.SPLINES[nominal] and np.array_equal(sol.knots, sc.waypoints.times)
    cols, rows = _read_csv(out / f"{stem}.csv")
    jets = 3 if nominal == "cubic" else 5
    assert cols == ["t", *(f"R{i}{j}" for i in range(3) for j in range(3)),
                    *(f"W{k}_{a}" for k in range(jets) for a in "xyz")]
    assert rows.shape == (sc.samples, len(cols))
    assert np.array_equal(rows[:, 0], np.linspace(0.0, sc.T, sc.samples))
    # %.17g round-trips: the CSV is the saved solution's own samples, exactly
    assert np.array_equal(rows[:, 1:], sol(rows[:, 0]))
    # ... and it meets the file's data: attitudes at the knots (solver residual
    # 1e-10), the pause W0 = 0 at t = 4 and the end velocities
    for t, Ri in zip(sc.waypoints.times, sc.waypoints.rotations):
        row = rows[np.flatnonzero(rows[:, 0] == t)[0]]
        assert np.abs(row[1:10].reshape(3, 3) - Ri).max() < 1e-9, t
    for t, w in ((0.0, [0.8, -0.6, 0.4]), (4.0, [0.0, 0.0, 0.0]), (8.0, [-0.7, 1.1, -0.6])):
        row = rows[np.flatnonzero(rows[:, 0] == t)[0]]
        assert np.abs(row[10:13] - w).max() < 1e-9, t


def test_plan_waypoints_figure_is_reproducible_and_optional(tmp_path):
    """The same spline gives the same PNG bytes (fixed metadata); --no-plots skips it."""
    a, b = tmp_path / "a", tmp_path / "b"
    for out, extra in ((a, []), (b, []), (tmp_path / "c", ["--no-plots"])):
        assert main(["plan", "--waypoints", str(SHIPPED), "--nominal", "cubic", "--out",
                     str(out), "--quiet", *extra]) == 0
    assert (a / "spline_cubic.png").read_bytes() == (b / "spline_cubic.png").read_bytes()
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == [
        "spline_cubic.csv", "spline_cubic.npz"]


def test_plan_waypoints_uses_the_named_backend(tmp_path):
    from sasaki.spline import load_spline

    assert main(["plan", "--waypoints", str(SHIPPED), "--nominal", "cubic", "--backend",
                 "numpy", "--out", str(tmp_path), "--no-plots", "--quiet"]) == 0
    assert load_spline(tmp_path / "spline_cubic.npz").info["backend"] == "numpy"


@pytest.mark.parametrize("argv, code, start", [
    (["--waypoints", "paper"], 2,
     "sasaki plan: ScenarioError: paper: no [[maneuver.waypoints]]"),
    (["--waypoints", str(SHIPPED), "--nominal", "min_command"], 2,
     "sasaki plan: ScenarioError: nominal 'min_command' has no spline"),
    (["--waypoints", "no/such.toml"], 2,
     "sasaki plan: ScenarioError: scenario 'no/such.toml': no such file"),
])
def test_plan_waypoints_mistakes_are_one_line_before_any_work(tmp_path, capsys, no_compute,
                                                              argv, code, start):
    assert main(["plan", *argv, "--out", str(tmp_path / "o")]) == code
    assert one_line(capsys.readouterr().err).startswith(start)
    assert not (tmp_path / "o").exists()


def test_plan_waypoints_bad_out_is_refused(tmp_path, capsys, no_compute):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["plan", "--waypoints", str(SHIPPED), "--out", str(blocker / "o")]) == 2
    assert "which is not a directory" in one_line(capsys.readouterr().err)


def test_plan_waypoints_bad_waypoint_names_it(tmp_path, capsys, no_compute):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHIPPED.read_text().replace("t = 6.0", "t = 3.5"))
    assert main(["plan", "--waypoints", str(bad), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert "maneuver.waypoints[3].t = 3.5 must be greater than waypoints[2].t = 4.0" in line


def test_scenario_and_waypoints_are_exclusive(tmp_path, monkeypatch, capsys, no_compute):
    monkeypatch.chdir(tmp_path)  # the default --out is relative
    with pytest.raises(SystemExit) as e:
        main(["plan", "--waypoints", str(SHIPPED), "--scenario", "paper"])
    assert e.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_simulate_tracks_the_shipped_waypoint_scenario(tmp_path, capsys):
    """Both nominals tracked through the shipped file: a complete run directory
    whose summary gives the knots, and whose nominal files are the splines."""
    from sasaki.spline import load_spline

    out = tmp_path / "run"
    assert main(["simulate", "--scenario", str(SHIPPED), "--out", str(out), "--no-plots"]) == 0
    assert f"wrote {out}/summary.json" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    manifest = json.loads((out / "run.json").read_text())
    for n in ("natural_quintic_tension", "cubic"):
        ns = summary["nominal_solutions"][n]
        assert ns["knots"] == [0.0, 2.0, 4.0, 6.0, 8.0] and ns["residual"] < 1e-10
        assert f"nominal_{n}.npz" in manifest["files"]
        assert load_spline(out / f"nominal_{n}.npz").problem == S.SPLINES[n]
        # the paper's offset (25 deg) is tracked out over 8 s
        assert summary[n]["max_eR_J"] == pytest.approx(0.12285, abs=5e-6)
        assert summary[n]["final_eR_J"] < 2e-3
    # the scenario is recorded as written (its rotation forms too)
    assert summary["scenario"] == S.load(SHIPPED).to_dict()
