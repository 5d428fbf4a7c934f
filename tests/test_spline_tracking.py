"""Tracking a spline: waypoint scenarios and the actuated loop across knots.

* ``[[maneuver.waypoints]]``: every bad value is a ScenarioError naming the
  field and the waypoint's index; the TOML round trip is exact; the spline
  solved from a scenario meets its waypoints and velocities.
* The nominal carried by the closed loop is the spline: ``Rd``, ``W0..Wk``
  agree with ``sol(t)`` at every sample across knots placed off the step
  grid, and do not without the resets at the knots.
* The run stays fourth order across knots (the field jumps there).
* Zero offset: the errors stay at integration-error level where the
  controller's jets are continuous; at a cubic's velocity knot ``W1`` jumps
  and ``e_tau`` jumps by ``J [W1]``, then decays as ``exp(-k_tau t)``.
"""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from sasaki import scenario as S
from sasaki import tracking
from sasaki.errors import ScenarioError
from sasaki.layouts import NOMINAL_OF, slices
from sasaki.tracking import initial_state, jnorm, simulate, tracking_params

REPO_ROOT = Path(__file__).resolve().parents[1]
SHIPPED = REPO_ROOT / "scenarios" / "waypoints.toml"
NOMINALS = ("natural_quintic_tension", "cubic")
#: knot times off the 2.5 ms step grid (165.48, 360.84, 538.36 steps): every
#: segment starts and ends with a partial step
TIMES = (0.0, 0.4137, 0.9021, 1.3459, 1.9)
V_KNOT = 2  # the interior waypoint whose velocity is given


def _tables(velocity_knot: bool = True) -> dict:
    d = S.PAPER.to_dict()
    wps = [{"t": TIMES[0], "R": [0.0, 0.0, 0.0], "Omega": [0.8, -0.6, 0.4]},
           {"t": TIMES[1], "R": {"rotvec_deg": [20.0, -15.0, 10.0]}},
           {"t": TIMES[2], "R": [0.6, -0.2, 0.5]},
           {"t": TIMES[3], "R": {"quaternion": [0.4, -0.2, 0.4, 0.8], "order": "xyzw"}},
           {"t": TIMES[4], "R": [1.2, -0.6, 1.0], "Omega": [-0.7, 1.1, -0.6]}]
    if velocity_knot:
        wps[V_KNOT]["Omega"] = [0.3, 0.1, -0.2]
    d["maneuver"] = {"waypoints": wps}
    d["output"] = {"samples": 381, "steps_per_sample": 2}
    return d


SCENARIO = S._from_tables(_tables(), "test")


@pytest.fixture(scope="module")
def splines():
    from sasaki.experiment import plan

    return {n: plan(SCENARIO, n) for n in NOMINALS}


@pytest.fixture(scope="module")
def plain_cubic():
    """The scenario without the velocity knot, and its cubic spline."""
    from sasaki.experiment import plan

    sc = S._from_tables(_tables(velocity_knot=False))
    return sc, plan(sc, "cubic")


@pytest.fixture(scope="module")
def runs(splines):
    return {n: simulate(SCENARIO, n, spline=splines[n]) for n in NOMINALS}


def _tracking_name(nominal: str) -> str:
    return S.NOMINALS[nominal][1]


def _nominal_error(r, sol) -> float:
    """max over samples and nominal fields of |loop - sol(t)| / max(1, max |sol|)."""
    name = _tracking_name(r.nominal)
    sl, ref = slices(name), sol(r.t)
    return max(
        np.abs(r.states[:, sl["Rd" if f == "R" else f]] - ref[:, s]).max()
        / max(1.0, np.abs(ref[:, s]).max())
        for f, s in slices(NOMINAL_OF[name]).items()
    )


# ---------------------------------------------------------------------------
# the scenario tables
# ---------------------------------------------------------------------------
def _bad(edit) -> dict:
    d = copy.deepcopy(_tables())
    edit(d["maneuver"]["waypoints"], d)
    return d


BAD = [
    (lambda w, d: d["maneuver"].update(T=2.0),
     "maneuver: ['T'] cannot be given with maneuver.waypoints"),
    (lambda w, d: d["maneuver"].update(Omega0=[0, 0, 0]),
     "maneuver: ['Omega0'] cannot be given with maneuver.waypoints"),
    (lambda w, d: w.__delitem__(slice(1, None)), "at least 2 waypoints, got 1"),
    (lambda w, d: w[0].update(t=0.1), "maneuver.waypoints[0].t must be 0"),
    (lambda w, d: w[3].update(t=0.9021),
     "maneuver.waypoints[3].t = 0.9021 must be greater than waypoints[2].t = 0.9021"),
    (lambda w, d: w[2].update(t=True), "maneuver.waypoints[2].t must be a real number"),
    (lambda w, d: w[1].update(omega=[0, 0, 0]),
     "maneuver.waypoints[1]: unknown key(s) ['omega']"),
    (lambda w, d: w[4].pop("R"), "maneuver.waypoints[4]: missing R"),
    (lambda w, d: w[1].update(R=[1.0, 0.0, 0.0, 0.0]),
     "maneuver.waypoints[1].R has 4 numbers, a quaternion whose order is not stated"),
    (lambda w, d: w[3].update(R=[[1, 0, 0], [0, 1, 0], [0, 0, -1]]),
     "maneuver.waypoints[3].R"),
    (lambda w, d: w[2].update(Omega=[1.0, 2.0]), "maneuver.waypoints[2].Omega"),
    (lambda w, d: d["maneuver"].update(waypoints=[1, 2]), "must be a list of tables"),
    (lambda w, d: d["nominal"].update(trajectories=["cubic", "min_command"]),
     "with maneuver.waypoints the nominals are splines"),
]


@pytest.mark.numpy_only
@pytest.mark.parametrize("edit, message", BAD)
def test_bad_waypoints_name_the_field_and_the_index(edit, message):
    with pytest.raises(ScenarioError) as e:
        S._from_tables(_bad(edit), "file.toml")
    assert str(e.value).startswith("file.toml: ") and message in str(e.value), str(e.value)


@pytest.mark.numpy_only
def test_waypoint_toml_round_trip_is_exact():
    for sc in (SCENARIO, S.load(SHIPPED)):
        text = S.to_toml(sc)
        back = S.loads(text)
        assert S.to_toml(back) == text
        assert back.to_dict() == sc.to_dict()
        for f in ("times", "rotations", "velocities"):
            assert np.array_equal(getattr(back.waypoints, f), getattr(sc.waypoints, f),
                                  equal_nan=True), f
        assert back.T == sc.waypoints.times[-1] and np.array_equal(back.RT, sc.RT)


@pytest.mark.numpy_only
def test_waypoint_scenario_fields_and_refusals():
    sc = SCENARIO
    assert sc.T == 1.9 and np.array_equal(sc.Omega0, [0.8, -0.6, 0.4])
    d = sc.spline_data("cubic")
    assert set(d["velocities"]) == {V_KNOT} and d["problem"] == "cubic"
    assert "eps1" not in d and S.SPLINES["natural_quintic_tension"] == "natural_quintic_tension"
    # a natural end: no Omega on the last waypoint
    t = _tables()
    del t["maneuver"]["waypoints"][-1]["Omega"]
    free = S._from_tables(t)
    assert free.OmegaT is None and free.spline_data("cubic")["OmegaT"] is None
    with pytest.raises(ScenarioError, match="its nominals are splines"):
        sc.bvp_data("cubic")
    with pytest.raises(ScenarioError, match="no maneuver.waypoints"):
        S.PAPER.spline_data("cubic")
    with pytest.raises(ScenarioError, match="cannot be given with maneuver.waypoints"):
        sc.with_(T=3.0)
    assert sc.with_(k_R=3.0).waypoints.given == sc.waypoints.given
    # the two-point form is untouched: no trace of waypoints in its tables
    assert S.PAPER.waypoints is None and "waypoints" not in S.to_toml(S.PAPER)


@pytest.mark.parametrize("nominal", NOMINALS)
def test_spline_meets_the_scenarios_waypoints(splines, nominal):
    sol, w = splines[nominal], SCENARIO.waypoints
    assert np.array_equal(sol.knots, w.times)
    # attitudes to the solver's tolerance (1e-10 residual)
    for i, t in enumerate(w.times):
        assert np.abs(sol.R(t) - w.rotations[i]).max() < 1e-9, i
    given = ~np.isnan(w.velocities).any(axis=1)
    assert given.tolist() == [True, False, True, False, True]
    for i in np.flatnonzero(given):
        assert np.abs(sol.field("W0", w.times[i]) - w.velocities[i]).max() < 1e-9, i


# ---------------------------------------------------------------------------
# the loop carries the spline
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("nominal", NOMINALS)
def test_nominal_in_the_loop_is_the_spline(splines, runs, nominal):
    """At all 381 samples (knots off the grid): the spline is exact to its
    int_tol 1e-10, CF4 at h = 2.5 ms to the run's estimate (~1e-8 on the
    plant; the nominal's part measured 6e-10 scaled); 1e-8 is far below the
    top-jet jumps (tens to hundreds) that a missed reset leaves."""
    r = runs[nominal]
    assert r.error_estimate < 1e-7
    assert _nominal_error(r, splines[nominal]) < 1e-8


@pytest.mark.filterwarnings("ignore::sasaki.errors.AccuracyWarning")
@pytest.mark.parametrize("nominal", NOMINALS)
def test_without_the_resets_the_nominal_leaves_the_spline(splines, monkeypatch, nominal):
    """The check above fails when the knots are ignored (the jets then follow one
    flow through every knot): either the run diverges or the jets are far off."""
    monkeypatch.setattr(tracking, "_reset_nominal", lambda y, start, name: y.copy())
    try:
        r = simulate(SCENARIO, nominal, spline=splines[nominal])
    except FloatingPointError:  # the quintic's flow past its knots blows up
        return
    assert _nominal_error(r, splines[nominal]) > 1.0


@pytest.mark.parametrize("nominal", NOMINALS)
def test_fourth_order_across_knots(splines, nominal):
    """Halving h divides the change in the run by ~2^4 = 16 (measured 15.5-16.7,
    with and without saturation); a step straddling a knot would drop the run to
    first order (ratio ~2)."""
    sol = splines[nominal]
    ys = [simulate(SCENARIO.with_(steps_per_sample=k), nominal, spline=sol).states
          for k in (1, 2, 4)]
    ratio = np.abs(ys[0] - ys[1]).max() / np.abs(ys[1] - ys[2]).max()
    assert 12.0 < ratio < 21.0, ratio


def _zero_offset(sc, nominal, sol):
    """``sc`` with R(0) = R_d(0), Omega(0) = Omega_d(0), tau(0) = tau_d(0), no saturation."""
    from sasaki.dynamics import load_system

    sc0 = sc.with_(offset_angle_deg=0.0, offset_Omega=[0.0, 0.0, 0.0], M_max=None)
    s = load_system(_tracking_name(nominal))
    b = s.bind(**tracking_params(sc0, nominal))
    tau_d0 = b.outputs(initial_state(sc0, nominal, sol.starts[0]))[s.output_slices["tau_d"]]
    return sc0.with_(tau0=tau_d0)


@pytest.mark.parametrize("nominal", NOMINALS)
def test_zero_offset_tracks_the_spline_across_knots(splines, plain_cubic, nominal):
    """Where W0, W1, W2 (all the controller reads) are continuous, the errors
    stay at integration-error level (measured <= 1.3e-9) across the knots: the
    quintic through all of SCENARIO's, the cubic where no velocity is given."""
    sc, sol = (SCENARIO, splines[nominal]) if nominal == "natural_quintic_tension" else plain_cubic
    r = simulate(_zero_offset(sc, nominal, sol), nominal, spline=sol)
    for k in ("eR", "eOmega", "etau"):
        assert r.norms[k].max() < 1e-8, (k, r.norms[k].max())


def test_cubic_velocity_knot_kicks_the_torque_error(splines):
    """At a cubic's velocity knot W1 jumps, so does tau_d (by J [W1], the errors
    being zero), while tau cannot: e_tau jumps from ~0 to |J [W1]|_J and then
    decays as exp(-k_tau (t - t_k)) (the loop's e_tau dynamics, unsaturated)."""
    sol = splines["cubic"]
    r = simulate(_zero_offset(SCENARIO, "cubic", sol), "cubic", spline=sol)
    tk, t_next = TIMES[V_KNOT], TIMES[V_KNOT + 1]
    jump = sol.jumps[V_KNOT - 1, 1]
    assert np.abs(jump).max() > 0.1  # a real jump, not round-off
    e0 = float(jnorm(SCENARIO.J @ jump, SCENARIO.J))
    before = r.t < tk
    assert r.norms["etau"][before].max() < 1e-9
    after = (r.t > tk) & (r.t < t_next)
    predicted = e0 * np.exp(-SCENARIO.k_tau * (r.t[after] - tk))
    assert np.abs(r.norms["etau"][after] - predicted).max() < 1e-8 * e0


def test_a_saturation_change_at_a_knot_is_a_switch(plain_cubic):
    """The cubic's top jet jumps at every knot, and with it its command: on the
    plain scenario it crosses |M|_2 = M_max at all three interior knots (in
    saturation at the paper's offset).  Each is reported at the knot's time, and
    the samples either side agree (saturated on one side only)."""
    sc, sol = plain_cubic
    r = simulate(sc, "cubic", spline=sol)
    at_knots = [t for t in r.switches if t in TIMES]
    assert at_knots == list(TIMES[1:-1]), r.switches
    sat = r.saturated()
    dt = r.t[1] - r.t[0]
    for tk in at_knots:
        i = int(np.floor(tk / dt))
        assert sat[i] != sat[i + 1], tk


# ---------------------------------------------------------------------------
# the experiment on a waypoint scenario
# ---------------------------------------------------------------------------
def test_run_writes_the_splines_and_their_knots(tmp_path, splines):
    from sasaki.experiment import run
    from sasaki.spline import load_spline

    summary = run(SCENARIO, tmp_path, plots=False)
    for n in NOMINALS:
        ns = summary["nominal_solutions"][n]
        assert ns["problem"] == S.SPLINES[n] and ns["knots"] == list(TIMES)
        back = load_spline(tmp_path / f"nominal_{n}.npz")
        assert back.cost == pytest.approx(splines[n].cost, rel=1e-12)
        assert summary[n] == pytest.approx(simulate(SCENARIO, n, spline=back).summary(),
                                           rel=1e-12)
    assert summary["scenario"]["maneuver"]["waypoints"][1]["R"] == {
        "rotvec_deg": [20.0, -15.0, 10.0]}


def test_simulate_refuses_a_mismatched_spline(splines):
    with pytest.raises(ValueError, match="needs system 'cubic'"):
        simulate(SCENARIO, "cubic", spline=splines["natural_quintic_tension"])
    with pytest.raises(ValueError, match="not both"):
        simulate(SCENARIO, "cubic", splines["cubic"].y0, spline=splines["cubic"])
    longer = S._from_tables({**_tables(), "maneuver": {"waypoints": [
        {"t": 0.0, "R": [0.0, 0.0, 0.0]}, {"t": 2.5, "R": [0.1, 0.0, 0.0]}]}})
    with pytest.raises(ValueError, match="the scenario runs on"):
        simulate(longer, "cubic", spline=splines["cubic"])
