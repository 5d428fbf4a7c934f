"""One SE(3) sweep point against one SO(3) point: same run, same backend, same nominals.

A point is :func:`sasaki.sweep.point.run_point`: each nominal's boundary problem
and its tracking run.  The SO(3) point is the paper's scenario (1001 samples, 2000
CF4 steps), the SE(3) point ``se3-auv`` (201 samples, 1600 steps), each with the
natural quintic in tension and the cubic, on the C backend (the SE(3) closed
loops compile once, 100-200 s CPU each, into the build cache; the first, untimed,
round loads them).  Neither scenario saturates, so both tracking runs are the C
integrator without switch location (``tracking._integrate_limited``); a saturated
run of either group locates its switches in the same C kernel (``kernels/located.h``),
which this benchmark does not measure.  The solve memo (``sweep.point._MEMO``) is
cleared before every point, so every point solves its boundary problems.

Each round runs the two points in turn; the figure is the median over ROUNDS rounds
(default 21: a point takes a fraction of a second) of the ratio within a round (the
machine's speed drifts between minutes).  Target: SE(3) / SO(3) <= 3.

Run alone: ``python benchmarks/bench_sweep_se3.py [ROUNDS]``.
"""
from __future__ import annotations

import os
import statistics
import sys

#: the target of the ratio SE(3) point / SO(3) point
TARGET = 3.0
_SPEC = """
[sweep]
base = "{base}"
nominals = ["natural_quintic_tension", "cubic"]
time_limit = 600.0
[grid]
"actuator.C" = {{ values = [{C}] }}
"""


def _specs():
    from sasaki import sweep

    return {"SO3": sweep.loads_spec(_SPEC.format(base="paper", C=0.75)),
            "SE3": sweep.loads_spec(_SPEC.format(base="se3-auv", C=0.5))}


def _point(spec, backend: str) -> dict:
    from sasaki.sweep import point

    point._MEMO.clear()  # every point solves its own boundary problems
    row = point.run_point(spec, 0, backend)
    if row["status"] != "ok":
        raise RuntimeError(f"the {spec.group} point failed: {row['error']}")
    return row


def _parts(row: dict, nominals) -> str:
    return ", ".join(f"{n}: BVP {row[f'{n}.bvp_seconds']:.2f} s + tracking "
                     f"{row[f'{n}.sim_seconds']:.2f} s" for n in nominals)


def measure(rounds: int = 21, backend: str = "c") -> dict:
    """``{"ratio": median SE(3)/SO(3), "ratios", "SO3": median s, "SE3": median s,
    "rows": the last round's rows, "nominals"}``."""
    specs = _specs()
    for s in specs.values():  # load (and on a fresh cache compile) every system, untimed
        _point(s, backend)
    times: dict[str, list[float]] = {"SO3": [], "SE3": []}
    ratios, rows = [], {}
    for _ in range(rounds):
        for g, s in specs.items():
            rows[g] = _point(s, backend)
            times[g].append(rows[g]["seconds"])
        ratios.append(times["SE3"][-1] / times["SO3"][-1])
    return {"ratio": statistics.median(ratios), "ratios": ratios,
            "SO3": statistics.median(times["SO3"]), "SE3": statistics.median(times["SE3"]),
            "rows": rows, "nominals": specs["SO3"].nominals}


def run() -> list[tuple[str, float, str, str]]:
    """The rows of ``make bench`` (``benchmarks/run.py``)."""
    out = measure()
    return [("sweep point SO(3), paper", out["SO3"], "s", "2 nominals, C"),
            ("sweep point SE(3), se3-auv", out["SE3"], "s", "2 nominals, C"),
            ("SE(3) / SO(3) point", out["ratio"], "x", f"target <= {TARGET:g}")]


def main(argv: list[str]) -> int:
    rounds = int(argv[0]) if argv else 21
    load = os.getloadavg()
    out = measure(rounds)
    print(f"load average before: {load[0]:.2f}, after: {os.getloadavg()[0]:.2f}")
    for g in ("SO3", "SE3"):
        print(f"{g} point: median {out[g]:.3f} s ({_parts(out['rows'][g], out['nominals'])})")
    print(f"SE(3) / SO(3): median {out['ratio']:.2f} over {rounds} rounds "
          f"({', '.join(f'{r:.2f}' for r in out['ratios'])}); target <= {TARGET:g}: "
          f"{'met' if out['ratio'] <= TARGET else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
