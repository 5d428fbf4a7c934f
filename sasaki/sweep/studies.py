"""The built-in studies (``sasaki sweep --builtin NAME``) and their findings.

``paper-claim``
    Does the paper's claim hold beyond its one scenario?  Random manoeuvres
    (rotation 0-170 deg about a random axis, end speeds up to 1.5 rad/s, T
    from 1 to 8 s), actuator lag C from 0.1 to 2 s and eps2 from 0.1 to 3;
    2048 Sobol points, the paper's two nominals.
``robustness``
    The paper's manoeuvre with the plant's J off by up to +-20 % per axis
    (off-diagonal terms up to 5 % of sqrt(J_ii J_jj)), C and K off by up to
    +-50 %, and a constant disturbance torque of up to 10 % of the peak
    nominal torque (each component up to 10 % / sqrt(3) of it); 2048 Sobol
    points, all three nominals.
``se3-claim``
    The paper's question on SE(3), for the REMUS 100 of ``se3-auv`` (chosen over
    ``se3-docking`` because its anisotropic added mass couples rotation and
    translation in the dynamics, and so in the nominals and their commands):
    2048 Sobol points over the manoeuvre and the vehicle, ranges the vehicle can
    fly at cruise.  Rotations up to 90 deg about any axis (a heading change of a
    turn, a pitch change of a climb, rolls included: the scenario's body is fully
    actuated); end yaw rates up to 0.3 rad/s (REMUS turns at 0.1 to 0.3 rad/s at
    its speeds); a translation of 2 to 10 m ahead (azimuth within 60 deg of the
    body's x, elevation within 20 deg, REMUS's climb and dive angles) at end
    speeds of 0.2 to 1.2 m/s (its operating range starts near 0.25 m/s; at 1.5
    m/s over 30 m the boundary problems of ``se3-auv`` did not converge within
    their budget on the numpy backend) in 6 to 14 s; the actuator lag C from 0.1
    to 1 s; eps2 from 0.1 to 3 as in ``paper-claim``; the added mass's sway/surge
    ratio from 1 (a sphere's: no Munk moment) to 40 (REMUS's is 38), log-spaced
    (:mod:`sasaki.sweep.axes_se3`).  The paper's two nominals and the minimum-command
    bound (``bound = true``), on a budget of 240 s per point, in tasks of 4 points
    (a point takes tens of seconds on the C backend: a task of the default 64 would
    be most of an hour, lost whole if its worker dies).

``se3-robustness``
    ``se3-auv``'s manoeuvre under model error and disturbance, as ``robustness``
    asks it of the paper's: the plant's mass off by up to +-20 %, its inertia J
    (about the centre of mass) by up to +-20 % per axis and 5 % off the diagonal,
    its centre of mass misplaced by up to 2 cm along each body axis (REMUS's own
    z_g is 1.96 cm), C and K off by up to +-50 %, and a constant disturbance
    torque and force of up to 10 % of the quintic's peak torque and force (each
    component up to 10 % / sqrt(3) of it: a current, a tether, a trim error);
    2048 Sobol points, the paper's two nominals.  The manoeuvre is fixed, so each
    process solves its two boundary problems once (``sweep.point._MEMO``) and a
    point is its two tracking runs.  Not the minimum command: on this base its curve
    (the least ``1/2 int |M|_I^2``) spins the hull where the metric is cheapest
    (twists up to 10 rad/s, commands of the closed loop up to 2e4), which the
    scenario's gains do not track even without model error.  Its cost is the bound
    (``bound = true``), solved but not tracked: its boundary data are the model's,
    which the plant-error axes leave alone, so each process solves it once too, and
    :func:`findings` gives the gap of each nominal's feed-forward (``gap``) and of its
    tracked command (``tracked_gap``) to it.

:func:`findings` summarises a finished study's table.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["BUILTIN", "PEAK_TORQUE", "SE3_PEAK_FORCE", "SE3_PEAK_TORQUE", "findings",
           "tracked_cost"]

#: max_t |tau(t)|_2 = |J W1|_2 of the paper's natural quintic in tension (N m),
#: measured on 4001 samples (tests/test_sweep.py checks it)
PEAK_TORQUE = 0.43
_D = 0.1 * PEAK_TORQUE / math.sqrt(3)
#: max_t of the torque and force parts of w = I W1 (N m, N) along ``se3-auv``'s natural
#: quintic in tension, measured on 4001 samples (tests/test_sweep.py checks them)
SE3_PEAK_TORQUE, SE3_PEAK_FORCE = 0.364, 0.987
_DT, _DF = (0.1 * v / math.sqrt(3) for v in (SE3_PEAK_TORQUE, SE3_PEAK_FORCE))

#: the model-error axes both robustness studies share: the plant's inertia (+-20 % on
#: the diagonal, 5 % off it) and its actuator's C and K (+-50 %)
_J_ERRORS = "".join(f"plant_J_error_{ij} = {{ range = [{-e}, {e}] }}\n"
                    for ij, e in (("00", 0.2), ("11", 0.2), ("22", 0.2), ("01", 0.05),
                                  ("02", 0.05), ("12", 0.05)))
_CK_ERRORS = "".join(f"plant_{k}_error = {{ range = [-0.5, 0.5] }}\n" for k in "CK")

BUILTIN: dict[str, str] = {
    "paper-claim": """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
[random]
method = "sobol"
count = 2048
seed = 14
[random.axes]
rotation_angle_deg = { range = [0.0, 170.0] }
rotation_axis_azimuth_deg = { range = [-180.0, 180.0] }
rotation_axis_elevation_deg = { range = [-90.0, 90.0] }
speed0 = { range = [0.0, 1.5] }
speedT = { range = [0.0, 1.5] }
"maneuver.T" = { range = [1.0, 8.0] }
"actuator.C" = { range = [0.1, 2.0] }
"nominal.eps2" = { range = [0.1, 3.0] }
""",
    "robustness": f"""
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic", "min_command"]
[random]
method = "sobol"
count = 2048
seed = 14
[random.axes]
{_J_ERRORS}{_CK_ERRORS}"disturbance.constant[0]" = {{ range = [{-_D!r}, {_D!r}] }}
"disturbance.constant[1]" = {{ range = [{-_D!r}, {_D!r}] }}
"disturbance.constant[2]" = {{ range = [{-_D!r}, {_D!r}] }}
""",
    "se3-claim": """
[sweep]
base = "se3-auv"
nominals = ["natural_quintic_tension", "cubic"]
bound = true
time_limit = 240.0
batch = 4
[random]
method = "sobol"
count = 2048
seed = 14
[random.axes]
rotation_angle_deg = { range = [0.0, 90.0] }
rotation_axis_azimuth_deg = { range = [-180.0, 180.0] }
rotation_axis_elevation_deg = { range = [-90.0, 90.0] }
speed0 = { range = [0.0, 0.3] }
speedT = { range = [0.0, 0.3] }
translation_distance = { range = [2.0, 10.0] }
translation_azimuth_deg = { range = [-60.0, 60.0] }
translation_elevation_deg = { range = [-20.0, 20.0] }
linear_speed0 = { range = [0.2, 1.2] }
linear_speedT = { range = [0.2, 1.2] }
"maneuver.T" = { range = [6.0, 14.0] }
"actuator.C" = { range = [0.1, 1.0] }
"nominal.eps2" = { range = [0.1, 3.0] }
added_mass_anisotropy = { range = [1.0, 40.0], spacing = "log" }
""",
    "se3-robustness": f"""
[sweep]
base = "se3-auv"
nominals = ["natural_quintic_tension", "cubic"]
bound = true
time_limit = 600.0
[random]
method = "sobol"
count = 2048
seed = 14
[random.axes]
plant_m_error = {{ range = [-0.2, 0.2] }}
{_J_ERRORS}plant_offset_error_x = {{ range = [-0.02, 0.02] }}
plant_offset_error_y = {{ range = [-0.02, 0.02] }}
plant_offset_error_z = {{ range = [-0.02, 0.02] }}
{_CK_ERRORS}"disturbance.constant[0]" = {{ range = [{-_DT!r}, {_DT!r}] }}
"disturbance.constant[1]" = {{ range = [{-_DT!r}, {_DT!r}] }}
"disturbance.constant[2]" = {{ range = [{-_DT!r}, {_DT!r}] }}
"disturbance.force[0]" = {{ range = [{-_DF!r}, {_DF!r}] }}
"disturbance.force[1]" = {{ range = [{-_DF!r}, {_DF!r}] }}
"disturbance.force[2]" = {{ range = [{-_DF!r}, {_DF!r}] }}
""",
}

_METRICS = ("u_L2_J", "M_L2_J", "max_etau_J", "final_eR_J")
#: the metrics of a study on an SE(3) base (I-norms, :data:`sasaki.tracking.SE3_SUMMARY_KEYS`)
_SE3_METRICS = ("u_L2_I", "M_L2_I", "max_etau_I", "max_eforce_I", "final_eR_I", "final_ep_I")


def findings(df) -> dict:
    """What a study's table says: per metric, the share of the compared points where
    each nominal has the smallest value, and per nominal the median and 95th
    percentile of the final attitude error; ``points``/``ok`` counts.

    A point is compared when every nominal's boundary solve and tracking run
    finished (``compared``): a failed bound leaves its nominals compared, so the
    shares do not select the points whose bound converged.  ``integration``
    gives per nominal the largest ``error_estimate`` of the compared points and
    how many exceed :data:`ERROR_ESTIMATE_LIMIT`.

    On an SE(3) base the metrics are the I-norms (:data:`_SE3_METRICS`), the error
    is ``final_eR_I``, and ``by_axis`` compares ``M_L2_I``.  With the bound
    (``[sweep] bound = true``) also ``gap``: per nominal the median, 95th percentile
    and largest of ``ff_cost / bound.cost`` (>= 1: how far its feed-forward is from
    the least the actuator allows) over the compared points whose bound converged
    (``bound_ok``), and ``below_bound``, the points where a
    nominal's feed-forward costs less than the bound (the bound is the optimum of
    the quintic's homotopy class: another class may be cheaper); and
    ``tracked_gap``, per nominal the smallest, median, 95th percentile and largest
    of ``(M_L2^2 / 2) / bound.cost`` (:func:`tracked_cost`): the command the closed
    loop spent, feedback included, in the bound's functional."""
    spec = df.attrs["manifest"]["spec"]
    noms = spec["nominals"]
    se3 = spec["base"].get("vehicle", {}).get("group") == "SE3"
    metrics, err = (_SE3_METRICS, "final_eR_I") if se3 else (_METRICS, "final_eR_J")
    ok = df["status"] == "ok"
    compared = _nominals_finished(df, noms)
    out: dict = {"points": int(len(df)), "ok": int(ok.sum()), "compared": int(compared.sum()),
                 "wins": {}, err: {}, "integration": {}}
    d = df[compared]
    for m in metrics:
        vals = np.column_stack([d[f"{n}.{m}"].to_numpy(dtype=float) for n in noms])
        best = np.argmin(vals, axis=1)
        out["wins"][m] = {n: float(np.mean(best == k)) for k, n in enumerate(noms)}
    for n in noms:
        v = d[f"{n}.{err}"].to_numpy(dtype=float)
        out[err][n] = {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}
        e = d[f"{n}.error_estimate"].to_numpy(dtype=float)
        out["integration"][n] = {"max": float(e.max()),
                                 "above_limit": int((e > ERROR_ESTIMATE_LIMIT).sum())}
    if spec.get("bound"):
        out.update(_bound_findings(d[d["bound.bvp_status"] == "ok"], noms, se3))
    axes = spec.get("axes") or (spec["random"]["axes"] if "random" in spec else spec["grid"])
    out["by_axis"] = _wins_by_axis(df[compared], noms, list(axes),
                                   "M_L2_I" if se3 else "M_L2_J")
    return out


def _bound_findings(d, noms, se3: bool) -> dict:
    """``findings``' ``bound_ok``, ``gap``, ``below_bound`` and ``tracked_gap`` over the
    rows ``d`` (compared, bound converged); the statistics are NaN without a row."""
    out: dict = {"bound_ok": int(len(d)), "gap": {}, "below_bound": {}, "tracked_gap": {}}
    for n in noms:
        g = (d[f"{n}.ff_cost"] / d["bound.cost"]).to_numpy(dtype=float)
        out["gap"][n] = _spread(g, ("median", "p95", "max"))
        out["below_bound"][n] = int((g < 1.0).sum())
        g = tracked_cost(d, n, se3) / d["bound.cost"].to_numpy(dtype=float)
        out["tracked_gap"][n] = _spread(g, ("min", "median", "p95", "max"))
    return out


def _p95(g: np.ndarray) -> float:
    return float(np.percentile(g, 95))


_STATISTICS: dict[str, Callable[[np.ndarray], Any]] = {
    "min": np.min, "median": np.median, "max": np.max, "p95": _p95}


def _spread(g: np.ndarray, names: tuple[str, ...]) -> dict[str, float]:
    """The statistics ``names`` (of :data:`_STATISTICS`) of ``g``; NaN if ``g`` is empty."""
    return {k: float(_STATISTICS[k](g)) if len(g) else math.nan for k in names}


#: the integration-error estimate above which ``findings`` counts a row (a tracking
#: run's relative error, :func:`sasaki.tracking.error_estimate`)
ERROR_ESTIMATE_LIMIT = 1e-6


def _nominals_finished(df, noms) -> np.ndarray:
    """The rows of ``df`` where every nominal in ``noms`` was solved and tracked
    (``<n>.bvp_status == "ok"`` and no ``<n>.error``), shape=[rows], bool."""
    done = np.ones(len(df), dtype=bool)
    for n in noms:
        done &= (df[f"{n}.bvp_status"] == "ok").to_numpy() & df[f"{n}.error"].isna().to_numpy()
    return done


def tracked_cost(d, nominal: str, se3: bool) -> np.ndarray:
    """``M_L2^2 / 2 = 1/2 int_0^T |M|^2 dt`` per row of ``d``, shape=[rows]: the command
    ``M`` of the closed loop tracking ``nominal`` (feed-forward and feedback), in the
    bound's functional.

    ``M_L2_I`` (``M_L2_J`` on SO(3)) is ``sqrt(int M^T I M dt)`` with the model's metric
    (:mod:`sasaki.tracking`), the weighting of ``bound.cost = 1/2 int M^T I M dt`` and of
    ``ff_cost``; it has no 1/2 and a square root, so the like quantity is half its square.
    With no initial error and no model error the closed loop flies the curve with its
    feed-forward alone, and this is the nominal's ``ff_cost``."""
    m = d[f"{nominal}.{'M_L2_I' if se3 else 'M_L2_J'}"].to_numpy(dtype=float)
    out: np.ndarray = 0.5 * m * m
    return out


def _wins_by_axis(d, noms, axes: list[str], metric: str = "M_L2_J") -> dict:
    """Per axis: the share of points where the first nominal has the smaller
    ``metric`` than the second, in the low, middle and high third of the axis' range
    (where it loses)."""
    first = (d[f"{noms[0]}.{metric}"] < d[f"{noms[1]}.{metric}"]).to_numpy()
    out = {}
    for a in axes:
        x = d[a].to_numpy(dtype=float)
        edges = np.quantile(x, [0.0, 1 / 3, 2 / 3, 1.0])
        third = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 2)
        out[a] = [float(first[third == k].mean()) if (third == k).any() else float("nan")
                  for k in range(3)]
    return out
