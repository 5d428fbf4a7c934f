"""
The theory check's verdicts, claim by manifold
==============================================

``make derive`` judges the paper's general-manifold claims in coordinates on
four manifolds (``derive/theory/``) and writes ``generated/theory_check.json``.
This draws its verdicts as a matrix: a claim that holds everywhere is a
statement of the paper confirmed; a claim that fails has a corrected form in
the report (see the theory check page).
"""
import json
from importlib.resources import files

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

rows = json.loads(files("sasaki.generated").joinpath("theory_check.json").read_text())["rows"]
claims = list(dict.fromkeys(r["claim"] for r in rows))
manifolds = list(dict.fromkeys(r["manifold"] for r in rows))
verdicts = sorted({r["verdict"] for r in rows})
code = {v: i for i, v in enumerate(verdicts)}
M = np.full((len(claims), len(manifolds)), np.nan)
for r in rows:
    M[claims.index(r["claim"]), manifolds.index(r["manifold"])] = code[r["verdict"]]

fig, ax = plt.subplots(figsize=(6.5, 0.42 * len(claims) + 1.2))
palette = {"HOLDS": "#8fd19e", "FAILS": "#f4a3a3"}
cmap = ListedColormap([palette.get(v, "#dddddd") for v in verdicts])
ax.imshow(M, cmap=cmap, vmin=-0.5, vmax=len(verdicts) - 0.5, aspect="auto")
for (i, j), v in np.ndenumerate(M):
    ax.text(j, i, verdicts[int(v)], ha="center", va="center", fontsize=8)
ax.set_xticks(range(len(manifolds)), manifolds)
ax.set_yticks(range(len(claims)), claims, fontsize=8)
ax.set_title("theory check: verdict per claim and manifold")
fig.tight_layout()
for v in verdicts:
    print(v, int(np.sum(M == code[v])))
