"""SE(3) tracking scenarios: the schema, the built-ins, ``simulate`` and the reduction to SO(3).

* the reduction: the paper's scenario lifted to SE(3) (no translation,
  ``I = diag(J, m I3)``) gives the SO(3) experiment's cumulative L2 norms of
  ``u`` and ``M`` to 1e-9, on the same steps, the saturation active;
* the built-ins ``se3-docking`` and ``se3-auv`` round-trip through TOML, and
  their closed loops start at the stated offset and the errors decay from it;
* the schema's errors: a key of one group on the other, an unknown key, a
  nominal without an SE(3) loop, a metric that is not positive definite.

The numpy backend throughout (the C of the SE(3) loops takes minutes to build).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from sasaki import scenario as sc
from sasaki.errors import ScenarioError
from sasaki.experiment import plan
from sasaki.tracking import SE3_SUMMARY_KEYS, simulate

Z = [0.0, 0.0, 0.0]
NOMINALS = ("cubic", "natural_quintic_tension")


def _lifted(m: float = 2.5) -> sc.Scenario:
    """The paper's scenario on SE(3): at rest in position, ``I = diag(J, m I3)``."""
    return sc.PAPER.with_(group="SE3", m=m, p0=Z, pT=Z, V0=Z, VT=Z, k_p=3.0, k_v=2.0,
                          offset_position=Z, offset_V=Z, force0=Z)


def test_the_lifted_metric_is_the_block_diagonal_one():
    I = _lifted().metric  # noqa: E741
    assert np.array_equal(I[:3, :3], sc.PAPER.J) and np.array_equal(I[3:, 3:], 2.5 * np.eye(3))
    assert not I[:3, 3:].any()


@pytest.mark.parametrize("nominal", [*NOMINALS, "min_command"])
def test_paper_lifted_to_se3_has_the_so3_norms(nominal):
    se3 = _lifted()
    r3 = simulate(sc.PAPER, nominal, plan(sc.PAPER, nominal, "numpy").y0, "numpy")
    r6 = simulate(se3, nominal, plan(se3, nominal, "numpy").y0, "numpy")
    assert r6.states.shape == (sc.PAPER.samples, r6.states.shape[1]) and r6.t.shape == r3.t.shape
    for k in ("u_L2", "M_L2"):
        assert np.abs(r6.norms[k] - r3.norms[k]).max() < 1e-9
    assert abs(r6.summary()["u_L2_I"] - r3.summary()["u_L2_J"]) < 1e-9
    assert abs(r6.summary()["M_L2_I"] - r3.summary()["M_L2_J"]) < 1e-9
    # the saturation was active, and its switches were located alike
    assert r3.switches and len(r6.switches) == len(r3.switches)
    assert np.abs(np.subtract(r6.switches, r3.switches)).max() < 1e-9
    # no translation ever: the position error and the force stay zero
    assert np.abs(r6.outputs["ep"]).max() < 1e-12 and np.abs(r6.outputs["M"][:, 3:]).max() < 1e-12


@pytest.mark.parametrize("name", ["se3-docking", "se3-auv"])
def test_builtin_round_trips_through_toml(name):
    s = sc.builtin(name)
    assert s.group == "SE3" and set(s.nominals) == set(NOMINALS)
    text = sc.to_toml(s)
    assert 'group = "SE3"' in text
    back = sc.loads(text, name)
    assert back == s and sc.to_toml(back) == text
    assert sc.loads(sc.to_toml(s.with_(k_p=7.0))).k_p == 7.0


def test_auv_couples_rotation_and_translation():
    """The AUV's offset puts the reference point off the centre of mass: the metric
    couples omega and v; its added mass makes the translational block anisotropic."""
    I = sc.builtin("se3-auv").metric  # noqa: E741
    assert np.abs(I[:3, 3:]).max() > 0.5
    eig = np.linalg.eigvalsh(I[3:, 3:])
    assert eig.max() / eig.min() > 2.0


def test_so3_scenarios_have_no_group_key():
    assert "group" not in sc.to_toml(sc.PAPER) and "group" not in sc.PAPER.to_dict()["vehicle"]
    doc = sc.PAPER.to_dict()
    doc["vehicle"]["group"] = "SO3"
    assert sc._from_tables(doc) == sc.PAPER


def _se3_doc() -> dict:
    return sc.builtin("se3-docking").to_dict()


@pytest.mark.parametrize("edit, match", [
    (lambda d: d["vehicle"].update(group="SE2"), r"vehicle.group must be one of \['SO3', 'SE3'\]"),
    (lambda d: d.update(plant={"C": 0.9, "Jp": 1.0}), r"unknown key\(s\) \['Jp'\] in \[plant\]"),
    (lambda d: d["maneuver"].update(waypoints=[]), r"maneuver.waypoints is SO\(3\)-only"),
    (lambda d: d["vehicle"].update(colour="red"), r"unknown key\(s\) \['colour'\] in \[vehicle\]"),
    (lambda d: d["vehicle"].pop("m"), r"missing vehicle.m \(mass \(kg\), > 0\)"),
    (lambda d: d["nominal"].update(trajectories=["geodesic"]),
     r"nominal.trajectories must be distinct names from \['cubic', 'min_command', "
     r"'natural_quintic_tension'\] \(the nominals with an SE\(3\) closed loop\)"),
    (lambda d: d["vehicle"].update(added_mass=(-20 * np.eye(3)).tolist()),
     r"vehicle: the SE\(3\) metric .* must be positive definite"),
    (lambda d: d["vehicle"].update(added_mass=[[0, 1, 0], [0, 0, 0], [0, 0, 0]]),
     r"vehicle.added_mass must be symmetric"),
    (lambda d: d["maneuver"].update(p0=[1.0, 2.0]), r"maneuver.p0"),
])
def test_se3_schema_errors(edit, match):
    doc = _se3_doc()
    edit(doc)
    with pytest.raises(ScenarioError, match=match):
        sc._from_tables(doc, "s.toml")


@pytest.mark.parametrize("table, key", [("vehicle", "m"), ("controller", "k_p"),
                                        ("maneuver", "pT"), ("initial_offset", "force")])
def test_an_se3_key_on_so3_says_so(table, key):
    doc = sc.PAPER.to_dict()
    doc[table][key] = 1.0
    with pytest.raises(ScenarioError, match=rf"{table}.{key} is SE\(3\)-only \(set "
                                            r'vehicle.group = "SE3"\)'):
        sc._from_tables(doc, "s.toml")


@pytest.mark.parametrize("name", ["se3-docking", "se3-auv"])
def test_builtin_errors_decay_from_the_initial_offset(name):
    s = sc.builtin(name)
    r = simulate(s, "natural_quintic_tension", plan(s, "natural_quintic_tension", "numpy").y0,
                 "numpy")
    assert r.error_estimate < 1e-6
    eR, ep = np.linalg.norm(r.outputs["eR"], axis=1), np.linalg.norm(r.outputs["ep"], axis=1)
    # the start is the stated offset: Lee's error of a rotation by a about n is sin(a) n,
    # and e_p = R^T (p - p_d) = R_off^T p_off
    assert abs(eR[0] - math.sin(math.radians(s.offset_angle_deg))) < 1e-12
    assert abs(ep[0] - np.linalg.norm(s.offset_position)) < 1e-12
    assert eR[-1] < eR[0] / 10 and ep[-1] < ep[0] / 10
    row = r.summary()
    assert tuple(row) == SE3_SUMMARY_KEYS
    assert row["final_ep_I"] < row["max_ep_I"] / 10 and row["final_eR_I"] < row["max_eR_I"] / 10


def test_cli_simulate_writes_the_se3_table_csv_and_figures(tmp_path):
    out, toml = tmp_path / "run", tmp_path / "docking.toml"
    # one nominal keeps the run short; the table's columns are the same
    toml.write_text(sc.to_toml(sc.builtin("se3-docking").with_(nominals=("cubic",))))
    p = subprocess.run([sys.executable, "-m", "sasaki.cli", "simulate", "--scenario",
                        str(toml), "--backend", "numpy", "--out", str(out)],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "final_ep_I" in p.stdout and p.stderr.strip() == ""
    summary = json.loads((out / "summary.json").read_text())
    for n in ("cubic",):
        assert set(SE3_SUMMARY_KEYS) <= set(summary[n])
        header = (out / f"tracking_{n}.csv").read_text().splitlines()[0].split(",")
        assert {"ep_I", "eR_I", "M_L2_I", "eg_vx", "g03", "xi_vz", "w_wx"} <= set(header)
    assert summary["paper_claims"] == [] and summary["scenario"]["vehicle"]["group"] == "SE3"
    assert "I-norms" in (out / "summary.md").read_text()
    manifest = json.loads((out / "run.json").read_text())["files"]
    assert {"tracking_errors.png", "tracking_errors.pdf", "weighted_L2.png"} <= set(manifest)


def test_the_optimum_studies_refuse_an_se3_scenario_in_one_line(tmp_path):
    """The optimum studies are SO(3)'s: an SE(3) scenario there is a clear error, not
    a traceback."""
    p = subprocess.run([sys.executable, "-m", "sasaki.cli", "optimum", "--scenario", "se3-docking",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0
    assert "optimum studies run on SO(3) scenarios only" in p.stderr


def test_the_metric_is_computed_once_read_only_and_not_pickled():
    """An SE(3) scenario's metric is built once (a sweep point reads it ten times),
    read-only, equal to ``build_metric`` of its fields; a copy or an unpickled
    scenario builds its own, and a changed scenario its changed one."""
    import copy
    import pickle

    from sasaki import scenario_se3

    s = sc.builtin("se3-auv")
    I = s.metric  # noqa: E741
    assert s.metric is I and not I.flags.writeable
    want = scenario_se3.build_metric(s.J, s.m, s.body_offset, s.added_inertia, s.added_mass)
    assert np.array_equal(I, want)
    for c in (pickle.loads(pickle.dumps(s)), copy.deepcopy(s), copy.copy(s)):
        assert "metric" not in c.__dict__
        assert c.metric is not I and np.array_equal(c.metric, I)
    heavier = s.with_(m=2.0 * s.m)
    assert heavier.metric[3, 3] > I[3, 3]
