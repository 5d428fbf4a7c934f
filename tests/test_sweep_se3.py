"""Sweeps with an SE(3) base: the axes (each checked by a second route from the
scenario it gives), the refusals, the columns, the ``bound`` key, and the study.

The sweeps that solve run in ``test_sweep.py`` (serial, pool, Dask, kill -9, each
parametrised by base) and, for the minimum-command bound, ``test_sweep_bound.py``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sasaki import metrics, sweep
from sasaki import scenario as S
from sasaki.sweep import SpecError
from sasaki.sweep.point import columns
from sasaki.tracking import SE3_SUMMARY_KEYS, SUMMARY_KEYS

AUV = S.builtin("se3-auv")


def _spec(axes: str, base: str = "se3-auv", extra: str = "") -> sweep.SweepSpec:
    return sweep.loads_spec(f'[sweep]\nbase = "{base}"\n{extra}\n[grid]\n{axes}\n')


def _one(point: dict, base: S.Scenario = AUV) -> S.Scenario:
    return sweep.apply_point(base, point)


def _angle(R: np.ndarray) -> float:
    """The rotation angle of ``R`` from its trace (deg), not through a logarithm."""
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))


def test_the_translation_axes_set_the_displacement_of_the_end_poses():
    s = _one({"translation_distance": 5.0, "translation_azimuth_deg": 30.0,
              "translation_elevation_deg": -10.0})
    d = S.scenario_se3.bvp_data(s)
    r = d["RT"][:3, 3] - d["R0"][:3, 3]  # from the boundary problem's 4x4 poses
    assert np.linalg.norm(r) == pytest.approx(5.0, rel=1e-14)
    az, el = math.radians(30.0), math.radians(-10.0)
    assert np.allclose(r / 5.0, [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                                 math.sin(el)], rtol=0, atol=1e-15)
    assert np.array_equal(s.p0, AUV.p0)
    # distance alone keeps the base's direction; a direction alone keeps its distance
    base_r = AUV.pT - AUV.p0
    s = _one({"translation_distance": 2.0})
    assert np.allclose(s.pT - s.p0, 2.0 * base_r / np.linalg.norm(base_r), atol=1e-15)
    s = _one({"translation_azimuth_deg": 90.0})
    assert np.linalg.norm(s.pT - s.p0) == pytest.approx(np.linalg.norm(base_r), rel=1e-14)
    assert abs(s.pT[0] - s.p0[0]) < 1e-12 and s.pT[1] > 0
    assert s.pT[2] == pytest.approx(AUV.pT[2], rel=1e-12)  # the base's elevation kept


def test_the_rotation_and_speed_axes_act_on_the_pose_and_twist():
    s = _one({"rotation_angle_deg": 40.0, "rotation_axis_azimuth_deg": 0.0,
              "rotation_axis_elevation_deg": 90.0, "speed0": 0.2, "speedT": 0.1,
              "linear_speed0": 1.1, "linear_speedT": 0.3})
    d = S.scenario_se3.bvp_data(s)
    Rrel = d["R0"][:3, :3].T @ d["RT"][:3, :3]
    assert _angle(Rrel) == pytest.approx(40.0, rel=1e-12)
    assert np.allclose(Rrel[:, 2], [0, 0, 1], atol=1e-15)  # about z: elevation 90 deg
    assert np.linalg.norm(d["Omega0"][:3]) == pytest.approx(0.2, rel=1e-14)
    assert np.linalg.norm(d["OmegaT"][:3]) == pytest.approx(0.1, rel=1e-14)
    # the base's V0 = VT = (0.8, 0, 0): the direction kept, the magnitude set
    assert np.allclose(d["Omega0"][3:], [1.1, 0, 0], atol=1e-15)
    assert np.allclose(d["OmegaT"][3:], [0.3, 0, 0], atol=1e-15)
    # the base's Omega0 is zero: its direction is x
    assert np.allclose(s.Omega0, [0.2, 0, 0], atol=1e-15)


@pytest.mark.parametrize("ratio", [1.0, 5.0, 38.0, 0.5])
def test_added_mass_anisotropy_sets_the_sway_surge_ratio_keeping_the_trace(ratio):
    s = _one({"added_mass_anisotropy": ratio})
    # second route: the added mass as the metric holds it, I - the rigid body's
    Ma = s.metric[3:, 3:] - metrics.rigid_body(s.J, s.m, s.body_offset)[3:, 3:]
    assert Ma[1, 1] / Ma[0, 0] == pytest.approx(ratio, rel=1e-12)
    assert np.trace(Ma) == pytest.approx(np.trace(AUV.added_mass), rel=1e-12)
    assert Ma[2, 2] / Ma[1, 1] == pytest.approx(AUV.added_mass[2, 2] / AUV.added_mass[1, 1],
                                                rel=1e-12)
    assert np.abs(Ma - np.diag(np.diag(Ma))).max() < 1e-12
    assert np.array_equal(s.added_inertia, AUV.added_inertia)


def test_the_auvs_own_ratio_gives_back_its_added_mass():
    r = AUV.added_mass[1, 1] / AUV.added_mass[0, 0]
    assert np.allclose(_one({"added_mass_anisotropy": r}).added_mass, AUV.added_mass,
                       rtol=1e-14, atol=0)


def test_field_axes_work_on_se3():
    s = _spec('"maneuver.T" = { values = [7.0] }\n"actuator.C" = { values = [0.3] }\n'
              '"nominal.eps2" = { values = [1.5] }\n"maneuver.pT[2]" = { values = [-1.0] }')
    sc = s.scenario(0)
    assert (sc.T, sc.C, sc.eps2, sc.pT[2], sc.group) == (7.0, 0.3, 1.5, -1.0, "SE3")
    assert s.nominals == ("natural_quintic_tension", "cubic", "min_command")  # SE(3)'s three


@pytest.mark.parametrize("axis", ["inertia_scale", "inertia_anisotropy",
                                  '"disturbance.amplitude[0]"', '"disturbance.frequency"'])
def test_an_so3_only_axis_on_an_se3_base_is_one_line_naming_it_and_the_allowed(axis):
    with pytest.raises(SpecError) as e:
        _spec(f"{axis} = {{ values = [0.1] }}")
    msg = str(e.value)
    assert "\n" not in msg and f"{axis.strip(chr(34))!r} is not an axis of an SE3 base" in msg
    fields, derived = msg.split("expected a scenario field (")[1].split("or a derived axis (")
    assert "translation_distance" in derived and "added_mass_anisotropy" in derived
    assert "inertia_scale" not in derived and "plant_m_error" in derived
    assert "maneuver.pT" in fields and "plant.m" in fields and "disturbance.force" in fields


@pytest.mark.parametrize("axis", ["translation_distance", "linear_speed0",
                                  "added_mass_anisotropy", "plant_m_error",
                                  "plant_offset_error_x", '"maneuver.pT"', '"vehicle.m"'])
def test_an_se3_axis_on_an_so3_base_is_refused(axis):
    with pytest.raises(SpecError, match="is not an axis of an SO3 base") as e:
        _spec(f"{axis} = {{ values = [1.0] }}", base="paper")
    assert "\n" not in str(e.value) and "inertia_scale" in str(e.value)


def test_an_unknown_axis_on_se3_is_named():
    with pytest.raises(SpecError, match="unknown axis 'maneuver.q0'"):
        _spec('"maneuver.q0" = { values = [1.0] }')


@pytest.mark.parametrize("axes, named", [
    ("added_mass_anisotropy = { values = [0.0] }", "grid.added_mass_anisotropy"),
    ("translation_distance = { values = [-1.0] }", "grid.translation_distance"),
    ("linear_speedT = { values = [-0.1] }", "grid.linear_speedT"),
])
def test_an_impossible_se3_value_is_a_spec_error_naming_the_axis(axes, named):
    with pytest.raises(SpecError, match=named):
        _spec(axes)


def test_added_mass_anisotropy_needs_an_added_mass():
    with pytest.raises(SpecError, match="needs the base's vehicle.added_mass"):
        _spec("added_mass_anisotropy = { values = [2.0] }", base="se3-docking")


def test_the_columns_are_the_groups_summary_and_the_bound_adds_its_own():
    se3 = columns(("actuator.C",), ("cubic",), group="SE3")
    assert [k for k in se3 if k.startswith("cubic.") and k[6:] in SE3_SUMMARY_KEYS] == [
        f"cubic.{k}" for k in SE3_SUMMARY_KEYS]
    assert not any(k[6:] in SUMMARY_KEYS for k in se3 if k.startswith("cubic."))
    so3 = columns(("actuator.C",), ("cubic",))
    assert "cubic.u_L2_J" in so3 and "cubic.ff_cost" not in so3 and "bound.cost" not in so3
    b = columns(("actuator.C",), ("cubic",), group="SE3", bound=True)
    assert b["cubic.ff_cost"] == b["bound.cost"] == "float"
    assert list(b)[-6:] == [f"bound.{k}" for k in ("cost", "bvp_status", "bvp_iterations",
                                                    "bvp_residual", "bvp_seconds", "error")]


def test_the_bound_key_is_a_boolean_and_absent_it_leaves_the_spec_as_it_was():
    axes = '"actuator.C" = { values = [0.5] }'
    assert _spec(axes, extra="bound = true").bound
    assert _spec(axes, extra="bound = true").doc["bound"] is True
    plain = _spec(axes, base="paper")
    assert not plain.bound and "bound" not in plain.doc
    with pytest.raises(SpecError, match="sweep.bound: must be true or false, got 1"):
        _spec(axes, extra="bound = 1")
    # an SO(3) spec's identity is what it was before the key existed (its fingerprint
    # from the code before it): a store of an old sweep resumes
    from test_sweep import SMALL

    assert sweep.loads_spec(SMALL.format(batch=2, count=4)).fingerprint == (
        "57969386a2af0c2a1daea8f0e5d36ce63f9e0a12008f9e5f3e9bf6bc58238322")


def test_the_se3_study_parses_in_the_vehicles_ranges():
    from sasaki.sweep.studies import BUILTIN

    s = sweep.loads_spec(BUILTIN["se3-claim"], "se3-claim")
    assert len(s.points) == 2048 and s.bound and s.group == "SE3"
    assert s.nominals == ("natural_quintic_tension", "cubic")
    for i in range(0, 2048, 97):  # every point is a scenario of the vehicle
        sc = s.scenario(i)
        p = s.points[i]
        assert 2.0 <= np.linalg.norm(sc.pT - sc.p0) <= 10.0
        assert 0.2 <= np.linalg.norm(sc.V0) <= 1.2 and 0.2 <= np.linalg.norm(sc.VT) <= 1.2
        assert 1.0 <= sc.added_mass[1, 1] / sc.added_mass[0, 0] <= 40.0
        assert _angle(sc.R0.T @ sc.RT) == pytest.approx(p["rotation_angle_deg"], abs=1e-9)


def test_the_bound_needs_a_two_point_manoeuvre():
    from sasaki.errors import ScenarioError
    from sasaki.experiment import bound

    with pytest.raises(SpecError, match="sweep.bound: the minimum-command bound is a "
                                        "two-point boundary problem"):
        _spec('"actuator.C" = { values = [0.5] }', base="waypoints", extra="bound = true")
    with pytest.raises(ScenarioError, match="has maneuver.waypoints"):
        bound(S.builtin("waypoints"))


def test_a_failed_point_marks_its_bound_skipped():
    from sasaki.sweep.point import failed_row

    s = _spec('"actuator.C" = { values = [0.5] }', extra="bound = true")
    row = failed_row(s, 0, s.points[0], "ValueError: x")
    assert row["bound.bvp_status"] == row["cubic.bvp_status"] == "skipped"


def test_the_model_error_axes_set_the_plants_mass_inertia_offset_and_actuator():
    """Each model-error axis, read back from the scenario's plant fields and from the
    plant's metric (``sasaki.metrics``, built as the model's): mass, inertia, the
    centre of mass's offset and the actuator, relative to the model's."""
    s = _one({"plant_m_error": 0.1, "plant_J_error_00": -0.2, "plant_J_error_01": 0.05,
              "plant_offset_error_x": 0.02, "plant_offset_error_z": -0.01,
              "plant_C_error": 0.5, "plant_K_error": -0.25})
    assert s.plant_m == pytest.approx(1.1 * AUV.m)
    J = AUV.J
    assert s.plant_J[0, 0] == pytest.approx(0.8 * J[0, 0])
    assert s.plant_J[0, 1] == s.plant_J[1, 0] == pytest.approx(
        J[0, 1] + 0.05 * math.sqrt(J[0, 0] * J[1, 1]))
    c0 = AUV.body_offset if AUV.body_offset is not None else np.zeros(3)
    assert np.allclose(s.plant_offset - c0, [0.02, 0.0, -0.01], atol=1e-15)
    assert (s.plant_C, s.plant_K) == (pytest.approx(1.5 * AUV.C), pytest.approx(0.75 * AUV.K))
    # the model is untouched, and the plant's metric differs from it where the error is
    assert s.m == AUV.m and np.array_equal(s.J, AUV.J)
    Ip = S.scenario_se3.build_metric(s.plant_J, s.plant_m, s.plant_offset, s.added_inertia,
                               s.added_mass)
    rigid = metrics.rigid_body(s.plant_J, s.plant_m, s.plant_offset)
    assert np.allclose(Ip - rigid, S.scenario_se3.build_metric(
        AUV.J, AUV.m, AUV.body_offset, AUV.added_inertia, AUV.added_mass) - metrics.rigid_body(
        AUV.J, AUV.m, AUV.body_offset), atol=1e-12)  # the fluid's part is the model's
    assert not np.allclose(Ip, s.metric)


def test_the_disturbance_fields_are_axes_on_se3():
    s = _one({"disturbance.constant[1]": 0.3, "disturbance.force[2]": -2.0})
    assert np.array_equal(s.disturbance, [0.0, 0.3, 0.0])
    assert np.array_equal(s.disturbance_force, [0.0, 0.0, -2.0])


@pytest.mark.slow
def test_the_se3_robustness_disturbance_is_a_tenth_of_the_quintics_peak_wrench():
    """The study's disturbance bounds are 10 % of the torque and force peaks of
    ``se3-auv``'s planned quintic (w = I W1 along it, 4001 samples): the constants
    measured once, checked here against a new solve."""
    from sasaki.experiment import plan
    from sasaki.sweep.studies import BUILTIN, SE3_PEAK_FORCE, SE3_PEAK_TORQUE

    sol = plan(AUV, "natural_quintic_tension", "c", time_limit=None)
    w = sol(np.linspace(0.0, AUV.T, 4001))[:, sol.spec.state["W1"]] @ AUV.metric.T
    for peak, part in ((SE3_PEAK_TORQUE, w[:, :3]), (SE3_PEAK_FORCE, w[:, 3:])):
        assert abs(np.linalg.norm(part, axis=1).max() - peak) < 0.005 * peak
    spec = sweep.loads_spec(BUILTIN["se3-robustness"], "se3-robustness")
    sc = [spec.scenario(i) for i in range(64)]
    assert max(np.linalg.norm(s.disturbance) for s in sc) <= 0.1 * SE3_PEAK_TORQUE
    assert max(np.linalg.norm(s.disturbance_force) for s in sc) <= 0.1 * SE3_PEAK_FORCE
