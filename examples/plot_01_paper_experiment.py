"""
The paper's experiment
======================

The section "Numerical Simulations" of the paper, end to end: the natural
quintic in tension and the Riemannian cubic are solved as boundary problems
for the paper's data, and each is tracked by the closed loop with first-order
actuator dynamics and a saturated command, from a 25° offset. This is what
``make demo`` (``sasaki paper``) computes, without writing files.
"""
import matplotlib.pyplot as plt

from sasaki import experiment
from sasaki.scenario import PAPER

results = {}
for nominal in PAPER.nominals:
    sol = experiment.plan(PAPER, nominal)          # the boundary problem
    results[nominal] = experiment.track(PAPER, nominal, sol)

fig, axes = plt.subplots(1, 4, figsize=(13, 3.2), sharex=True)
for nominal, res in results.items():
    for ax, key in zip(axes, ("eR", "eOmega", "etau", "M_L2")):
        ax.plot(res.t, res.norms[key], label=nominal)
        ax.set_title(key if key == "M_L2" else f"|{key}|_J")
for ax in axes:
    ax.set_xlabel("t (s)")
axes[0].legend()
fig.tight_layout()

for nominal, res in results.items():
    print(f"{nominal:24s} final L2 of u {res.norms['u_L2'][-1]:.5f}, "
          f"of M {res.norms['M_L2'][-1]:.5f}")
