"""
Sasaki geodesics conserve their energy
======================================

A geodesic of the Sasaki metric on TSO(3) (the generated system
``sasaki_tso3``: R, η, Ω, Λ) conserves ⟨⟨Γ̇, Γ̇⟩⟩ = ‖Ω‖²_J + ‖Λ‖²_J. CF4 is a
fourth-order Lie-group integrator, so the energy drift over a fixed horizon
falls at least 2⁴ = 16-fold each time the step is halved (the measured ratios
are printed below). The inertia is a full symmetric positive-definite
matrix, so no symmetry helps.
"""
import matplotlib.pyplot as plt
import numpy as np

from sasaki.integration import integrate
from sasaki.layouts import slices

rng = np.random.default_rng(6)
A = rng.standard_normal((3, 3))
J = A @ A.T + 0.5 * np.eye(3)
sl = slices("sasaki_tso3")
y0 = np.concatenate([np.eye(3).ravel(), rng.normal(size=9) * 0.5])
T = 4.0


def energy(states):
    return sum(np.einsum("ki,ij,kj->k", states[:, sl[v]], J, states[:, sl[v]])
               for v in ("Omega", "Lambda"))


steps = [50, 100, 200, 400, 800]
drift = []
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
for n in steps:
    tr = integrate("sasaki_tso3", y0, T, n_steps=n, J=J)
    e = energy(tr.states)
    drift.append(np.abs(e - e[0]).max() / e[0])
    a1.semilogy(tr.t, np.abs(e - e[0]) / e[0] + 1e-17, label=f"h = {T / n:.3g} s")
a1.set_xlabel("t (s)")
a1.set_ylabel("relative energy error")
a1.legend(fontsize=8)
a2.loglog([T / n for n in steps], drift, "o-", label="max drift")
h = np.array([T / n for n in steps])
a2.loglog(h, drift[-1] * (h / h[-1]) ** 4, "k:", label="slope 4")
a2.set_xlabel("step h (s)")
a2.legend()
fig.tight_layout()
print("drift ratios on halving:", np.round(np.array(drift[:-1]) / np.array(drift[1:]), 1))
