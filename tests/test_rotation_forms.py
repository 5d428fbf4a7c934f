"""Rotations in the ecosystem's forms: sasaki.validation.rotation_like / rotations_like.

Independent references: rotations about a coordinate axis typed by hand, and
scipy's ``Rotation`` (``from_quat`` in both component orders, ``from_rotvec``),
whose quaternion code shares nothing with ``sasaki.so3.quaternion_matrix``.
Then every public entry point that takes a rotation gives the same answer for
every form, and every bad input is a ``ValueError`` naming the argument (and
the index of a bad waypoint).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import sasaki
from sasaki import scenario as S
from sasaki.errors import ScenarioError
from sasaki.so3 import Quaternion
from sasaki.validation import rotation_like, rotations_like

EPS = np.finfo(float).eps
# a rotation matrix from a unit quaternion is a few products and sums of
# entries <= 1: each entry is within a few ulp of the exact one
QUAT_ATOL = 8 * EPS


def rot_z(t: float) -> np.ndarray:
    """Rotation by ``t`` about the z axis, by hand."""
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def random_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


# ---------------------------------------------------------------------------
# each form against an independent construction
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("t", [0.0, 0.3, -1.2, 2.5, math.pi])
def test_each_form_of_a_rotation_about_z_is_the_hand_made_matrix(t):
    R = rot_z(t)
    c, s = math.cos(t / 2), math.sin(t / 2)
    forms = {
        "matrix": R, "nested lists": R.tolist(), "rotation vector": [0.0, 0.0, t],
        "wxyz": Quaternion([c, 0.0, 0.0, s], order="wxyz"),
        "xyzw": Quaternion([0.0, 0.0, s, c], order="xyzw"),
        "-q": Quaternion([-c, 0.0, 0.0, -s], order="wxyz"),
        "scipy": Rotation.from_euler("z", t),
    }
    for form, v in forms.items():
        np.testing.assert_allclose(rotation_like(v, "R"), R, rtol=0, atol=QUAT_ATOL, err_msg=form)


def test_quaternions_in_both_orders_agree_with_scipy():
    rng = np.random.default_rng(13)
    for q in random_quaternions(rng, 200):  # q read as (x, y, z, w) and as (w, x, y, z)
        np.testing.assert_allclose(rotation_like(Quaternion(q, order="xyzw"), "R"),
                                   Rotation.from_quat(q).as_matrix(), rtol=0, atol=QUAT_ATOL)
        np.testing.assert_allclose(rotation_like(Quaternion(q, order="wxyz"), "R"),
                                   Rotation.from_quat(q, scalar_first=True).as_matrix(),
                                   rtol=0, atol=QUAT_ATOL)


@pytest.mark.parametrize("angle", [1e-9, 1.0, math.pi - 1e-9, math.pi, math.pi + 1e-6, 4.0, 10.0])
def test_rotation_vectors_at_every_angle_agree_with_scipy(angle):
    n = np.array([2.0, -1.0, 1.6]) / math.sqrt(7.56)
    r = angle * n
    # scipy goes through a quaternion; both are within a few ulp of the exact matrix
    np.testing.assert_allclose(rotation_like(r, "R"), Rotation.from_rotvec(r).as_matrix(),
                               rtol=0, atol=16 * EPS)


def test_quaternion_is_normalised_within_its_tolerance_and_refused_beyond():
    q = np.array([0.5, -0.5, 0.5, 0.5])  # unit; 120 degrees about (-1, 1, 1)/sqrt 3
    R = rotation_like(Quaternion(q, order="wxyz"), "R")
    np.testing.assert_allclose(rotation_like(Quaternion((1 + 9e-7) * q, "wxyz"), "R"), R,
                               rtol=0, atol=QUAT_ATOL)
    np.testing.assert_allclose(R, Rotation.from_quat(q, scalar_first=True).as_matrix(),
                               rtol=0, atol=QUAT_ATOL)
    np.testing.assert_allclose(R @ [-1.0, 1.0, 1.0], [-1.0, 1.0, 1.0], rtol=0, atol=QUAT_ATOL)
    assert abs(np.trace(R) - (1 + 2 * math.cos(2 * math.pi / 3))) <= QUAT_ATOL  # 120 degrees
    with pytest.raises(ValueError, match=r"R0 must be a unit quaternion.*\|q\| = 1\.000002"):
        rotation_like(Quaternion((1 + 2e-6) * q, "wxyz"), "R0")


def test_the_result_is_a_new_array():
    R = rot_z(0.4)
    out = rotation_like(R, "R")
    assert out is not R and not np.shares_memory(out, R)
    out[0, 0] = 7.0
    assert R[0, 0] == math.cos(0.4)


def test_stacks_in_every_form_agree_with_scipy():
    rng = np.random.default_rng(7)
    q = random_quaternions(rng, 6)  # scalar last
    ref = Rotation.from_quat(q).as_matrix()
    rv = Rotation.from_quat(q).as_rotvec()
    stacks = {
        "matrices": ref, "rotation vectors": rv, "stacked Rotation": Rotation.from_quat(q),
        "Quaternion (N, 4) xyzw": Quaternion(q, order="xyzw"),
        "Quaternion (N, 4) wxyz": Quaternion(q[:, [3, 0, 1, 2]], order="wxyz"),
        "list of Quaternion": [Quaternion(x, "xyzw") for x in q],
        "mixed list": [ref[0], rv[1], Quaternion(q[2], "xyzw"), Rotation.from_quat(q[3]),
                       ref[4].tolist(), list(rv[5])],
        "ragged list": [ref[0], rv[1], ref[2], rv[3], ref[4], rv[5]],
    }
    for form, v in stacks.items():
        out = rotations_like(v, "waypoints")
        assert out.shape == (6, 3, 3), form
        np.testing.assert_allclose(out, ref, rtol=0, atol=16 * EPS, err_msg=form)


def test_a_3x3_array_of_waypoints_is_three_rotation_vectors():
    v = [[0.0, 0.0, 0.3], [0.7, 0.0, 0.0], [0.0, 0.0, -2.0]]
    out = rotations_like(v, "waypoints")
    np.testing.assert_allclose(out, [rot_z(0.3), rot_x(0.7), rot_z(-2.0)], rtol=0, atol=4 * EPS)


# ---------------------------------------------------------------------------
# the public entry points: every form, the same solution
# ---------------------------------------------------------------------------
def _forms(R: np.ndarray) -> dict:
    """``R`` in every accepted form, each made by scipy from the matrix."""
    rot = Rotation.from_matrix(R)
    q = rot.as_quat()
    return {
        "rotation vector": rot.as_rotvec(), "nested lists": R.tolist(), "scipy": rot,
        "xyzw": Quaternion(q, order="xyzw"), "wxyz": Quaternion(q[[3, 0, 1, 2]], order="wxyz"),
    }


@pytest.fixture(scope="module")
def paper_reference():
    d = S.PAPER.bvp_data("natural_quintic_tension")
    R0 = rot_x(0.4) @ rot_z(-1.1)  # not the identity: its forms differ in rounding
    d["R0"] = R0
    return d, sasaki.solve_bvp("natural_quintic_tension", **d)


@pytest.mark.parametrize("form", ["rotation vector", "nested lists", "scipy", "xyzw", "wxyz"])
def test_solve_bvp_gives_the_same_solution_for_every_form(paper_reference, form):
    d, ref = paper_reference
    sol = sasaki.solve_bvp("natural_quintic_tension",
                           **{**d, "R0": _forms(d["R0"])[form], "RT": _forms(d["RT"])[form]})
    # the data agree with the matrices to a few ulp; Newton's fixed point moves by as much
    assert sol.cost == pytest.approx(ref.cost, rel=1e-14, abs=0)
    t = np.linspace(0.0, d["T"], 21)
    np.testing.assert_allclose(sol(t), ref(t), rtol=0, atol=1e-13)


def test_solve_bvp_names_a_bad_rotation_before_any_work():
    d = S.PAPER.bvp_data("natural_quintic_tension")
    with pytest.raises(ValueError, match=r"RT has shape \(4,\): quaternions whose component "
                                         r"order is not stated.*order='wxyz'"):
        sasaki.solve_bvp("natural_quintic_tension", **{**d, "RT": [1.0, 0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match="R0 must be a single rotation, got a stacked scipy"):
        sasaki.solve_bvp("natural_quintic_tension", **{**d, "R0": Rotation.random(2, rng=1)})
    with pytest.raises(ValueError, match="R0 must be a unit quaternion"):
        sasaki.solve_bvp("natural_quintic_tension", **{**d, "R0": Quaternion([1, 1, 0, 0], "wxyz")})


def test_solve_min_command_accepts_the_forms():
    pytest.importorskip("casadi")
    from sasaki.ocp import solve_min_command

    p = S.PAPER
    args = dict(T=p.T, Omega0=p.Omega0, OmegaT=p.OmegaT, J=p.J, C=p.C, K=p.K, intervals=8)
    ref = solve_min_command(R0=p.R0, RT=p.RT, **args)
    q = Rotation.from_matrix(p.RT).as_quat()
    sol = solve_min_command(R0=[0.0, 0.0, 0.0], RT=Quaternion(q, "xyzw"), **args)
    # IPOPT from data equal to rounding, stopped at tol 1e-12 both times
    assert sol.cost == pytest.approx(ref.cost, rel=1e-10)
    with pytest.raises(ValueError, match="RT must be a single rotation"):
        solve_min_command(R0=p.R0, RT=Quaternion([q, q], "xyzw"), **args)


def test_scenario_quaternion_and_degree_forms_round_trip():
    t = math.radians(75.0)
    text = S.to_toml(S.PAPER)
    old = "R0 = [0.0, 0.0, 0.0]"
    assert old in text
    mine = text.replace(old, f'R0 = {{ quaternion = [{math.cos(t / 2)!r}, 0.0, 0.0, '
                             f'{math.sin(t / 2)!r}], order = "wxyz" }}')
    s = S.loads(mine, "mine.toml")
    np.testing.assert_allclose(s.R0, rot_z(t), rtol=0, atol=QUAT_ATOL)
    assert S.to_toml(s) == mine  # printed back as given
    back = S.loads(S.to_toml(s))
    assert np.array_equal(back.R0, s.R0) and back.to_dict() == s.to_dict()
    deg = S.loads(text.replace(old, "R0 = { rotvec_deg = [75.0, 0.0, 0.0] }"))
    np.testing.assert_allclose(deg.R0, rot_x(t), rtol=0, atol=4 * EPS)
    xyzw = S.loads(text.replace(old, 'R0 = { quaternion = [0.0, 0.0, 0.6, 0.8], order = "xyzw" }'))
    np.testing.assert_allclose(xyzw.R0, rot_z(2 * math.atan2(0.6, 0.8)), rtol=0, atol=QUAT_ATOL)


def test_scenario_with_takes_objects():
    q = Quaternion([0.0, 0.0, 0.6, 0.8], "xyzw")
    s = S.PAPER.with_(R0=q, RT=Rotation.from_euler("x", 0.7))
    np.testing.assert_allclose(s.R0, rot_z(2 * math.atan2(0.6, 0.8)), rtol=0, atol=QUAT_ATOL)
    np.testing.assert_allclose(s.RT, rot_x(0.7), rtol=0, atol=QUAT_ATOL)
    with pytest.raises(ScenarioError, match="RT must be a single rotation"):
        S.PAPER.with_(RT=Rotation.random(3, rng=0))


# ---------------------------------------------------------------------------
# bad input: a ValueError naming the argument (and the waypoint)
# ---------------------------------------------------------------------------
BAD_SINGLE = [
    (Quaternion([0.9, 0.0, 0.0, 0.0], "wxyz"), r"R0 must be a unit quaternion.*\|q\| = 0\.9"),
    (Quaternion([np.nan, 0.0, 0.0, 1.0], "xyzw"), r"R0 must be a unit quaternion.*nan"),
    ([0.0, 0.0, 0.0, 1.0], r"R0 has shape \(4,\): quaternions whose component order is not"),
    (np.zeros(4), r"R0 has shape \(4,\)"),
    ([[1.0, 0.0], [0.0, 1.0]], r"R0 must be a 3x3 rotation matrix.*got shape \(2, 2\)"),
    (np.eye(3)[None], r"R0 must be .*\(one rotation\), got shape \(1, 3, 3\)"),
    (np.diag([1.0, 1.0, -1.0]), r"R0 is not a rotation matrix.*reflection"),
    (2 * np.eye(3), r"R0 is not a rotation matrix"),
    (np.full((3, 3), np.nan), r"R0 has 9 non-finite entries"),
    ([0.0, np.inf, 0.0], r"R0 must be a finite 3-vector"),
    ("eye", r"R0 must be a 3x3 rotation matrix, a rotation vector"),
    (None, r"R0 must be .*got None"),
    (Quaternion(np.eye(4)[:2], "wxyz"),
     r"R0 must be a single rotation, got a Quaternion holding 2"),
]


@pytest.mark.parametrize("value,match", BAD_SINGLE)
def test_bad_single_rotations_name_the_argument(value, match):
    with pytest.raises(ValueError, match=match):
        rotation_like(value, "R0")


def test_a_stacked_rotation_is_refused_where_one_is_expected():
    with pytest.raises(ValueError, match="R0 must be a single rotation, got a stacked scipy "
                                         "Rotation of 3 rotations"):
        rotation_like(Rotation.random(3, rng=2), "R0")


def _stack_with(bad, i=2, n=4):
    good = [rot_z(0.1 * k) for k in range(n)]
    good[i] = bad
    return good


BAD_STACKS = [
    (np.stack(_stack_with(2 * np.eye(3))), r"W\[2\] is not a rotation matrix"),
    (np.stack(_stack_with(np.full((3, 3), np.nan))), r"W\[2\] must be finite"),
    (np.array([[0.0, 0.0, 1.0], [0.0, np.nan, 0.0]]), r"W\[1\] must be finite"),
    (Quaternion([[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0]], "wxyz"),
     r"W\[2\] must be a unit quaternion"),
    (_stack_with([1.0, 0.0, 0.0, 0.0]), r"W\[2\] has shape \(4,\): quaternions whose"),
    (_stack_with(Quaternion([0.0, 0.0, 0.0, 3.0], "xyzw")), r"W\[2\] must be a unit quaternion"),
    (_stack_with(Rotation.random(2, rng=3)), r"W\[2\] must be a single rotation"),
    (_stack_with([[1.0, 0.0], [0.0, 1.0]]), r"W\[2\] must be a 3x3 rotation matrix"),
    (_stack_with(np.diag([1.0, -1.0, 1.0]), i=3), r"W\[3\] is not a rotation matrix"),
    (np.zeros((3, 4)), r"W has shape \(3, 4\): quaternions whose component order"),
    (np.zeros((2, 2, 2)), r"W must be rotation matrices \(N, 3, 3\).*got shape \(2, 2, 2\)"),
    ([], r"W must hold at least one rotation, got none"),
    (Rotation.random(rng=4), r"W must be a stack of rotations, got a single scipy Rotation"),
    (Quaternion([1.0, 0.0, 0.0, 0.0], "wxyz"), r"W must be a stack of rotations, got a Quaternion"),
]


@pytest.mark.parametrize("value,match", BAD_STACKS)
def test_bad_stacks_name_the_argument_and_the_waypoint(value, match):
    with pytest.raises(ValueError, match=match):
        rotations_like(value, "W")


def test_a_2d_stack_of_scipy_rotations_is_refused():
    try:
        grid = Rotation.from_quat(np.tile([0.0, 0.0, 0.0, 1.0], (2, 3, 1)))
    except ValueError:
        pytest.skip("this scipy has no N-D Rotation stacks")
    with pytest.raises(ValueError, match=r"W must be a 1-D stack of rotations.*\(2, 3\)"):
        rotations_like(grid, "W")


def test_quaternion_needs_a_known_order_and_four_components():
    with pytest.raises(TypeError):
        Quaternion([1.0, 0.0, 0.0, 0.0])  # no default order
    with pytest.raises(ValueError, match="Quaternion order must be 'wxyz'.*or 'xyzw'.*'zyxw'"):
        Quaternion([1.0, 0.0, 0.0, 0.0], order="zyxw")
    with pytest.raises(ValueError, match=r"Quaternion q must have shape \(4,\) or \(N, 4\), got "
                                         r"shape \(3,\)"):
        Quaternion([1.0, 0.0, 0.0], order="wxyz")
    with pytest.raises(ValueError, match="Quaternion q must be real numbers"):
        Quaternion(["a", 0, 0, 0], order="wxyz")
    q = Quaternion([1.0, 0.0, 0.0, 0.0], order="wxyz")
    with pytest.raises(ValueError):  # frozen, and so are its components
        q.q[0] = 2.0
    assert sasaki.Quaternion is Quaternion


SCENARIO_BAD = [
    ("[0.0, 0.0, 0.0, 1.0]", "maneuver.R0 has 4 numbers, a quaternion whose order is not stated"),
    ("{ quaternion = [0.0, 0.0, 0.0, 1.0] }", "maneuver.R0: missing order"),
    ('{ quaternion = [0.0, 0.0, 0.0, 1.0], order = "zyxw" }', 'maneuver.R0.order must be "wxyz"'),
    ('{ quaternion = [0.0, 0.0, 0.0, 1.1], order = "xyzw" }', "maneuver.R0 must be a unit quat"),
    ('{ quaternion = [0.0, 0.0, 1.0], order = "xyzw" }', "maneuver.R0.quaternion must be 4 real"),
    ('{ quaternion = [0.0, "0", 0.0, 1.0], order = "xyzw" }', "maneuver.R0.quaternion[1] must be"),
    ('{ quaternion = [0.0, 0.0, 0.0, 1.0], order = "xyzw", w = 1 }', "unknown key(s) ['w']"),
    ("{ rotvec_deg = [10.0, 0.0] }", "maneuver.R0.rotvec_deg must be a real 3-vector"),
    ('{ rotvec_deg = [10.0, 0.0, 0.0], order = "wxyz" }', "maneuver.R0: a rotation table is"),
    ("{ rotvec_deg = [nan, 0.0, 0.0] }", "maneuver.R0.rotvec_deg must be a finite 3-vector"),
    ("[[1.0, 0.0], [0.0, 1.0]]", "maneuver.R0 must be a rotation vector (rad), 3x3 rotation"),
    ("[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.1]]", "maneuver.R0 is not a rotation"),
]


@pytest.mark.parametrize("value,message", SCENARIO_BAD)
def test_scenario_bad_rotations_name_the_field(value, message):
    text = S.to_toml(S.PAPER).replace("R0 = [0.0, 0.0, 0.0]", f"R0 = {value}")
    with pytest.raises(ScenarioError) as e:
        S.loads(text, "f.toml")
    assert message in str(e.value) and "f.toml" in str(e.value)
