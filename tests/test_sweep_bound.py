"""The minimum-command bound of a sweep point (``[sweep] bound = true``).

The bound and each nominal's ``ff_cost`` must be the same functional, ``1/2 int
|M|^2`` of the feed-forward command in the metric's norm, for their ratio to be a
gap.  The second route here recomputes both from the solutions' samples alone: the
wrench ``w = I W1`` of the curve, its derivative by a cubic spline of the samples
(not the connection the code uses), the command ``M = (C w' + w) / K`` of the lag
``C w' + w = K M``, and Simpson's rule on ``1/2 M^T I M``.  A bound in another
functional (another norm, the nominal's own ``cost``, a missing ``1/2``) fails it.

The tracked command's cost (``findings``' ``tracked_gap``) is the same functional of the
closed loop's command ``M``: recomputed by Simpson's rule on the sampled ``M`` of a new
run (not the integrator's running ``L2``), and, with no initial and no model error, equal
to the nominal's ``ff_cost`` (the loop flies the curve with its feed-forward alone).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
from scipy.interpolate import CubicSpline

from sasaki import experiment, sweep

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

NOMINALS = ("natural_quintic_tension", "cubic")
SO3_SPEC = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
bound = true
[set]
"output.samples" = 101
[grid]
"actuator.C" = { values = [0.4, 1.2] }
"""
#: a shorter manoeuvre of the AUV (4 s, 3.2 m) on the C backend
SE3_SPEC = """
[sweep]
base = "se3-auv"
nominals = ["natural_quintic_tension", "cubic"]
bound = true
time_limit = 900.0
[set]
"output.samples" = 41
"maneuver.T" = 4.0
"maneuver.pT" = [3.2, 0.4, -0.12]
[grid]
"actuator.C" = { values = [0.3, 0.8] }
"""


def _ff_by_samples(sol, metric: np.ndarray, C: float, K: float, T: float,
                   n: int = 4001) -> float:
    """``1/2 int |M|^2`` of the curve of ``sol`` from its samples (the module doc)."""
    t = np.linspace(0.0, T, n)
    W1 = np.asarray(sol(t), float)[:, sol.spec.state["W1"]]
    w = W1 @ metric.T
    dw = CubicSpline(t, w).derivative()(t)
    M = (C * dw + w) / K
    return 0.5 * scipy.integrate.simpson(np.einsum("mi,ij,mj->m", M, metric, M), x=t)


def _tracked_by_samples(s, nominal: str, sol, backend: str) -> float:
    """``1/2 int |M|^2`` of the closed loop's command, Simpson's rule on 1001 samples
    of it (a finer grid than the sweep's: the quadrature's error below 1e-5)."""
    r = experiment.track(s.with_(samples=1001), nominal, sol, backend)
    M, metric = r.outputs["M"], np.asarray(s.metric, float)
    return 0.5 * scipy.integrate.simpson(np.einsum("mi,ij,mj->m", M, metric, M), x=r.t)


def _check_tracked_gap(df, tracked: dict) -> None:
    """``findings``' ``tracked_gap`` against ``tracked[nominal]``, the per-row costs of
    :func:`_tracked_by_samples` (rows in ``df``'s order)."""
    from sasaki.sweep.studies import findings

    f = findings(df)["tracked_gap"]
    for n in NOMINALS:
        g = np.asarray(tracked[n]) / df["bound.cost"].to_numpy()
        for k, v in (("min", g.min()), ("median", np.median(g)),
                     ("p95", np.percentile(g, 95)), ("max", g.max())):
            assert f[n][k] == pytest.approx(v, rel=1e-4), (n, k)
        assert f[n]["min"] > 1.0  # the feedback adds to the feed-forward here


def _check_rows(spec, df, backend: str) -> None:
    tracked: dict = {n: [] for n in NOMINALS}
    for _, row in df.iterrows():
        assert row["status"] == "ok", row["error"]
        s = spec.scenario(int(row["point_id"]))
        metric = np.asarray(s.metric, float)
        q = experiment.plan(s, "natural_quintic_tension", backend, time_limit=3600.0)
        sols = {"natural_quintic_tension": q,
                "cubic": experiment.plan(s, "cubic", backend, time_limit=3600.0),
                "bound": experiment.bound(s, backend, initial=q, time_limit=3600.0)}
        for n, sol in sols.items():
            col = "bound.cost" if n == "bound" else f"{n}.ff_cost"
            assert row[col] == pytest.approx(_ff_by_samples(sol, metric, s.C, s.K, s.T),
                                             rel=1e-6), col
        for n in NOMINALS:
            assert row["bound.cost"] <= row[f"{n}.ff_cost"]
            # the nominal's own functional is another: not the gap's numerator
            assert abs(row[f"{n}.cost"] - row[f"{n}.ff_cost"]) > 1e-3 * row[f"{n}.ff_cost"]
        assert row["bound.bvp_status"] == "ok" and row["bound.bvp_residual"] <= 1e-9
        for n in NOMINALS:
            tracked[n].append(_tracked_by_samples(s, n, sols[n], backend))
    _check_tracked_gap(df, tracked)


def test_the_so3_bound_is_the_nominals_feedforward_functional_and_below_it(tmp_path):
    spec = sweep.loads_spec(SO3_SPEC)
    sweep.run(spec, tmp_path / "s", workers=0, progress=False)
    df = sweep.load(tmp_path / "s")
    assert len(df) == 2
    _check_rows(spec, df, "auto")
    from sasaki.sweep.studies import findings

    f = findings(df)
    gap = (df["natural_quintic_tension.ff_cost"] / df["bound.cost"]).to_numpy()
    assert f["gap"]["natural_quintic_tension"]["max"] == gap.max() >= 1.0
    assert f["below_bound"] == {"natural_quintic_tension": 0, "cubic": 0}


def test_a_spec_without_the_bound_has_none_of_its_columns(tmp_path):
    text = SO3_SPEC.replace("bound = true\n", "").replace("values = [0.4, 1.2]", "values = [0.4]")
    sweep.run(sweep.loads_spec(text), tmp_path / "s", workers=0, progress=False)
    df = sweep.load(tmp_path / "s")
    assert not [c for c in df.columns if c.startswith("bound.") or c.endswith(".ff_cost")]


@pytest.mark.slow
def test_the_se3_bound_is_the_nominals_feedforward_functional_and_below_it(tmp_path):
    """The same on SE(3) (the I-norm of the AUV's metric, added mass included), on the C
    backend: the numpy minimum-command solve on SE(3) takes minutes a point."""
    spec = sweep.loads_spec(SE3_SPEC)
    sweep.run(spec, tmp_path / "s", workers=0, progress=False, backend="c")
    df = sweep.load(tmp_path / "s")
    assert len(df) == 2
    _check_rows(spec, df, "c")
    from sasaki.sweep.plot import plot
    from sasaki.sweep.studies import findings

    f = findings(df)
    assert set(f["wins"]) >= {"u_L2_I", "M_L2_I"} and f["ok"] == 2
    assert f["gap"]["cubic"]["median"] >= 1.0
    paths = plot(tmp_path / "s", axes=("actuator.C",))
    assert paths[0].name == "sweep_u_L2_I.png" and paths[0].stat().st_size > 1000


#: the model-error axes of se3-robustness on se3-auv's manoeuvre, three points
SE3_ROBUSTNESS = """
[sweep]
base = "se3-auv"
nominals = ["natural_quintic_tension", "cubic"]
bound = true
time_limit = 900.0
[grid]
plant_K_error = { values = [-0.3, 0.0, 0.4] }
plant_offset_error_z = { values = [0.02] }
"disturbance.force[1]" = { values = [0.05] }
"""


@pytest.mark.slow
def test_the_bound_of_a_model_error_sweep_is_the_models_min_command_solved_directly(tmp_path):
    """On the C backend (the numpy minimum-command solve on SE(3) takes minutes): the
    plant's errors leave the bound's data alone, so its column is one number, the cost of
    ``solve_bvp("min_command", ...)`` on the model's data, solved here for the extreme
    points; the tracked gap is the closed loop's command in the bound's functional."""
    from sasaki.bvp import solve_bvp

    spec = sweep.loads_spec(SE3_ROBUSTNESS)
    sweep.run(spec, tmp_path / "s", workers=0, progress=False, backend="c")
    df = sweep.load(tmp_path / "s").sort_values("point_id")
    assert (df["status"] == "ok").all() and len(df) == 3
    assert df["bound.cost"].nunique() == 1
    tracked: dict = {n: [] for n in NOMINALS}
    for i in range(3):
        s = spec.scenario(i)
        q = experiment.plan(s, "natural_quintic_tension", "c", time_limit=None)
        if i != 1:
            direct = solve_bvp("min_command", **s.bvp_data("min_command"), backend="c",
                               initial=q)
            assert df["bound.cost"].iloc[i] == pytest.approx(direct.cost, rel=1e-9)
        for n in NOMINALS:
            sol = q if n == NOMINALS[0] else experiment.plan(s, n, "c", time_limit=None)
            tracked[n].append(_tracked_by_samples(s, n, sol, "c"))
    _check_tracked_gap(df, tracked)


@pytest.mark.slow
def test_with_no_error_the_tracked_command_costs_the_feedforward():
    """se3-auv without its initial offset, its initial wrench the nominal's: the closed
    loop's ``1/2 M_L2_I^2`` is the nominal's ``feedforward_cost``, two routes to the same
    functional (the integrator's running integral, the solution's quadrature)."""
    import pandas as pd

    from sasaki import scenario as S
    from sasaki.sweep.studies import tracked_cost

    z = np.zeros(3)
    s = S.builtin("se3-auv").with_(offset_angle_deg=0.0, offset_Omega=z, offset_position=z,
                                  offset_V=z)
    for n in NOMINALS:
        sol = experiment.plan(s, n, "c", time_limit=None)
        w0 = experiment.track(s, n, sol, "c").outputs["w_d"][0]
        r = experiment.track(s.with_(tau0=w0[:3], force0=w0[3:]), n, sol, "c")
        assert np.abs(r.outputs["eg"]).max() < 1e-9
        row = pd.DataFrame([{f"{n}.M_L2_I": r.summary()["M_L2_I"]}])
        assert tracked_cost(row, n, True)[0] == pytest.approx(
            sol.feedforward_cost(s.C, s.K), rel=1e-7)


def test_a_failed_bound_leaves_its_nominals_compared(tmp_path):
    """A point whose bound failed is a failed row, yet its nominals finished: the shares
    of ``findings`` count it (else they would be those of the points whose bound
    converged), the gap does not.  The failure is the row ``run_point`` writes for a
    bound whose budget was spent (``sweep.point._bound`` with none left)."""
    from sasaki.sweep import point
    from sasaki.sweep.spec import apply_point
    from sasaki.sweep.studies import ERROR_ESTIMATE_LIMIT, findings

    spec = sweep.loads_spec(SO3_SPEC)
    sweep.run(spec, tmp_path / "s", workers=0, progress=False)
    df = sweep.load(tmp_path / "s").sort_values("point_id").reset_index(drop=True)
    failed = point._bound(apply_point(spec.base, spec.points[1]), {}, 0.0, "auto")
    assert failed["bound.bvp_status"] == "TimeoutError"
    for k, v in {"bound.cost": math.nan, **failed, "status": "failed",
                 "error": f"bound: {failed['bound.error']}"}.items():
        df.loc[1, k] = v
    f = findings(df)
    assert (f["points"], f["ok"], f["compared"], f["bound_ok"]) == (2, 1, 2, 1)
    q, c = (df[f"{n}.M_L2_J"].to_numpy() for n in NOMINALS)
    assert f["wins"]["M_L2_J"]["natural_quintic_tension"] == np.mean(q < c)
    gap = df.loc[0, "cubic.ff_cost"] / df.loc[0, "bound.cost"]
    assert f["gap"]["cubic"] == {"median": gap, "p95": gap, "max": gap}
    for n in NOMINALS:
        e = df[f"{n}.error_estimate"].to_numpy()
        assert f["integration"][n] == {"max": e.max(),
                                       "above_limit": int((e > ERROR_ESTIMATE_LIMIT).sum())}
