"""Model error and disturbance: ``[plant]``, ``[disturbance]`` and the variant systems.

* the defaults change nothing: no new tables printed, today's systems simulated;
* the variant with the plant equal to the model is the closed loop of today;
* the variant's plant rows against the rigid body written out here by hand
  (``Jp Omegadot = Jp Omega x Omega + tau + d``, ``C_p taudot + tau = K_p M``),
  with the controller's outputs those of today's system at the same state;
* the oscillator carries ``sin(2 pi f t)`` exactly, and the disturbed run is
  fourth order (step halving);
* validation names the field.
"""
from __future__ import annotations

import numpy as np
import pytest

from sasaki import scenario as S
from sasaki import so3
from sasaki.dynamics import load_system
from sasaki.errors import ScenarioError
from sasaki.layouts import LAYOUTS, PLANT_OF, slices
from sasaki.tracking import plant_params, simulate, tracking_params, tracking_system

PLANT_J = [[0.09, 0.004, 0.0], [0.004, 0.08, -0.002], [0.0, -0.002, 0.15]]


@pytest.fixture(scope="module")
def cubic():
    from sasaki.experiment import plan

    return plan(S.PAPER, "cubic")


def test_defaults_print_and_run_as_before():
    text = S.to_toml(S.PAPER)
    assert "[plant]" not in text and "[disturbance]" not in text
    assert "plant" not in S.PAPER.to_dict() and not S.PAPER.model_error
    assert tracking_system(S.PAPER, "cubic") == "tracking_cubic"
    s = S.PAPER.with_(plant_C=0.9)
    assert s.model_error and tracking_system(s, "cubic") == "tracking_cubic_plant"
    back = S.loads(S.to_toml(s))
    assert back.plant_C == 0.9 and back.plant_J is None and S.to_toml(back) == S.to_toml(s)


@pytest.mark.parametrize("table, key, value, message", [
    ("plant", "J", [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], "plant.J"),
    ("plant", "C", 0.0, "plant.C must be a finite number > 0"),
    ("plant", "Q", 1.0, "unknown key(s) ['Q'] in [plant]"),
    ("disturbance", "constant", [1.0, 2.0], "disturbance.constant"),
    ("disturbance", "frequency", -1.0, "disturbance.frequency must be a finite number > 0"),
    ("disturbance", "amplitude", [0.1, 0.0, 0.0], "disturbance.frequency is missing"),
    ("disturbance", "frequency", 1.0, "disturbance.amplitude is missing"),
])
def test_bad_plant_and_disturbance_name_the_field(table, key, value, message):
    text = S.to_toml(S.PAPER) + f"\n[{table}]\n{key} = {S._toml_value(value)}\n"
    with pytest.raises(ScenarioError) as e:
        S.loads(text)
    assert message in str(e.value)


@pytest.mark.parametrize("nominal", ["cubic", "natural_quintic_tension"])
def test_the_variant_with_the_plant_of_the_model_is_todays_loop(nominal):
    from sasaki.experiment import plan

    sol = plan(S.PAPER, nominal)
    base = simulate(S.PAPER, nominal, sol.y0)
    same = S.PAPER.with_(plant_J=S.PAPER.J, plant_C=S.PAPER.C, plant_K=S.PAPER.K)
    var = simulate(same, nominal, sol.y0)
    n = base.states.shape[1]
    assert var.states.shape[1] == n + 2
    # the same equations through other generated code: round-off only (the
    # states are O(1); 1e-11 is ~1e4 ulps accumulated over 2000 steps)
    assert np.abs(var.states[:, :n] - base.states).max() < 1e-11
    for k, v in base.summary().items():
        assert abs(var.summary()[k] - v) <= 1e-11 * abs(v), k
    assert np.allclose(var.switches, base.switches, rtol=0, atol=1e-12)


def _random_state(name, rng):
    y = np.zeros(sum(n for _, n in LAYOUTS[name]))
    for s in slices(name).values():
        y[s] = so3.exp(rng.normal(size=3)).ravel() if s.stop - s.start == 9 else \
            rng.normal(size=s.stop - s.start)
    return y


def test_the_plant_rows_are_the_disturbed_rigid_body(rng):
    """At random states: the variant's Omega and tau rows against the rigid body
    written out here, and its controller outputs against today's system."""
    sc = S.PAPER.with_(plant_J=PLANT_J, plant_C=0.6, plant_K=0.2, disturbance=[0.03, -0.01, 0.02],
                       disturbance_amplitude=[0.0, 0.05, -0.04], disturbance_frequency=0.7)
    name = tracking_system(sc, "cubic")
    var = load_system(name).bind(**tracking_params(sc, "cubic"))
    base = load_system("tracking_cubic").bind(**tracking_params(S.PAPER, "cubic"))
    sl, Jp = slices(name), np.array(PLANT_J)
    n_base = sum(n for _, n in LAYOUTS["tracking_cubic"])
    for _ in range(5):
        y = _random_state(name, rng)
        s, c = y[sl["osc"]]
        f, out = var.rhs(y), var.outputs(y)
        Om, tau = y[sl["Omega"]], y[sl["tau"]]
        d = np.array([0.03, -0.01, 0.02]) + np.array([0.0, 0.05, -0.04]) * s
        want = np.linalg.solve(Jp, np.cross(Jp @ Om, Om) + tau + d)
        assert np.abs(f[sl["Omega"]] - want).max() < 1e-13 * max(1, np.abs(want).max())
        M = out[var.system.output_slices["M"]]
        assert np.allclose(f[sl["tau"]], (0.2 * M - tau) / 0.6, rtol=1e-13, atol=1e-13)
        w = 2 * np.pi * 0.7
        assert np.allclose(f[sl["osc"]], [w * c, -w * s], rtol=1e-15, atol=0)
        # the controller sees only its model: its outputs (tau_d, tau_d_dot, M) are today's
        ref = base.outputs(y[:n_base])
        for k in ("tau_d", "tau_d_dot", "M_raw", "eR", "eOmega", "etau"):
            o = var.system.output_slices[k]
            assert np.allclose(out[o], ref[o], rtol=1e-12, atol=1e-12), k


def test_a_disturbed_run_is_fourth_order_and_carries_the_sinusoid(cubic):
    sc = S.PAPER.with_(plant_J=PLANT_J, disturbance=[0.05, 0.0, -0.05],
                       disturbance_amplitude=[0.0, 0.2, 0.0], disturbance_frequency=1.5,
                       samples=201, steps_per_sample=5)
    r1 = simulate(sc, "cubic", cubic.y0)
    r2 = simulate(sc.with_(steps_per_sample=10), "cubic", cubic.y0)
    r4 = simulate(sc.with_(steps_per_sample=20), "cubic", cubic.y0)
    osc = r4.field("osc")
    assert np.abs(osc[:, 0] - np.sin(2 * np.pi * 1.5 * r4.t)).max() < 1e-9
    e12 = np.abs(r1.states - r2.states).max()
    e24 = np.abs(r2.states - r4.states).max()
    # CF4: the difference shrinks 16x per halving (saturation switches are located)
    assert 11 < e12 / e24 < 22, (e12, e24)
    # the disturbance acts: the final attitude error differs from the undisturbed plant's
    calm = simulate(sc.with_(disturbance=None, disturbance_amplitude=None,
                             disturbance_frequency=None), "cubic", cubic.y0)
    assert abs(r4.summary()["final_eR_J"] - calm.summary()["final_eR_J"]) > 1e-4


def test_plant_params_default_to_the_model():
    p = plant_params(S.PAPER)
    J = S.PAPER.J
    assert p["Jp_00"] == J[0, 0] and p["Jp_01"] == 0.0 and p["C_p"] == S.PAPER.C
    assert p["w_d"] == 0.0 and p["d_x"] == 0.0 and p["a_z"] == 0.0
    Jinv = np.linalg.inv(J)
    assert p["Jpinv_11"] == Jinv[1, 1]
    assert set(PLANT_OF) == {"tracking_cubic", "tracking_quintic_tension", "tracking_min_command"}
