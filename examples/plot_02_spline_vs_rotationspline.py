"""
A spline through waypoints against scipy's RotationSpline
=========================================================

Five attitudes at given times. scipy's :class:`~scipy.spatial.transform.RotationSpline`
is a C² cubic in rotation-vector coordinates; the Riemannian cubic
(``sasaki.spline.solve_spline("cubic", ...)``, for J = I) minimises
½∫‖∇_t Ṙ‖² among the curves through the same attitudes with the same end
velocities, so its integral of squared angular acceleration is no larger.
Both curves' angular acceleration and jerk are drawn below.
"""
import matplotlib.pyplot as plt
import numpy as np
from scipy.integrate import trapezoid
from scipy.spatial.transform import Rotation, RotationSpline

from sasaki.spline import solve_spline

times = np.array([0.0, 1.0, 2.5, 3.5, 5.0])
rots = Rotation.from_euler("xyz", [[0, 0, 0], [40, -20, 30], [90, 10, -20],
                                   [120, 45, 10], [150, 0, 60]], degrees=True)
ref = RotationSpline(times, rots)
sol = solve_spline("cubic", times, rots, J=np.eye(3),
                   Omega0=ref(times[0], 1), OmegaT=ref(times[-1], 1))

t = np.linspace(times[0], times[-1], 5001)
acc = {"RotationSpline": ref(t, 2), "Riemannian cubic": sol.field("W1", t)}
fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
for name, a in acc.items():
    cost = trapezoid(np.sum(a**2, axis=1), t)
    a1.plot(t, np.linalg.norm(a, axis=1), label=f"{name}: ∫|acc|² = {cost:.4f}")
    jerk = np.gradient(a, t, axis=0)
    # both cubics' jerk jumps at the knots: no difference quotient across one
    jerk[np.abs(t[:, None] - times).min(axis=1) < 2 * (t[1] - t[0])] = np.nan
    a2.plot(t, np.linalg.norm(jerk, axis=1), label=name)
    print(f"{name:17s} int |acc|^2 = {cost:.5f}")
for ax in (a1, a2):
    for tk in times:
        ax.axvline(tk, color="0.8", lw=0.8, ls=":")
a1.set_ylabel("|angular acceleration| (rad/s²)")
a2.set_ylabel("|jerk| (rad/s³)")
a2.set_xlabel("t (s)")
a1.legend()
fig.tight_layout()
