"""The naive SE(3) spline: attitude and position interpolated apart.

The attitude is scipy's ``RotationSpline`` through the waypoints' rotations (a
C2 cubic in rotation vectors, zero angular acceleration at the ends), the
position scipy's ``CubicSpline`` through their translations in the world frame
(``bc_type="natural"``: zero acceleration at the ends). Neither sees the metric
nor the coupling of rotation and translation.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

__all__ = ["naive_spline"]


def naive_spline(knots: np.ndarray, poses: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The naive spline through ``poses`` at ``knots``, evaluated at ``t``.

    Parameters
    ----------
    knots : ndarray, shape=[K]
        Increasing knot times (s), ``K >= 2``.
    poses : ndarray, shape=[K, 4, 4]
        The waypoints.
    t : ndarray, shape=[N]
        Times in ``[knots[0], knots[-1]]``.

    Returns
    -------
    ndarray, shape=[N, 4, 4]
        The poses at ``t``.
    """
    knots = np.asarray(knots, dtype=float)
    poses = np.asarray(poses, dtype=float)
    t = np.asarray(t, dtype=float)
    rot = RotationSpline(knots, Rotation.from_matrix(poses[:, :3, :3]))
    pos = CubicSpline(knots, poses[:, :3, 3], bc_type="natural")
    out = np.zeros((t.size, 4, 4))
    out[:, :3, :3] = rot(t).as_matrix()
    out[:, :3, 3] = pos(t)
    out[:, 3, 3] = 1.0
    return out
