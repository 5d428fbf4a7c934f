"""Sweep throughput: one worker, the local pool, a local Dask cluster, the store's cost.

A point is the paper's two nominals (two BVP solves, two tracking runs at
the paper's 1001 samples); the points vary the rotation angle, the actuator's
C and the tension eps2 around the paper's values, so no two points share a
boundary problem (none is reused, see ``sasaki.sweep.point._MEMO``).
Tasks have the default size (``sweep.run.DEFAULT_BATCH`` points).
The pool's and the cluster's figures are given with and without their start
and shutdown (``sweep.run``'s ``running_seconds``: from the first task's
submission to the last result, the workers up and their libraries loaded).
Figures of one run (the machine is shared):

* one worker: serial in this process (``workers=0``), points/s;
* the pool with 2 workers, and its ratio to one worker (target >= 1.8);
* a Dask ``LocalCluster`` of 2 workers, its ratio to the pool (target >= 0.9);
* the store and the progress: 1 - (sum of the points' own seconds) / wall
  of the serial run (target <= 5 %);
* the issue's own baseline: the issue asks for 50 points/s where
  ``experiment.run`` without plots took about 54 ms, so a point must cost at
  most 20/54 = 0.370 of that run.  The benchmark times ``experiment.run`` of
  the commit the issue was filed against (:data:`ISSUE_COMMIT`, exported
  from this repository's history with ``git archive`` into a temporary
  folder) in a subprocess, once per round, and gives the serial point's
  time as a fraction of it: the machine-independent form of the 50
  points/s target (a faster machine meets 50 points/s by itself).  Without
  the repository's history (a source tarball) that row is left out.

Each figure is the median of ROUNDS rounds (default 3), a round being the
serial run, the pool and the cluster on the same points in turn, and each
ratio is taken within its round: the machine's speed drifts by tens of per
cent between minutes.

Run alone: ``python benchmarks/bench_sweep.py [POINTS [ROUNDS]]``.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the commit the throughput target was set against: its ``experiment.run`` took about
#: 54 ms per scenario on the machine of the issue, and 50 points/s is 20 ms
ISSUE_COMMIT = "8ba0f6c8931b165f99a7f6fee09855c7986a5c4d"
#: a point's time over that run's, at most: 20 ms / 54 ms
ISSUE_RATIO = 20.0 / 54.0

_BASELINE = """
import statistics, sys, time
from sasaki import experiment
from sasaki.scenario import builtin
s = builtin("paper")
experiment.run(s, None, plots=False)
ts = []
for _ in range({reps}):
    t = time.perf_counter()
    experiment.run(s, None, plots=False)
    ts.append(time.perf_counter() - t)
import sasaki.generated
for m in (experiment, sasaki.generated):
    assert m.__file__.startswith({root!r}), m.__file__
print(statistics.median(ts))
"""

SPEC = """
[sweep]
base = "paper"
nominals = ["natural_quintic_tension", "cubic"]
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


def _export_issue_commit(tmp: Path) -> Path | None:
    """:data:`ISSUE_COMMIT`'s tree under ``tmp``, or None without the git history."""
    repo = Path(__file__).resolve().parents[1]
    dest = tmp / "issue-baseline"
    dest.mkdir()
    try:
        archive = subprocess.run(["git", "-C", str(repo), "archive", ISSUE_COMMIT],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    # the package layout of pyproject's package-dir, so that sasaki.generated is that
    # commit's (else this checkout's editable install would supply its own)
    for sub in ("derive", "generated", "templates"):
        (dest / "sasaki" / sub).symlink_to(Path("..") / sub)
    return dest


def _issue_baseline(root: Path, reps: int = 40) -> float:
    """Median seconds of the issue commit's ``experiment.run`` (no plots), timed in a
    subprocess that imports that commit's package (its C built into the same cache)."""
    from sasaki.sweep.run import BLAS_ENV  # as a sweep's workers run

    env = dict(os.environ, PYTHONPATH=str(root), **BLAS_ENV)
    out = subprocess.run([sys.executable, "-c", _BASELINE.format(reps=reps, root=str(root))],
                         env=env, cwd=root, capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def _round(spec, tmp: Path, k: int, dask: bool, base: Path | None = None) -> dict:
    """One round: serial, pool and (with ``dask``) a LocalCluster on the same points."""
    from sasaki import sweep

    out = {}
    if base is not None:
        out["issue"] = _issue_baseline(base)
    out["wall1"], one = _timed_run(spec, tmp / f"one{k}", workers=0)
    df = sweep.load(tmp / f"one{k}")
    out["own"] = df["seconds"].sum()
    out["reused"] = int(df[[c for c in df.columns if c.endswith("bvp_reused")]].to_numpy().sum())
    out["run1"] = one["running_seconds"]
    out["wall2"], pool = _timed_run(spec, tmp / f"pool{k}", workers=2)
    out["run2"] = pool["running_seconds"]
    if dask:
        out["wall3"], d = _timed_run(spec, tmp / f"dask{k}", workers=2, dask_local=True)
        out["run3"] = d["running_seconds"]
    return out


def run(count: int = 256, rounds: int = 3) -> list[tuple[str, float, str, str]]:
    """Figures of ``rounds`` rounds (each: serial, pool, Dask, in turn), as medians:
    the machine's speed drifts between minutes, so each ratio is taken within a round."""
    from statistics import median

    from sasaki import sweep

    spec = sweep.loads_spec(SPEC.format(count=count))
    tiny = sweep.loads_spec(SPEC.format(count=2))
    try:
        import distributed  # noqa: F401
        dask = True
    except ImportError:
        dask = False
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # warm: C libraries loaded in this process (the pool's workers load theirs at start)
        sweep.run(tiny, tmp / "warm", workers=0, progress=False)
        base = _export_issue_commit(tmp)
        rs = [_round(spec, tmp, k, dask, base) for k in range(rounds)]

    def med(f):
        return median(f(r) for r in rs)

    rows = [
        ("one worker", med(lambda r: count / r["wall1"]), "points/s",
         f"{count} points x {rounds} rounds ({rs[0]['reused']} solves reused), target >= 50"),
        ("pool, 2 workers", med(lambda r: count / r["wall2"]), "points/s",
         "with its start and shutdown"),
        ("pool start + shutdown", med(lambda r: r["wall2"] - r["run2"]), "s",
         "2 spawned workers loading the C libraries"),
        ("pool, 2 workers, running", med(lambda r: count / r["run2"]), "points/s", "without them"),
        ("pool / one worker", med(lambda r: r["run1"] / r["run2"]), "x",
         "running, within a round; target >= 1.8"),
        ("store + progress share", med(lambda r: 1 - r["own"] / r["wall1"]), "",
         "of the serial run, target <= 0.05"),
    ]
    if "issue" in rs[0]:
        rows += [
            ("issue baseline experiment.run", med(lambda r: 1e3 * r["issue"]), "ms",
             f"commit {ISSUE_COMMIT[:7]}, no plots, median of 40 (54 ms on the issue's machine)"),
            ("point / issue baseline", med(lambda r: r["wall1"] / count / r["issue"]), "",
             f"serial, within a round; target <= {ISSUE_RATIO:.3f} (50 points/s at 54 ms)"),
        ]
    if dask:
        rows += [
            ("dask LocalCluster, 2 workers", med(lambda r: count / r["wall3"]), "points/s",
             "with its start"),
            ("dask start + shutdown", med(lambda r: r["wall3"] - r["run3"]), "s",
             "LocalCluster of 2 workers, C libraries loaded"),
            ("dask, running", med(lambda r: count / r["run3"]), "points/s", "without them"),
            ("dask / pool", med(lambda r: r["run2"] / r["run3"]), "x",
             "running, within a round; target >= 0.9"),
        ]
    return rows


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 256
    k = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    for name, value, unit, note in run(n, k):
        print(f"{name:<30s} {value:10.4g} {unit:<9s} {note}")
