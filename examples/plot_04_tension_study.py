"""
Which tension makes the quintic closest to the optimum?
=======================================================

For a few actuator time constants C, the natural quintic in tension's
feed-forward cost ½∫‖M_ff‖²_J over the minimum-command optimum of its class
(``sasaki.optimum.tension_study``), on a small grid of tensions. The full
study (``sasaki optimum``: five C, four ε₁, fifteen ε₂) takes minutes; this
grid takes seconds and shows the same trend: flat for small ε₂, rising beyond.
"""
import matplotlib.pyplot as plt
import numpy as np

from sasaki.optimum import tension_study
from sasaki.scenario import PAPER

eps2_grid = tuple(np.geomspace(0.01, 20.0, 15)[:13:2])  # every other point of the full grid
rows = tension_study(PAPER, Cs=(0.25, 0.75, 1.5), eps1_grid=(0.0, 0.01), eps2_grid=eps2_grid)

fig, ax = plt.subplots(figsize=(7, 4))
for row in rows:
    e2, ratio = np.array(row["curve"]).T
    ax.semilogx(e2, ratio, "o-", label=f"C = {row['C']} (best ε₁ = {row['eps1']})")
    print(f"C = {row['C']:4}: best ratio {row['ratio']:.4f} at eps1 = {row['eps1']}, "
          f"eps2 = {row['eps2']:.3g}; at the paper's tensions {row['ratio_paper']:.4f}")
ax.axvline(PAPER.eps2, color="0.6", ls=":", label="the paper's ε₂ = 0.5")
ax.set_xlabel("ε₂")
ax.set_ylabel("feed-forward cost / optimum")
ax.legend()
fig.tight_layout()
