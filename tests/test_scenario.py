"""Scenario files: exact round trip, and a clear error for every bad input."""
from __future__ import annotations

import numpy as np
import pytest

from sasaki import scenario as S
from sasaki.errors import ScenarioError


def test_paper_values_are_the_papers():
    # the one check of the definition against its sources (the comment above
    # sasaki.scenario.PAPER), so these numbers are typed here on purpose
    p = S.PAPER
    assert np.array_equal(p.J, np.diag([0.082, 0.0845, 0.1377]))
    assert (p.C, p.K, p.M_max) == (0.75, 0.15, 8.0)
    assert (p.k_R, p.k_Omega, p.k_tau) == (2.3, 2.1, 1.6)
    assert (p.eps1, p.eps2, p.T) == (0.01, 0.5, 2.0)
    r = np.array([1.7138793021181438, -0.8569396510590719, 1.371103441694515])
    assert np.abs(p.RT - S.so3.exp(r)).max() == 0.0
    # r is 135 degrees about (2, -1, 1.6); within the roundings of norm and scaling
    a = np.array([2.0, -1.0, 1.6])
    assert np.abs(r - 0.75 * np.pi * a / np.sqrt(a @ a)).max() <= 2.0**-51
    assert np.array_equal(p.Omega0, [0.8, -0.6, 0.4])
    assert np.array_equal(p.OmegaT, [-0.7, 1.1, -0.6])
    assert np.array_equal(p.offset_Omega, [0.3, -0.2, 0.1])
    assert np.array_equal(p.tau0, [0.0, 0.0, 0.0])
    assert p.nominals == ("natural_quintic_tension", "cubic")
    assert np.array_equal(p.R0, np.eye(3))
    assert p.samples >= 1001
    # 25 degrees about the body y axis
    assert np.allclose(p.offset_rotation, S.so3.exp([0.0, np.radians(25.0), 0.0]), atol=1e-16)


def test_bvp_data_are_the_scenarios():
    d = S.PAPER.bvp_data()
    assert set(d) == {"T", "R0", "RT", "Omega0", "OmegaT", "J"}
    assert d["RT"] is S.PAPER.RT and d["OmegaT"] is S.PAPER.OmegaT and d["J"] is S.PAPER.J
    q = S.PAPER.bvp_data("natural_quintic_tension")
    assert (q["eps1"], q["eps2"]) == (S.PAPER.eps1, S.PAPER.eps2)
    assert "eps1" not in S.PAPER.bvp_data("cubic")


def test_toml_round_trip_is_exact():
    text = S.to_toml(S.PAPER)
    back = S.loads(text)
    for f in ("J", "R0", "RT", "Omega0", "OmegaT", "offset_axis", "offset_Omega", "tau0"):
        assert np.array_equal(getattr(back, f), getattr(S.PAPER, f)), f
    assert back.to_dict() == S.PAPER.to_dict()
    assert S.to_toml(back) == text


def _with(table, key, value):
    d = S.PAPER.to_dict()
    if value is _DELETE:
        (d[table] if table else d).pop(key)
    else:
        (d[table] if table else d)[key] = value
    return d


_DELETE = object()
BAD = [
    ("vehicle", "J", [[1, 0, 0], [0, 1, 0], [0, 0, -1]],
     "vehicle.J must be positive definite, got eigenvalues"),
    ("vehicle", "J", [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]],
     "vehicle.J must be symmetric, got max |J - J^T| = 0.5"),
    ("vehicle", "J", [[1, 0], [0, 1]],
     "vehicle.J must be a real 3x3 matrix (shape (3, 3)), got shape (2, 2)"),
    ("vehicle", "J", [[1, 0], [0, 1], [0, 0]],
     "vehicle.J must be a real 3x3 matrix (shape (3, 3)), got shape (3, 2)"),
    ("actuator", "C", -0.75, "actuator.C must be a finite number > 0, got -0.75"),
    ("actuator", "K", 0, "actuator.K must be a finite number > 0, got 0"),
    ("actuator", "M_max", "big", "actuator.M_max must be a real number, got 'big'"),
    ("controller", "k_tau", True, "controller.k_tau must be a real number, got True"),
    ("maneuver", "T", 0.0, "maneuver.T must be a finite number > 0, got 0.0"),
    ("maneuver", "T", -2, "maneuver.T must be a finite number > 0, got -2"),
    ("maneuver", "RT", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "not a rotation"),
    ("maneuver", "Omega0", [1, 2],
     "maneuver.Omega0 must be a real 3-vector (shape (3,)), got shape (2,)"),
    ("maneuver", "Omega0", _DELETE, "missing maneuver.Omega0"),
    ("nominal", "trajectories", ["quintic"], "nominal.trajectories must be distinct names"),
    ("nominal", "eps2", -0.5, "nominal.eps2 must be a finite number >= 0, got -0.5"),
    ("initial_offset", "axis", [0, 0, 0],
     "initial_offset.axis must be a nonzero 3-vector, got [0.0, 0.0, 0.0]"),
    ("output", "samples", 1.5, "output.samples must be an integer >= 2, got 1.5"),
    ("output", "colour", "red", "unknown key(s) ['colour'] in [output]"),
    ("", "title", "x", "unknown key 'title'"),
]


@pytest.mark.parametrize("table,key,value,message", BAD)
def test_bad_values_name_the_field(table, key, value, message):
    from sasaki.scenario import _from_tables

    with pytest.raises(ScenarioError) as e:
        _from_tables(_with(table, key, value), "f.toml")
    assert message in str(e.value)
    assert "f.toml" in str(e.value)


def test_rotation_error_reports_orthogonality_and_det():
    from sasaki.scenario import _from_tables

    d = _with("maneuver", "R0", [[1, 0, 0], [0, 1, 0], [0, 0, 2]])
    with pytest.raises(ScenarioError, match=r"maneuver.R0.*R\^T R - I.*det"):
        _from_tables(d, "f.toml")


def test_malformed_toml_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML"):
        S.loads("[vehicle\nJ = 1")
    with pytest.raises(ScenarioError, match="no such file"):
        S.load(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match=r"\[actuator\] must be a table"):
        S.loads("actuator = 3\n" + S.to_toml(S.PAPER).replace("[actuator]", "[old]"))


def test_non_utf8_file_names_the_file_and_the_byte(tmp_path):
    head = S.to_toml(S.PAPER).encode()
    f = tmp_path / "latin1.toml"
    f.write_bytes(head + "# café\n".encode("latin-1"))  # é is the one byte 0xe9 in Latin-1
    offset = len(head) + len(b"# caf")
    with pytest.raises(ScenarioError) as e:
        S.load(f)
    assert str(f) in str(e.value) and "UTF-8" in str(e.value)
    assert f"byte {offset}" in str(e.value)
    assert e.value.__cause__ is None and e.value.__suppress_context__


def test_with_revalidates():
    assert S.PAPER.with_(M_max=None).M_max is None
    with pytest.raises(ScenarioError, match="maneuver.T"):
        S.PAPER.with_(T=-1.0)
    with pytest.raises(ScenarioError, match="unknown scenario field"):
        S.PAPER.with_(gain=1.0)


def test_rotation_matrix_form_is_accepted():
    d = _with("maneuver", "RT", S.PAPER.RT.tolist())
    from sasaki.scenario import _from_tables

    s = _from_tables(d)
    assert np.abs(s.RT - S.PAPER.RT).max() < 1e-15


def test_offset_rotation_is_computed_once_read_only_and_not_pickled():
    import copy
    import pickle

    from sasaki import so3

    s = S.PAPER.with_(offset_angle_deg=7.0)
    E = s.offset_rotation
    assert s.offset_rotation is E and not E.flags.writeable
    n = s.offset_axis / np.linalg.norm(s.offset_axis)
    assert np.array_equal(E, so3.exp(np.radians(7.0) * n))
    for c in (pickle.loads(pickle.dumps(s)), copy.deepcopy(s), copy.copy(s)):
        assert "offset_rotation" not in c.__dict__  # each copy computes its own
        assert c.offset_rotation is not E and np.array_equal(c.offset_rotation, E)
        assert not c.offset_rotation.flags.writeable
