"""The minimum-command bound of a sweep point (``[sweep] bound = true``).

The bound and each nominal's ``ff_cost`` must be the same functional, ``1/2 int
|M|^2`` of the feed-forward command in the metric's norm, for their ratio to be a
gap.  The second route here recomputes both from the solutions' samples alone: the
wrench ``w = I W1`` of the curve, its derivative by a cubic spline of the samples
(not the connection the code uses), the command ``M = (C w' + w) / K`` of the lag
``C w' + w = K M``, and Simpson's rule on ``1/2 M^T I M``.  A bound in another
functional (another norm, the nominal's own ``cost``, a missing ``1/2``) fails it.
"""
from __future__ import annotations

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


def _check_rows(spec, df, backend: str) -> None:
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
