"""
A rest-to-rest manoeuvre by three functionals
=============================================

The paper's body (its J, actuator C and K) turns through 90° about a tilted
axis in 3 s, starting and ending at rest. Three nominal trajectories: the
Riemannian cubic, the natural quintic in tension (the paper's ε₁ = 0.01,
ε₂ = 0.5) and the minimum-command optimum (``min_command``: the end torques
free, like the other two's, so M = 0 at both ends), started from the quintic's
curve so that it is the optimum of the quintic's class. For each, the torque
τ = J W1 and the feed-forward command M = J(C(W2 − ∇_{W0}W1) + W1)/K that flies
it exactly (``sasaki.command``).
"""
import matplotlib.pyplot as plt
import numpy as np

from sasaki.bvp import solve_bvp
from sasaki.command import command, torque
from sasaki.scenario import PAPER

J, C, K = np.asarray(PAPER.J, float), PAPER.C, PAPER.K
axis = np.array([1.0, 1.0, 0.5]) / np.linalg.norm([1.0, 1.0, 0.5])
data = dict(T=3.0, R0=np.eye(3), RT=np.deg2rad(90.0) * axis, Omega0=np.zeros(3),
            OmegaT=np.zeros(3), J=J)
sols = {
    "cubic": solve_bvp("cubic", **data),
    "natural quintic in tension": solve_bvp("natural_quintic_tension", **data,
                                            eps1=0.01, eps2=0.5),
}
sols["minimum command"] = solve_bvp("min_command", **data, C=C, K=K,
                                    initial=sols["natural quintic in tension"])

t = np.linspace(0.0, data["T"], 601)
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.6), sharex=True)
for name, sol in sols.items():
    W0, W1, W2 = (sol.field(k, t) for k in ("W0", "W1", "W2"))
    tau, M = torque(J, W1), command(J, C, K, W0, W1, W2)
    a1.plot(t, np.linalg.norm(tau, axis=1), label=name)
    a2.plot(t, np.linalg.norm(M, axis=1), label=name)
    print(f"{name:27s} 1/2 int |M|_J^2 = {sol.feedforward_cost(C, K):.4f}")
a1.set_title("|τ| (N m)")
a2.set_title("|M| (command)")
for ax in (a1, a2):
    ax.set_xlabel("t (s)")
a2.legend()
fig.tight_layout()
