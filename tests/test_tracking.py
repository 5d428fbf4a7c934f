"""Closed-loop tracking: the generated systems checked by independent routes.

* ``tau_d_dot`` (derived symbolically as a Lie derivative) against finite
  differences of ``tau_d`` along the simulated flow and along the vector
  field at random states;
* the paper's actuator-error claim e_tau(t) = e_tau(0) exp(-k_tau t);
* zero offset: the errors stay at integration-error level;
* the proxy input u against a finite difference of J^-1 tau (the triple
  integrator nabla^2 Rdot = R hat(u));
* the integrated cumulative L2 against a quadrature of the sampled norms;
* the nominal carried by the closed loop against the BVP solution's own
  trajectory;
* step refinement, and the paper's qualitative claims.
"""
from __future__ import annotations

import numpy as np
import pytest

from sasaki import so3
from sasaki.layouts import LAYOUTS, PLANT_OF, TRACKING_SYSTEMS, slices
from sasaki.scenario import NOMINALS as S_NOMINALS
from sasaki.scenario import PAPER
from sasaki.tracking import SUMMARY_KEYS, jnorm, plant_params, simulate, tracking_params

NOMINALS = ("natural_quintic_tension", "cubic")


@pytest.fixture(scope="module")
def solutions():
    from sasaki.experiment import plan

    return {n: plan(PAPER, n) for n in NOMINALS}


@pytest.fixture(scope="module")
def paper_runs(solutions):
    return {n: simulate(PAPER, n, solutions[n].y0) for n in NOMINALS}


@pytest.fixture(scope="module")
def fine_runs(solutions):
    """Output every 2.5e-4 s: for difference quotients and quadratures of samples."""
    sc = PAPER.with_(samples=8001, steps_per_sample=1)
    return {n: simulate(sc, n, solutions[n].y0) for n in NOMINALS}


def _fd_time(x, dt):
    """4th-order central difference along axis 0 (interior points only)."""
    return (x[:-4] - 8 * x[1:-3] + 8 * x[3:-1] - x[4:]) / (12 * dt)


@pytest.mark.parametrize("nominal", NOMINALS)
def test_tau_d_dot_matches_finite_differences_along_the_flow(paper_runs, nominal):
    r = paper_runs[nominal]
    dt = r.t[1] - r.t[0]
    fd = _fd_time(r.outputs["tau_d"], dt)
    exact = r.outputs["tau_d_dot"][2:-2]
    # stencils that straddle a saturation switch see a kink in tau_d_dot's
    # derivative; skip them (5-point stencil: 2 samples each side)
    ok = np.ones(len(exact), dtype=bool)
    for ts in r.switches:
        ok &= np.abs(r.t[2:-2] - ts) > 3 * dt
    scale = np.abs(exact).max()
    err = np.abs(fd - exact)[ok].max() / scale
    # truncation h^4 tau_d^(5) / 30 with h = 2e-3 is ~1e-10 relative here;
    # 1e-7 leaves room for the CF4 error and round-off / h (~1e-13)
    assert err < 1e-7, err
    assert ok.sum() > 0.9 * len(ok)


@pytest.mark.parametrize("name", TRACKING_SYSTEMS)
def test_tau_d_dot_is_the_lie_derivative_at_random_states(name, rng):
    """Directional derivative of tau_d along the closed-loop vector field in R^n.

    tau_d is polynomial in the entries of R and Rd, so its derivative along
    f(y) in R^n (which is tangent to SO(3) at rotations) is the Lie
    derivative; central differences with step 1e-5 are accurate to ~1e-10.
    """
    from sasaki.dynamics import load_system

    # the scenario nominal tracked by this system (or by the model of this plant variant)
    nominal = next(n for n, (_, t) in S_NOMINALS.items() if name in (t, PLANT_OF[t]))
    s = load_system(name)
    params = tracking_params(PAPER, nominal)
    if name in PLANT_OF.values():
        # the controller differentiates along its model's flow: the plant = the model here
        params.update(plant_params(PAPER))
    b = s.bind(**params)
    sl = s.output_slices
    worst = 0.0
    for _ in range(6):
        y = _random_state(name, rng)
        f = b.rhs(y)
        d = 1e-5
        tp, tm = (b.outputs(y + d * f)[sl["tau_d"]], b.outputs(y - d * f)[sl["tau_d"]])
        fd = (tp - tm) / (2 * d)
        ex = b.outputs(y)[sl["tau_d_dot"]]
        worst = max(worst, np.abs(fd - ex).max() / np.abs(ex).max())
    assert worst < 1e-8, worst


def _random_state(name, rng):
    sl = slices(name)
    y = np.zeros(sum(n for _, n in LAYOUTS[name]))
    for f, s in sl.items():
        if s.stop - s.start == 9:
            y[s] = so3.exp(rng.normal(size=3)).ravel()
        elif f == "L2":
            y[s] = rng.uniform(0, 1, size=2)
        else:
            y[s] = rng.normal(size=s.stop - s.start)
    return y


@pytest.mark.parametrize("nominal", NOMINALS)
def test_torque_error_decays_exponentially_without_saturation(solutions, nominal):
    """Paper: M of eq. control_design_M gives e_tau' = -k_tau e_tau exactly."""
    sc = PAPER.with_(M_max=None)
    r = simulate(sc, nominal, solutions[nominal].y0)
    e0 = r.outputs["etau"][0]
    expected = e0[None, :] * np.exp(-sc.k_tau * r.t)[:, None]
    err = np.abs(r.outputs["etau"] - expected).max() / np.abs(e0).max()
    # CF4 at h = 1e-3 on a rate k_tau = 1.6: (k h)^4 T / 5! ~ 1e-13; the
    # other states' errors enter through tau_d only; 1e-9 is still tight
    assert err < 1e-9, err
    assert not r.saturated().any()


@pytest.mark.parametrize("nominal", NOMINALS)
def test_zero_offset_tracks_to_integration_error(solutions, nominal):
    """R(0) = R_d(0), Omega(0) = Omega_d(0), tau(0) = tau_d(0): errors stay ~0."""
    from sasaki.dynamics import load_system
    from sasaki.tracking import initial_state

    y0n = solutions[nominal].y0
    sc0 = PAPER.with_(offset_angle_deg=0.0, offset_Omega=[0.0, 0.0, 0.0])
    name = "tracking_cubic" if nominal == "cubic" else "tracking_quintic_tension"
    s = load_system(name)
    b = s.bind(**tracking_params(sc0, nominal))
    tau_d0 = b.outputs(initial_state(sc0, nominal, y0n))[s.output_slices["tau_d"]]
    sc = sc0.with_(tau0=tau_d0)
    r = simulate(sc, nominal, y0n)
    for k in ("eR", "eOmega", "etau"):
        assert r.norms[k].max() < 1e-9, (k, r.norms[k].max())
    # and the exact closed loop then needs no saturation of a bounded nominal
    assert not r.saturated().any()


@pytest.mark.parametrize("nominal", NOMINALS)
def test_proxy_input_is_the_triple_integrator_input(fine_runs, nominal):
    """u = d/dt (J^-1 tau) + nabla_Omega (J^-1 tau), by differences of the samples."""
    r = fine_runs[nominal]
    J = PAPER.J
    Jinv = np.linalg.inv(J)
    dt = r.t[1] - r.t[0]
    a = r.field("tau") @ Jinv.T  # J^-1 tau, shape [m, 3]
    Om = r.field("Omega")[2:-2]
    ai = a[2:-2]
    nabla = 0.5 * (
        np.cross(Om, ai) + (np.cross(Om, ai @ J.T) + np.cross(ai, Om @ J.T)) @ Jinv.T
    )
    u_fd = _fd_time(a, dt) + nabla
    ok = np.ones(len(u_fd), dtype=bool)
    for ts in r.switches:
        ok &= np.abs(r.t[2:-2] - ts) > 3 * dt
    u = r.outputs["u"][2:-2]
    err = np.abs(u_fd - u)[ok].max() / np.abs(u).max()
    # h^4 |a^(5)| / 30 with h = 2.5e-4: 1.2e-7 was measured at h = 2e-3, so
    # ~5e-10 here; round-off eps |a| / h ~ 1e-12
    assert err < 5e-9, err


@pytest.mark.parametrize("nominal", NOMINALS)
def test_integrated_L2_matches_quadrature(paper_runs, fine_runs, nominal):
    """The integrated L2 state against trapezoid sums of the sampled norms.

    The trapezoid error is ~T h^2 max|f''| / 12; it must shrink like h^2 from
    h = 2e-3 to 2.5e-4 (factor 64) towards the integrated value, whose own
    error is the CF4's (~1e-9).
    """
    J = PAPER.J
    for key, field in (("u_L2", "u"), ("M_L2", "M")):
        errs = []
        for r in (paper_runs[nominal], fine_runs[nominal]):
            f = jnorm(r.outputs[field], J) ** 2
            quad = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(r.t))])
            errs.append(np.abs(np.sqrt(quad) - r.norms[key]).max() / r.norms[key][-1])
        assert errs[1] < 2e-6, (key, errs)
        assert errs[0] / errs[1] > 30, (key, errs)


@pytest.mark.parametrize("nominal", NOMINALS)
def test_nominal_in_the_loop_is_the_bvp_solution(solutions, paper_runs, nominal):
    r = paper_runs[nominal]
    sol = solutions[nominal]
    ts = r.t[::50]
    Y = sol(ts)
    Rd = r.field("Rd")[::50]
    err = so3.distance(Rd, Y[:, :9].reshape(-1, 3, 3)).max()
    assert err < 1e-8, err
    W0 = r.field("W0")[::50]
    assert np.abs(W0 - Y[:, 9:12]).max() < 1e-8


@pytest.mark.parametrize("nominal", NOMINALS)
def test_refining_the_step_changes_the_summary_below_1e_6(solutions, paper_runs, nominal):
    a = paper_runs[nominal].summary()
    b = simulate(PAPER.with_(steps_per_sample=4), nominal, solutions[nominal].y0).summary()
    rel = max(abs(a[k] - b[k]) / abs(b[k]) for k in SUMMARY_KEYS)
    assert rel < 1e-6, rel


def test_saturation_is_active_and_respected(paper_runs):
    for r in paper_runs.values():
        nM = np.linalg.norm(r.outputs["M"], axis=-1)
        assert nM.max() <= PAPER.M_max * (1 + 1e-12)
        assert r.saturated()[0] and not r.saturated()[-1]
        assert len(r.switches) >= 1


def test_the_papers_claims_hold(paper_runs):
    """Paper: the quintic in tension has the smaller final cumulative L2 of u and M."""
    from sasaki.experiment import paper_claims

    summary = {n: r.summary() for n, r in paper_runs.items()}
    q, c = summary["natural_quintic_tension"], summary["cubic"]
    assert q["u_L2_J"] < c["u_L2_J"] and q["M_L2_J"] < c["M_L2_J"]
    assert all(ok for _, ok, _ in paper_claims(summary))
    # the initial errors are the offset's: e_R(0) = sin(a) e_y for R_d^T R = exp(a e_y)
    assert np.array_equal(PAPER.offset_axis, [0.0, 1.0, 0.0])
    a = np.radians(PAPER.offset_angle_deg)
    assert abs(q["max_eR_J"] - np.sqrt(PAPER.J[1, 1]) * np.sin(a)) < 1e-12


def _any_nominal_y0(nominal):
    """A nominal initial state that is not a BVP solution: the closed loop
    tracks whatever trajectory the nominal system generates."""
    from sasaki.layouts import NOMINAL_OF

    name = NOMINAL_OF["tracking_cubic" if nominal == "cubic" else "tracking_quintic_tension"]
    y = np.zeros(sum(n for _, n in LAYOUTS[name]))
    sl = slices(name)
    y[sl["R"]] = so3.exp([0.3, -0.2, 0.5]).ravel()
    for k, f in enumerate(f for f in sl if f != "R"):
        y[sl[f]] = np.array([0.8, -0.6, 0.4]) * (0.5 ** k) * (-1) ** k
    return y


@pytest.mark.numpy_only
@pytest.mark.parametrize("nominal", NOMINALS)
def test_numpy_backend_runs_the_closed_loop(nominal):
    """The pure-numpy fallback (no compiler): same physics, e_tau decays exactly."""
    sc = PAPER.with_(M_max=None, samples=101, steps_per_sample=2, T=0.5)
    r = simulate(sc, nominal, _any_nominal_y0(nominal), backend="numpy")
    e0 = r.outputs["etau"][0]
    expected = e0[None, :] * np.exp(-sc.k_tau * r.t)[:, None]
    assert np.abs(r.outputs["etau"] - expected).max() / np.abs(e0).max() < 1e-9


@pytest.mark.parametrize("nominal", NOMINALS)
def test_numpy_and_c_closed_loops_agree(nominal):
    from sasaki.backends import build

    if not build.have_compiler():
        pytest.skip("no C compiler")
    sc = PAPER.with_(samples=101, steps_per_sample=2, T=0.5)
    y0 = _any_nominal_y0(nominal)
    a = simulate(sc, nominal, y0, backend="numpy")
    b = simulate(sc, nominal, y0, backend="c")
    assert np.abs(a.states - b.states).max() < 1e-11
    assert a.switches == pytest.approx(b.switches, abs=1e-12)


@pytest.mark.parametrize("nominal", NOMINALS)
def test_c_switch_location_matches_the_python_reference(solutions, nominal):
    """The one-call C loop (kernels/located.h, Brent in C) against the Python loop
    (windows of steps, scipy's brentq) on the same C steps: with M_max = 3 the
    paper's runs switch 2-3 times; states agree to round-off, switch times to
    the root finders' tolerances (1e-14 of a step)."""
    from sasaki.dynamics import load_system
    from sasaki.tracking import (
        _integrate_located,
        _integrate_located_py,
        initial_state,
        tracking_system,
    )

    sc = PAPER.with_(M_max=3.0)
    system = load_system(tracking_system(sc, nominal))
    b = system.bind(**tracking_params(sc, nominal))
    y0 = initial_state(sc, nominal, solutions[nominal].y0)
    h, M_raw = sc.T / sc.n_steps, system.output_slices["M_raw"]
    states, events = _integrate_located(b, y0, h, sc.n_steps, sc.M_max, M_raw)
    ref, ref_events = _integrate_located_py(b, y0, h, sc.n_steps, sc.M_max, M_raw)
    assert len(events) == len(ref_events) >= 2
    assert np.abs(np.array(events) - ref_events).max() < 1e-13 * sc.T
    assert np.abs(states - ref).max() < 1e-12


def test_too_many_switches_are_refused_by_both_loops(solutions, monkeypatch):
    import sasaki.tracking as tr
    from sasaki.dynamics import load_system

    monkeypatch.setattr(tr, "MAX_SWITCHES", 1)
    sc = PAPER.with_(M_max=3.0)
    system = load_system("tracking_quintic_tension")
    b = system.bind(**tracking_params(sc, "natural_quintic_tension"))
    y0 = tr.initial_state(sc, "natural_quintic_tension", solutions["natural_quintic_tension"].y0)
    for loop in (tr._integrate_located, tr._integrate_located_py):
        with pytest.raises(RuntimeError, match="more than 1 saturation switches"):
            loop(b, y0, sc.T / sc.n_steps, sc.n_steps, sc.M_max, system.output_slices["M_raw"])


# ---------------------------------------------------------------------------
# the run's own integration-error estimate
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("rows", [1, 2, 3, 7, 16, 1001, 2001])
def test_column_max_is_numpys_max_over_rows(rows):
    """The folding column maximum of the error estimate's scale: numpy's
    ``max(axis=0)`` exactly, for odd and even heights, a NaN propagated."""
    from sasaki.tracking import _column_max

    a = np.random.default_rng(rows).normal(size=(rows, 41))
    if rows > 2:
        a[rows // 2, 5] = np.nan
    assert np.array_equal(_column_max(np.abs(a)), np.abs(a).max(axis=0), equal_nan=True)


def test_error_estimate_matches_the_actual_error(solutions):
    """Step doubling estimates the actual error of a run (against one at h / 8)
    to within a factor 2 (measured: 0.96 at h = 5 ms): fourth order, asymptotic."""
    import dataclasses
    import warnings

    y0 = solutions["natural_quintic_tension"].y0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = simulate(dataclasses.replace(PAPER, samples=401, steps_per_sample=1),
                       "natural_quintic_tension", y0)
        ref = simulate(dataclasses.replace(PAPER, samples=401, steps_per_sample=8),
                       "natural_quintic_tension", y0)
    scale = np.maximum(1.0, np.abs(run.states).max(axis=0))
    actual = float((np.abs(run.states - ref.states) / scale).max())
    assert 0.5 < actual / run.error_estimate < 2.0, (actual, run.error_estimate)


def test_the_paper_run_is_resolved(paper_runs):
    from sasaki.tracking import ACCURACY_WARN

    for r in paper_runs.values():
        assert r.error_estimate < ACCURACY_WARN / 100


def test_a_coarse_run_warns(solutions):
    import dataclasses

    from sasaki.tracking import AccuracyWarning

    sc = dataclasses.replace(PAPER, samples=101, steps_per_sample=2)  # h = 10 ms
    with pytest.warns(AccuracyWarning, match="estimated relative integration error"):
        simulate(sc, "natural_quintic_tension", solutions["natural_quintic_tension"].y0)


@pytest.mark.parametrize("steps_per_sample", [1, 2])
def test_an_unresolved_run_is_refused(solutions, steps_per_sample):
    """samples = 2 (h = 1 or 2 s) once returned u_L2 = 31.19 instead of 2.38, silently."""
    import dataclasses

    sc = dataclasses.replace(PAPER, samples=2, steps_per_sample=steps_per_sample)
    with pytest.raises(FloatingPointError, match="not resolved"):
        simulate(sc, "natural_quintic_tension", solutions["natural_quintic_tension"].y0)
