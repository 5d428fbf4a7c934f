"""Shared by the tests of the SE(3) closed loops: random metrics, parameters, states."""
from __future__ import annotations

import numpy as np

from sasaki.group import SE3
from sasaki.layouts import PARAMS, slices

G = SE3()


def _metric(rng: np.random.Generator) -> np.ndarray:
    A = rng.normal(size=(6, 6))
    return A @ A.T / 6 + np.eye(6)


def _params(name: str, I: np.ndarray, M_max: float = 1e100,  # noqa: E741
            plant: np.random.Generator | None = None, **given: float) -> dict:
    """The loop's parameters; with ``plant`` (a generator) a random true plant unlike the
    model (its metric, actuator and disturbance wrench), else none (the model's)."""
    p = {"I": I, "Iinv": np.linalg.inv(I), "C": 0.05, "K": 1.0, "k_R": 8.0, "k_Omega": 4.0,
         "k_p": 6.0, "k_v": 4.0, "k_tau": 20.0, "M_max": M_max}
    if "eps1" in dict(PARAMS[name]):
        p.update(eps1=0.3, eps2=0.5)
    if name == "se3_tracking_min_command":  # its nominal has modes growing as exp(t / C)
        p.update(C=2.0)
    if plant is not None:
        p.update(plant_params(_metric(plant), 0.07, 0.8, plant.normal(size=6)))
    p.update(given)
    return p


def plant_params(Ip: np.ndarray, C_p: float, K_p: float, d: np.ndarray) -> dict:
    """The scalar plant parameters (:data:`sasaki.layouts.SE3_PLANT_PARAMS`) of ``Ip`` (6, 6),
    its actuator and the wrench ``d`` (6,)."""
    Ipinv = np.linalg.inv(Ip)
    out = {"C_p": C_p, "K_p": K_p, **{f"d_{k}": float(d[k]) for k in range(6)}}
    for i in range(6):
        for j in range(i, 6):
            out[f"Ip_{i}{j}"], out[f"Ipinv_{i}{j}"] = Ip[i, j], Ipinv[i, j]
    return out


def _random_state(name: str, rng: np.random.Generator) -> np.ndarray:
    y = np.zeros(sum(s.stop - s.start for s in slices(name).values()))
    for f, s in slices(name).items():
        y[s] = (G.exp(rng.normal(size=6)).ravel() if f in ("g", "gd")
                else rng.normal(size=s.stop - s.start))
    return y
