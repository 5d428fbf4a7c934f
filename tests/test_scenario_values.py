"""Scenarios are values: read-only arrays, equality and hashing by value, TOML field names."""
from __future__ import annotations

import copy
import dataclasses
import pickle
from pathlib import Path

import numpy as np
import pytest

from sasaki.errors import ScenarioError
from sasaki.scenario import FIELDS, PAPER, Scenario, load

WAYPOINTS = Path(__file__).resolve().parents[1] / "scenarios" / "waypoints.toml"


def _arrays(s: Scenario) -> dict[str, np.ndarray]:
    out = {f.name: getattr(s, f.name) for f in dataclasses.fields(s)}
    if s.waypoints is not None:
        out.update({f"waypoints.{f.name}": getattr(s.waypoints, f.name)
                    for f in dataclasses.fields(s.waypoints)})
    return {k: v for k, v in out.items() if isinstance(v, np.ndarray)}


def test_the_paper_cannot_be_changed_in_place():
    J = PAPER.J.copy()
    with pytest.raises(ValueError, match="read-only"):
        PAPER.J[0, 0] = 5.0
    assert np.array_equal(PAPER.J, J) and PAPER.J[0, 0] == 0.082


@pytest.mark.parametrize("source", ["paper", "waypoints", "plant"])
def test_every_array_is_read_only(source):
    s = {"paper": PAPER, "waypoints": load(WAYPOINTS),
         "plant": PAPER.with_(plant_J=np.diag([0.09, 0.08, 0.15]), disturbance=[0.01, 0, 0],
                              disturbance_amplitude=[0, 0.05, 0], disturbance_frequency=0.5)
         }[source]
    arrays = _arrays(s)
    assert {"J", "R0", "RT", "offset_axis", "offset_Omega", "tau0"} <= set(arrays)
    for name, a in arrays.items():
        assert not a.flags.writeable, name
        with pytest.raises(ValueError):
            a[...] = 0.0


def test_a_scenario_owns_its_arrays():
    J = np.diag([0.1, 0.2, 0.3])
    s = PAPER.with_(J=J)
    direct = dataclasses.replace(PAPER, J=J)
    J[0, 0] = 7.0  # the caller's array, not the scenarios'
    assert s.J[0, 0] == 0.1 and direct.J[0, 0] == 0.1
    assert not direct.J.flags.writeable


def test_equality_is_by_value():
    same = PAPER.with_(C=PAPER.C)
    assert same is not PAPER and same == PAPER and not same != PAPER
    assert PAPER.with_(C=0.5) != PAPER
    assert PAPER.with_(tau0=[0.0, 0.0, 1e-12]) != PAPER
    assert PAPER != "paper" and PAPER != load(WAYPOINTS)


def test_hash_is_by_value():
    same = PAPER.with_(C=PAPER.C)
    assert hash(same) == hash(PAPER)
    assert len({PAPER, same, PAPER.with_(C=0.5)}) == 2
    # -0.0 == 0.0 entry by entry: equal values hash alike
    signed = PAPER.with_(tau0=[-0.0, 0.0, -0.0])
    assert signed == PAPER and hash(signed) == hash(PAPER)


def test_waypoint_scenarios_are_values():
    w = load(WAYPOINTS)
    assert w.with_(C=w.C) == w and hash(w.with_(C=w.C)) == hash(w)
    assert w.with_(C=0.5) != w
    assert np.isnan(w.waypoints.velocities).any()  # free velocities: NaN equals NaN here


@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy"])
def test_copies_stay_read_only_and_equal(how):
    s = {"pickle": lambda: pickle.loads(pickle.dumps(PAPER)), "copy": lambda: copy.copy(PAPER),
         "deepcopy": lambda: copy.deepcopy(PAPER)}[how]()
    assert s == PAPER and hash(s) == hash(PAPER)
    assert not s.J.flags.writeable and not s.offset_rotation.flags.writeable


def test_to_dict_is_the_callers():
    d = PAPER.to_dict()
    d["maneuver"]["RT"][0] = 99.0
    assert PAPER.to_dict()["maneuver"]["RT"][0] != 99.0


@pytest.mark.parametrize("name, attr, value", [
    ("actuator.C", "C", 0.5), ("maneuver.T", "T", 3.0), ("plant.J", "plant_J", np.eye(3)),
    ("plant.C", "plant_C", 0.9), ("nominal.trajectories", "nominals", ["cubic"]),
    ("initial_offset.angle_deg", "offset_angle_deg", 10.0), ("disturbance.constant",
                                                              "disturbance", [0.1, 0.0, 0.0]),
])
def test_with_takes_the_toml_names(name, attr, value):
    by_toml = PAPER.with_(**{name: value})
    assert by_toml == PAPER.with_(**{attr: value})
    assert by_toml != PAPER


def test_every_toml_name_is_a_field():
    assert FIELDS["actuator.C"] == "C" and FIELDS["vehicle.J"] == "J"
    assert FIELDS["initial_offset.tau"] == "tau0" and FIELDS["nominal.eps2"] == "eps2"
    for name, attr in FIELDS.items():
        assert PAPER.with_(**{name: getattr(PAPER, attr)}) == PAPER, name


def test_with_refuses_unknown_and_doubled_names():
    with pytest.raises(ScenarioError, match="'actuator.Q'"):
        PAPER.with_(**{"actuator.Q": 1.0})
    with pytest.raises(ScenarioError, match="'C' given twice"):
        PAPER.with_(**{"actuator.C": 1.0, "C": 2.0})
