"""What a spline on SE(3) or SE(2) needs beyond SO(3)'s: its group, its waypoints as poses,
the knot rates of the guess, and the half-turn warning on the rotation part.

Everything goes through the group seam (:class:`sasaki.group.Group`: ``between``,
``log``, ``dim``); the metric is the problem's ``I`` (``d x d``, symmetric positive
definite), validated as :func:`sasaki.solve_bvp` validates it.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from sasaki import validation
from sasaki.bvp.problems import group_key

__all__ = ["spline_group", "waypoints", "knot_rates", "turn_angles"]


def spline_group(group: Any, waypoints: Any, system: Any) -> str:
    """The group key of a spline: ``group`` (:func:`sasaki.bvp.problems.group_key`),
    else ``system``'s, else ``"SE3"`` for a stack of 4x4 matrices and ``"SO3"``
    otherwise (3x3 matrices are attitudes: SE(2) needs ``group="SE2"``)."""
    if group is not None:
        key = group_key(group)
        if system is not None and group_key(system.group) != key:
            raise ValueError(f"group={group!r} but system {system.name!r} is on "
                             f"{group_key(system.group)}: pass one of them, or a system of "
                             "that group")
        return key
    if system is not None:
        return group_key(system.group)
    try:
        shape = np.shape(waypoints)
    except (TypeError, ValueError):  # ragged pairs (rotation, translation): not a stack
        shape = ()
    return "SE3" if len(shape) == 3 and shape[1:] == (4, 4) else "SO3"


def waypoints(value: Any, group: str, n: int) -> np.ndarray:
    """``(n, k, k)`` homogeneous poses from ``value``: a stack of matrices or a sequence
    of anything :func:`sasaki.validation.pose_like` takes (each named
    ``waypoints[i]`` in errors)."""
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"waypoints on {group} must be a sequence of poses (homogeneous "
                         f"matrices or (rotation, translation) pairs), got {value!r}") from None
    if len(items) != n:
        raise ValueError(f"waypoints: {len(items)} poses for {n} knot times (one pose per "
                         "time)")
    return np.array([validation.pose_like(p, group, f"waypoints[{i}]")
                     for i, p in enumerate(items)])


def knot_rates(times: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body rates and their derivatives at the knots, ``(N + 1, d)`` each, of the curve
    of constant body rate (twist) ``w[i]`` (N, d) on each segment: the duration-weighted
    mean of the two rates at a knot (the one segment's at an end), and their difference
    over the mean duration."""
    dt = np.diff(times)
    W0 = np.concatenate([w[:1], w[-1:]])
    dW0 = np.zeros((len(times), w.shape[1]))
    if len(dt) > 1:
        a, b = dt[:-1, None], dt[1:, None]
        W0 = np.concatenate([w[:1], (b * w[:-1] + a * w[1:]) / (a + b), w[-1:]])
        dW0[1:-1] = (w[1:] - w[:-1]) / (0.5 * (a + b))
    return W0, dW0


def turn_angles(group: str, g: np.ndarray) -> list[float]:
    """The rotation angle, degrees, between consecutive waypoints' rotation blocks."""
    k = g.shape[1] - 1
    R = g[:, :k, :k]
    out = []
    for i in range(len(g) - 1):
        Q = R[i].T @ R[i + 1]
        if k == 2:
            out.append(abs(math.degrees(math.atan2(Q[1, 0], Q[0, 0]))))
        else:
            c = min(1.0, max(-1.0, 0.5 * (float(np.trace(Q)) - 1.0)))
            out.append(math.degrees(math.acos(c)))
    return out
