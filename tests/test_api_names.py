"""One naming scheme for the public solvers: ``R0, RT, Omega0, OmegaT, W1_0, W1_T``.

The deprecated ``R1``/``Omega1`` keywords still solve (with a warning naming the
new keyword), options are keyword-only, the end rates default to rest, ``J`` is
required by both solvers with one message, and ``integrate`` names a parameter
the system does not have.
"""
from __future__ import annotations

import inspect
import warnings

import numpy as np
import pytest

import sasaki
from sasaki import so3
from sasaki.errors import InputError
from sasaki.scenario import PAPER

J = np.diag([1.0, 1.6, 2.3])
RT = so3.exp(np.array([0.4, -0.3, 0.6]))
OMEGA_T = np.array([0.1, -0.2, 0.05])


def _cubic(**kw):
    kw.setdefault("J", J)
    return sasaki.solve_bvp("cubic", 2.0, np.eye(3), time_limit=None, **kw)


def test_end_states_are_named_RT_and_OmegaT():
    sol = _cubic(RT=RT, Omega0=np.zeros(3), OmegaT=OMEGA_T)
    assert so3.distance(sol.R(2.0), RT) < 1e-9
    assert np.abs(sol.angular_velocity(2.0) - OMEGA_T).max() < 1e-9
    assert {"T", "R0", "RT", "Omega0", "OmegaT"} <= set(sol.data)
    assert not {"R1", "Omega1"} & set(sol.data)
    assert np.array_equal(sol.data["RT"], RT) and np.array_equal(sol.data["OmegaT"], OMEGA_T)


def test_R1_and_Omega1_are_deprecated_aliases_that_solve_the_same():
    new = _cubic(RT=RT, Omega0=np.zeros(3), OmegaT=OMEGA_T)
    with pytest.warns(DeprecationWarning) as seen:
        old = _cubic(R1=RT, Omega0=np.zeros(3), Omega1=OMEGA_T)
    messages = sorted(str(w.message) for w in seen)
    assert any("use RT=" in m and "R1" in m for m in messages), messages
    assert any("use OmegaT=" in m and "Omega1" in m for m in messages), messages
    assert all(w.filename == __file__ for w in seen)  # it points at the caller's line
    assert np.array_equal(old.trajectory.states, new.trajectory.states)


def test_a_name_and_its_deprecated_alias_together_are_refused():
    with pytest.raises(InputError, match="R1 is the deprecated name of RT"):
        _cubic(RT=RT, R1=RT)


def test_solve_min_command_takes_the_same_names():
    with pytest.warns(DeprecationWarning, match="use RT="), \
            pytest.raises(InputError, match="C must be"):
        sasaki.solve_min_command(PAPER.T, PAPER.R0, R1=PAPER.RT, J=PAPER.J, C=-1.0, K=1.0)
    params = inspect.signature(sasaki.solve_min_command).parameters
    assert list(params)[:5] == ["T", "R0", "RT", "Omega0", "OmegaT"]


@pytest.mark.parametrize("fn, data", [("solve_bvp", 6), ("solve_spline", 3)])
def test_everything_after_the_problem_and_its_data_is_keyword_only(fn, data):
    params = list(inspect.signature(getattr(sasaki, fn)).parameters.values())
    assert all(p.kind is p.POSITIONAL_OR_KEYWORD for p in params[:data])
    assert params[data:] and all(p.kind is p.KEYWORD_ONLY for p in params[data:])
    assert "J" in [p.name for p in params[data:]]


def test_a_positional_option_is_a_type_error():
    with pytest.raises(TypeError, match="positional"):
        sasaki.solve_bvp("cubic", 2.0, np.eye(3), RT, np.zeros(3), np.zeros(3), J)


def test_the_end_rates_default_to_rest():
    rest = _cubic(RT=RT, Omega0=np.zeros(3), OmegaT=np.zeros(3))
    default = _cubic(RT=RT)
    assert np.array_equal(default.trajectory.states, rest.trajectory.states)
    assert np.abs(default.angular_velocity(np.array([0.0, 2.0]))).max() < 1e-9


def test_the_end_attitude_is_required():
    with pytest.raises(InputError, match="RT .the rotation at t = T. is required"):
        _cubic()


def test_both_solvers_require_J_with_one_message():
    with pytest.raises(InputError) as bvp:
        sasaki.solve_bvp("cubic", 2.0, np.eye(3), RT)
    with pytest.raises(InputError) as spline:
        sasaki.solve_spline("cubic", [0.0, 1.0, 2.0], [np.eye(3), RT, np.eye(3)])
    assert str(bvp.value) == str(spline.value)
    assert "J (the 3x3 symmetric positive-definite inertia) is required" in str(bvp.value)


def test_both_solvers_default_the_tension_to_zero():
    bvp = [sasaki.solve_bvp("cubic_tension", 2.0, np.eye(3), RT, J=J, **kw)
           for kw in ({}, {"eps": 0.0})]
    assert np.array_equal(bvp[0].trajectory.states, bvp[1].trajectory.states)
    assert bvp[0].params["eps"] == 0.0
    R = [np.eye(3), so3.exp(np.array([0.2, 0.1, 0.0])), RT]
    spline = [sasaki.solve_spline("cubic_tension", [0.0, 1.0, 2.0], R, J=J, **kw)
              for kw in ({}, {"eps": 0.0})]
    assert np.array_equal(spline[0].trajectory.states, spline[1].trajectory.states)
    assert spline[0].params["eps"] == 0.0


def test_scenario_data_use_the_public_names():
    d = PAPER.bvp_data()
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        sol = sasaki.solve_bvp("cubic", **d)
    assert so3.distance(sol.R(PAPER.T), PAPER.RT) < 1e-9


@pytest.mark.parametrize("system, listed", [("cubic", "J"), ("cubic_tension", "eps")])
def test_integrate_names_an_unknown_parameter_and_lists_the_systems(system, listed):
    y0 = np.zeros(18)
    y0[:9] = np.eye(3).ravel()
    with pytest.raises(InputError, match=r"'n_step' is not a parameter of system") as e:
        sasaki.integrate(system, y0, 1.0, n_step=4, J=J, eps=0.5)
    assert f"its parameters: J, Jinv{', eps' if listed == 'eps' else ''}" in str(e.value)


def test_integrate_still_takes_the_systems_parameters():
    y0 = np.zeros(18)
    y0[:9] = np.eye(3).ravel()
    y0[9:12] = [0.2, -0.1, 0.3]
    tr = sasaki.integrate("cubic_tension", y0, 1.0, n_steps=8, method="rk8", J=J, eps=0.5)
    assert tr.states.shape == (9, 18)


def test_both_solvers_take_no_time_limit_as_none():
    R = [np.eye(3), RT]
    spline = sasaki.solve_spline("cubic", [0.0, 2.0], R, J=J, Omega0=np.zeros(3),
                                 OmegaT=np.zeros(3), time_limit=None)
    bvp = _cubic(RT=RT)
    assert abs(spline.cost - bvp.cost) < 1e-8 * bvp.cost  # the same problem, two routes
