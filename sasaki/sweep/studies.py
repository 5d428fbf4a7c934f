"""The two built-in studies (``sasaki sweep --builtin NAME``) and their findings.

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

:func:`findings` summarises a finished study's table.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["BUILTIN", "PEAK_TORQUE", "findings"]

#: max_t |tau(t)|_2 = |J W1|_2 of the paper's natural quintic in tension (N m),
#: measured on 4001 samples (tests/test_sweep.py checks it)
PEAK_TORQUE = 0.43
_D = 0.1 * PEAK_TORQUE / math.sqrt(3)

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
plant_J_error_00 = {{ range = [-0.2, 0.2] }}
plant_J_error_11 = {{ range = [-0.2, 0.2] }}
plant_J_error_22 = {{ range = [-0.2, 0.2] }}
plant_J_error_01 = {{ range = [-0.05, 0.05] }}
plant_J_error_02 = {{ range = [-0.05, 0.05] }}
plant_J_error_12 = {{ range = [-0.05, 0.05] }}
plant_C_error = {{ range = [-0.5, 0.5] }}
plant_K_error = {{ range = [-0.5, 0.5] }}
"disturbance.constant[0]" = {{ range = [{-_D!r}, {_D!r}] }}
"disturbance.constant[1]" = {{ range = [{-_D!r}, {_D!r}] }}
"disturbance.constant[2]" = {{ range = [{-_D!r}, {_D!r}] }}
""",
}

_METRICS = ("u_L2_J", "M_L2_J", "max_etau_J", "final_eR_J")


def findings(df) -> dict:
    """What a study's table says: per metric, the share of the finished points where
    each nominal has the smallest value, and per nominal the median and 95th
    percentile of the final attitude error; ``points``/``ok`` counts."""
    noms = df.attrs["manifest"]["spec"]["nominals"]
    ok = df["status"] == "ok"
    out: dict = {"points": int(len(df)), "ok": int(ok.sum()), "wins": {}, "final_eR_J": {}}
    d = df[ok]
    for m in _METRICS:
        vals = np.column_stack([d[f"{n}.{m}"].to_numpy(dtype=float) for n in noms])
        best = np.argmin(vals, axis=1)
        out["wins"][m] = {n: float(np.mean(best == k)) for k, n in enumerate(noms)}
    for n in noms:
        v = d[f"{n}.final_eR_J"].to_numpy(dtype=float)
        out["final_eR_J"][n] = {"median": float(np.median(v)),
                                "p95": float(np.percentile(v, 95))}
    spec = df.attrs["manifest"]["spec"]
    axes = spec.get("axes") or (spec["random"]["axes"] if "random" in spec else spec["grid"])
    out["by_axis"] = _wins_by_axis(d, noms, list(axes))
    return out


def _wins_by_axis(d, noms, axes: list[str]) -> dict:
    """Per axis: the share of points where the first nominal has the smaller
    ``M_L2_J`` than the second, in the low, middle and high third of the axis' range
    (where it loses)."""
    first = (d[f"{noms[0]}.M_L2_J"] < d[f"{noms[1]}.M_L2_J"]).to_numpy()
    out = {}
    for a in axes:
        x = d[a].to_numpy(dtype=float)
        edges = np.quantile(x, [0.0, 1 / 3, 2 / 3, 1.0])
        third = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 2)
        out[a] = [float(first[third == k].mean()) if (third == k).any() else float("nan")
                  for k in range(3)]
    return out
