"""The true plant of the SE(3) closed loops: its metric, actuator and disturbance wrench.

Independent routes:
* with the plant of the model (``Ip = I``, ``C_p = C``, ``K_p = K``, ``d = 0``) the
  loop is the one committed before the plant was added (its generated numpy module,
  read from git), on random states, to 1e-12;
* the plant rows against the disturbed rigid body written out here in numpy
  (``Ip xi' = ad_xi^T Ip xi + w + d``, ``C_p w' + w = K_p M``), and the controller's
  outputs the same whatever the plant (it knows only the model);
* a body at rest under a constant wrench settles where the closed form says:
  ``K_g e_g = d (1 - r + r a) / (r a)`` with ``r = K_p / K``, ``a = C k_tau``;
* scenarios: ``[plant]`` and ``[disturbance]`` on SE(3), their names for a sweep,
  their errors, and ``simulate`` with them and with the minimum-command nominal.
"""
from __future__ import annotations

import importlib.util
import subprocess

import numpy as np
import pytest
from _se3_loop import _metric, _params, _random_state, plant_params

from sasaki import scenario as sc
from sasaki import se3, so3
from sasaki.dynamics import load_system
from sasaki.errors import InputError, ScenarioError
from sasaki.group import SE3
from sasaki.layouts import SE3_PLANT_PARAMS, slices
from sasaki.scenario_se3 import pose

G = SE3()
#: the commit whose generated SE(3) loops had no plant parameters
BEFORE = "9928843"


def _committed_module(name: str, tmp_path):
    """The generated numpy module of ``name`` as committed at :data:`BEFORE`."""
    path = tmp_path / f"numpy_{name}_before.py"
    try:
        text = subprocess.run(["git", "show", f"{BEFORE}:generated/numpy_{name}.py"],
                              capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip(f"no git history with {BEFORE}")
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(f"before_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["se3_tracking_cubic", "se3_tracking_quintic_tension"])
def test_with_the_model_plant_the_loop_is_the_committed_one(name, tmp_path):
    before = _committed_module(name, tmp_path)
    assert not set(SE3_PLANT_PARAMS) & {p for p, _ in before.PARAMS}
    rng = np.random.default_rng(21)
    s = load_system(name, "numpy")
    for M_max in (1e100, 2.0):
        I = _metric(rng)  # noqa: E741
        p = _params(name, I, M_max)
        explicit = {**p, **plant_params(I, p["C"], p["K"], np.zeros(6))}
        for _ in range(4):
            y = _random_state(name, rng)
            for fn in ("rhs", "outputs"):
                ref = getattr(before, fn)(y, **p)
                for got in (getattr(s, fn)(y, **p), getattr(s, fn)(y, **explicit)):
                    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()


def _plant_case(name: str, seed: int):
    rng = np.random.default_rng(seed)
    I, Ip = _metric(rng), _metric(rng)  # noqa: E741
    d = rng.normal(size=6)
    p = _params(name, I, 3.0)
    return rng, p, {**p, **plant_params(Ip, 0.07, 0.8, d)}, Ip, d


@pytest.mark.parametrize("name", ["se3_tracking_cubic", "se3_tracking_min_command"])
def test_the_plant_rows_are_the_disturbed_rigid_body(name):
    rng, model, p, Ip, d = _plant_case(name, 3)
    s = load_system(name, "numpy")
    sl, o = slices(name), s.output_slices
    for _ in range(4):
        y = _random_state(name, rng)
        f, out = s.rhs(y, **p), s.outputs(y, **p)
        xi, w, M = y[sl["xi"]], y[sl["w"]], out[o["M"]]
        assert np.allclose(Ip @ f[sl["xi"]], se3.ad(xi).T @ Ip @ xi + w + d,
                           rtol=0, atol=1e-12 * np.abs(f[sl["xi"]]).max())
        assert np.allclose(0.07 * f[sl["w"]] + w, 0.8 * M, rtol=0, atol=1e-12)
        # the controller knows the model only: every output but u is the same
        # with the model's plant, and u = I^-1 w' + nabla_xi (I^-1 w) with the true w'
        ref = s.outputs(y, **model)
        for k, sk in o.items():
            if k != "u":
                assert np.array_equal(out[sk], ref[sk]), k
        w_dot_model = s.rhs(y, **model)[sl["w"]]
        du = np.linalg.solve(model["I"], f[sl["w"]] - w_dot_model)
        assert np.allclose(out[o["u"]] - ref[o["u"]], du, rtol=0, atol=1e-10)
        # the nominal moves on its own
        assert np.array_equal(f[sl["gd"].start:], s.rhs(y, **model)[sl["gd"].start:])


def test_at_rest_at_the_reference_the_wrench_accelerates_the_plant():
    """Zero error, no motion, no actuator wrench: the feed-forward is zero and
    ``xi' = Ip^-1 d``."""
    name = "se3_tracking_cubic"
    _, _, p, Ip, d = _plant_case(name, 4)
    sl = slices(name)
    y = np.zeros(sum(s.stop - s.start for s in sl.values()))
    g = G.exp(np.array([0.3, -0.2, 0.5, 1.0, 2.0, -1.0]))
    y[sl["g"]] = y[sl["gd"]] = g.ravel()
    f = load_system(name, "numpy").rhs(y, **p)
    assert np.allclose(f[sl["xi"]], np.linalg.solve(Ip, d), rtol=1e-13, atol=0)
    assert np.abs(f[sl["w"]]).max() < 1e-13  # g^-1 g_d is the identity to rounding


def settled_error(d: np.ndarray, p: dict) -> np.ndarray:
    """The configuration error ``e_g`` (6,) where a body pushed by the constant wrench
    ``d`` comes to rest on a nominal at rest, in closed form.

    At rest ``xi = 0``, ``w = -d`` (the plant) and ``w = K_p M`` (its actuator).  The
    controller's model has the body accelerate, ``xi' = I^-1 w``, so along its flow
    ``w_d' = -K_xi I^-1 w``; with ``r = K_p / K``, ``a = C k_tau`` the command gives
    ``w = r (w + C w_d' - a (w - w_d))``, and ``w_d = -K_g e_g``."""
    r, a = p["K_p"] / p["K"], p["C"] * p["k_tau"]
    Kg = np.array([p["k_R"]] * 3 + [p["k_p"]] * 3)
    Kxi = np.array([p["k_Omega"]] * 3 + [p["k_v"]] * 3)
    w = -d
    w_d = (w * (1 - r + r * a) + r * p["C"] * Kxi * np.linalg.solve(p["I"], w)) / (r * a)
    return -w_d / Kg


def test_a_constant_wrench_settles_at_the_closed_form_offset():
    """A nominal at rest, a wrench ``d`` on a plant whose actuator gain is off by
    ``r = K_p / K`` (:func:`settled_error`): the offset reads the model's ``I`` (the
    controller's), not the plant's.  The closed form's state is a rest point of the
    generated loop, and the loop started at the reference settles there."""
    name = "se3_tracking_cubic"
    rng = np.random.default_rng(8)
    I, Ip = _metric(rng), _metric(rng)  # noqa: E741
    d = np.array([0.03, -0.02, 0.04, 0.5, -0.3, 0.2])
    p = {**_params(name, I), **plant_params(Ip, 0.06, 0.9, d)}
    sl = slices(name)
    s = load_system(name, "numpy")
    y = np.zeros(sum(sl_.stop - sl_.start for sl_ in sl.values()))
    y[sl["gd"]] = np.eye(4).ravel()
    # the pose of that error: e_R = sin(angle) axis (Q = R^T), e_p = R^T p
    e = settled_error(d, p)
    R = so3.exp(np.arcsin(np.linalg.norm(e[:3])) * e[:3] / np.linalg.norm(e[:3]))
    y[sl["g"]] = pose(R, R @ e[3:]).ravel()
    y[sl["w"]] = -d
    f = s.rhs(y, **p)
    assert np.abs(f[: sl["L2"].start]).max() < 1e-12 and not f[sl["gd"].start:].any()
    y[sl["g"]], y[sl["w"]] = np.eye(4).ravel(), 0.0
    Y = s.integrate_fixed(y, 0.0, 1e-2, 1500, "cf4", **p)
    assert np.abs(s.outputs(Y[-1], **p)[s.output_slices["eg"]] - e).max() < 1e-4
    assert np.abs(Y[-1, sl["w"]] + d).max() < 1e-3 and np.abs(Y[-1, sl["xi"]]).max() < 1e-4


def test_the_plant_parameters_are_checked():
    name = "se3_tracking_cubic"
    rng = np.random.default_rng(1)
    I = _metric(rng)  # noqa: E741
    p = {**_params(name, I), **plant_params(_metric(rng), 0.07, 0.8, np.zeros(6))}
    y = _random_state(name, rng)
    s = load_system(name, "numpy")
    with pytest.raises(TypeError, match="missing scalar parameter 'd_5'"):
        s.rhs(y, **{k: v for k, v in p.items() if k != "d_5"})
    with pytest.raises(InputError, match="Ipinv_ij must be the entries of the inverse of Ip"):
        s.rhs(y, **{**p, "Ipinv_01": p["Ipinv_01"] + 0.1})
    with pytest.raises(ValueError, match="the plant metric Ip"):
        s.rhs(y, **{**p, "Ip_00": -1.0})


# -- scenarios -------------------------------------------------------------------------------

def _docking() -> sc.Scenario:
    return sc.builtin("se3-docking")


def test_plant_and_disturbance_by_their_toml_names():
    from sasaki.tracking import tracking_params

    s = _docking()
    assert not s.model_error
    p0 = tracking_params(s, "cubic")
    assert all(p0[f"Ip_{i}{j}"] == s.metric[i, j] for i in range(6) for j in range(i, 6))
    J = s.J * 1.2
    t = s.with_(**{"plant.m": 1.1 * s.m, "plant.J": J.tolist(), "plant.offset": [0.0, 0.01, 0.05],
                   "plant.C": 1.1 * s.C, "plant.K": 0.9, "disturbance.constant": [0.0, 0.0, 0.1],
                   "disturbance.force": [1.0, -2.0, 0.0]})
    assert t.model_error and sc.loads(sc.to_toml(t)) == t
    assert "[plant]" in sc.to_toml(t) and t.to_dict()["disturbance"]["force"] == [1.0, -2.0, 0.0]
    p = tracking_params(t, "cubic")
    # the plant's metric is rigid_body(J, m, offset) written out: diag(J, m) moved to the
    # reference point c by the twist map (omega, v) -> (omega, v + omega x (-c))
    c, m = np.array([0.0, 0.01, 0.05]), 1.1 * s.m
    T = np.eye(6)
    T[3:, :3] = so3.hat(c)  # the centre of mass at -c: v_cm = v + omega x (-c) = v + c x omega
    Ip = T.T @ np.block([[J, np.zeros((3, 3))], [np.zeros((3, 3)), m * np.eye(3)]]) @ T
    assert np.allclose([p[f"Ip_{i}{j}"] for i in range(6) for j in range(i, 6)],
                       [Ip[i, j] for i in range(6) for j in range(i, 6)], rtol=1e-14, atol=1e-14)
    assert (p["C_p"], p["K_p"]) == (1.1 * s.C, 0.9)
    assert [p[f"d_{k}"] for k in range(6)] == [0.0, 0.0, 0.1, 1.0, -2.0, 0.0]
    assert p["C"] == s.C and np.array_equal(p["I"], s.metric)  # the model stays


@pytest.mark.parametrize("edit, match", [
    ({"plant.m": -1.0}, r"plant.m must be a finite number > 0"),
    ({"plant.J": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]}, r"plant.J must be positive definite"),
    ({"plant.offset": [1.0, 2.0]}, r"plant.offset must be a real 3-vector"),
    ({"plant.C": 0.0}, r"plant.C must be a finite number > 0"),
    ({"disturbance.force": "x"}, r"disturbance.force must be a real 3-vector"),
    ({"disturbance.amplitude": [1.0, 0, 0]},
     r"unknown key\(s\) \['amplitude'\] in \[disturbance\] of an SE3 scenario; expected "
     r"\['constant', 'force'\]; disturbance.amplitude is SO\(3\)-only \(the SE\(3\) closed "
     r"loops take a constant disturbance wrench"),
    ({"disturbance.frequency": 1.0}, r"disturbance.frequency is SO\(3\)-only"),
])
def test_bad_plant_values_name_the_key(edit, match):
    with pytest.raises(ScenarioError, match=match) as e:
        _docking().with_(**edit)
    assert "\n" not in str(e.value)


def test_a_plant_key_of_se3_on_so3_says_so():
    with pytest.raises(ScenarioError, match=r'plant.m is SE\(3\)-only \(set vehicle.group = '):
        sc.PAPER.with_(**{"plant.m": 2.0})


def test_simulate_with_a_plant_and_a_disturbance():
    """``simulate`` with ``[plant]`` and ``[disturbance]``: a force on the docking body
    moves its final pose error by the rest offset of :func:`settled_error` (the nominal
    ends slow, at 2 cm/s, so to 1%), and a heavier plant alone barely changes it."""
    from sasaki.experiment import plan
    from sasaki.tracking import simulate, tracking_params

    s = _docking().with_(nominals=("cubic",))
    sol = plan(s, "cubic", "numpy")
    base = simulate(s, "cubic", sol.y0, "numpy")
    f = np.array([0.0, 0.4, 0.0])
    t = s.with_(**{"disturbance.force": f.tolist(), "plant.m": 1.05 * s.m})
    pushed = simulate(t, "cubic", sol.y0, "numpy")
    assert pushed.error_estimate < 1e-6
    assert pushed.summary()["final_ep_I"] > 100 * base.summary()["final_ep_I"]
    rest = settled_error(np.concatenate([np.zeros(3), f]), tracking_params(t, "cubic"))
    moved = pushed.outputs["eg"][-1] - base.outputs["eg"][-1]
    assert np.abs(moved - rest).max() < 1e-2 * np.abs(rest).max()


@pytest.mark.slow
def test_the_min_command_nominal_on_se3_is_planned_and_tracked():
    """``min_command`` on SE(3): solved from the natural quintic's curve and tracked
    from the scenario's offset, the errors decaying (slow: its boundary problem over
    the docking's 30 s takes minutes on numpy, and the loop's C minutes of gcc)."""
    from sasaki.experiment import plan, track

    s = _docking()
    sol = plan(s, "min_command", time_limit=1200)
    assert sol.system_name == "se3_min_command" and sol.cost > 0
    # tracked as the experiment tracks it: the nominal reset to the planned curve (its
    # e^(t / C) modes over the docking's 30 s leave it when integrated from y0 alone)
    # (at the docking's 25 ms steps its estimated error is 3.8e-5: four times the steps)
    r = track(s.with_(nominals=("min_command",), **{"output.steps_per_sample": 16}),
              "min_command", sol)
    assert r.error_estimate < 1e-6
    eR, ep = np.linalg.norm(r.outputs["eR"], axis=1), np.linalg.norm(r.outputs["ep"], axis=1)
    assert eR[-1] < eR[0] / 10 and ep[-1] < ep[0] / 10


@pytest.mark.slow
def test_cli_simulate_with_a_plant_a_disturbance_and_the_min_command(tmp_path):
    """``sasaki simulate`` on an SE(3) scenario with ``[plant]``, ``[disturbance]`` and
    the minimum-command nominal: the table, and the scenario recorded with its plant."""
    import json
    import sys

    s = _docking().with_(nominals=("min_command",), **{"plant.m": 10.0, "plant.C": 0.55,
                                                       "disturbance.force": [0.0, 0.1, 0.0]})
    toml, out = tmp_path / "s.toml", tmp_path / "run"
    toml.write_text(sc.to_toml(s))
    p = subprocess.run([sys.executable, "-m", "sasaki.cli", "simulate", "--scenario", str(toml),
                        "--out", str(out), "--no-plots"],
                       capture_output=True, text=True, timeout=2400)
    assert p.returncode == 0, p.stderr
    assert "min_command" in p.stdout and "final_ep_I" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["plant"] == {"m": 10.0, "C": 0.55}
    assert summary["scenario"]["disturbance"] == {"force": [0.0, 0.1, 0.0]}
    assert sc._from_tables(summary["scenario"]) == s
