"""Sweep throughput (issue 14): one worker, the local pool, a local Dask cluster, the store's cost.

A point is the paper's two nominals (two BVP solves, two tracking runs at
the paper's 1001 samples); the points vary the rotation angle, the actuator's
C and the tension eps2 around the paper's values, so no two points share a
boundary problem (none is reused, see ``sasaki.sweep.point._MEMO``).
The pool's and the cluster's figures are given with and without their start
and shutdown (``sweep.run``'s ``running_seconds``: from the first task's
submission to the last result, the workers up and their libraries loaded).
Figures of one run (the machine is shared):

* one worker: serial in this process (``workers=0``), points/s;
* the pool with 2 workers, and its ratio to one worker (target >= 1.8);
* a Dask ``LocalCluster`` of 2 workers, its ratio to the pool (target >= 0.9);
* the store and the progress: 1 - (sum of the points' own seconds) / wall
  of the serial run (target <= 5 %).

Run alone: ``python benchmarks/bench_sweep.py [POINTS]``.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

SPEC = """
[sweep]
base = "paper"
nominals = ["quintic_tension", "cubic"]
batch = 16
[random]
method = "sobol"
count = {count}
seed = 1
[random.axes]
"actuator.C" = {{ range = [0.4, 1.2] }}
"nominal.eps2" = {{ range = [0.2, 1.0] }}
rotation_angle_deg = {{ range = [100.0, 170.0] }}
"""


def _timed_run(spec, out, **kw) -> tuple[float, dict]:
    from sasaki import sweep

    t = time.perf_counter()
    stats = sweep.run(spec, out, progress=False, **kw)
    return time.perf_counter() - t, stats


def run(count: int = 256) -> list[tuple[str, float, str, str]]:
    from sasaki import sweep

    spec = sweep.loads_spec(SPEC.format(count=count))
    tiny = sweep.loads_spec(SPEC.format(count=2))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # warm: C libraries loaded in this process (the pool's workers load theirs at start)
        sweep.run(tiny, tmp / "warm", workers=0, progress=False)
        wall1, one = _timed_run(spec, tmp / "one", workers=0)
        df = sweep.load(tmp / "one")
        own = df["seconds"].sum()
        reused = int(df[[c for c in df.columns if c.endswith("bvp_reused")]].to_numpy().sum())
        wall2, pool = _timed_run(spec, tmp / "pool", workers=2)
        run1, run2 = one["running_seconds"], pool["running_seconds"]
        rows += [
            ("one worker", count / wall1, "points/s", f"{count} points ({reused} solves "
                                                     "reused), target >= 50"),
            ("pool, 2 workers", count / wall2, "points/s", "with its start and shutdown"),
            ("pool start + shutdown", wall2 - run2, "s",
             "2 spawned workers loading the C libraries"),
            ("pool, 2 workers, running", count / run2, "points/s", "without them"),
            ("pool / one worker", run1 / run2, "x", "running; target >= 1.8"),
            ("store + progress share", 1 - own / wall1, "", "of the serial run, target <= 0.05"),
        ]
        try:
            import distributed  # noqa: F401
        except ImportError:
            return rows
        wall3, dask = _timed_run(spec, tmp / "dask", workers=2, dask_local=True)
        run3 = dask["running_seconds"]
        rows += [("dask LocalCluster, 2 workers", count / wall3, "points/s", "with its start"),
                 ("dask start + shutdown", wall3 - run3, "s",
                  "LocalCluster of 2 workers, C libraries loaded"),
                 ("dask, running", count / run3, "points/s", "without them"),
                 ("dask / pool", run2 / run3, "x", "running; target >= 0.9")]
    return rows


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 256
    for name, value, unit, note in run(n):
        print(f"{name:<30s} {value:10.4g} {unit:<9s} {note}")
