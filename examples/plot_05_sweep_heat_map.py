"""
A 200-point sweep and its heat map
==================================

Does the quintic in tension beat the cubic on the command's L² norm beyond the
paper's one manoeuvre? A 20 × 10 grid over the horizon T and the actuator's
time constant C, every other datum the paper's, run serially into a Parquet
store (``sasaki.sweep``; ``sasaki sweep spec.toml --out DIR`` is the same from
the command line, on a process pool by default). The heat map is
``sasaki sweep plot``'s: (A − B)/B with its zero contour where the winner changes.
"""
import tempfile

from sasaki import sweep
from sasaki.sweep.plot import figure

spec = sweep.loads_spec("""
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
[grid]
"maneuver.T" = { range = [1.0, 6.0], count = 20 }
"actuator.C" = { range = [0.1, 2.0], count = 10, spacing = "log" }
""")
with tempfile.TemporaryDirectory(prefix="sweep-") as out:
    sweep.run(spec, out, workers=0, progress=False)       # workers=2: a spawn pool of 2
    table = sweep.load(out)
    fig = figure(out, metric="M_L2_J", nominals=("natural_quintic_tension", "cubic"))

print(len(table), "points,", int((table["status"] == "ok").sum()), "ok")
share = (table["natural_quintic_tension.M_L2_J"] < table["cubic.M_L2_J"]).mean()
print(f"the quintic has the smaller M_L2 at {share:.0%} of the points")
