"""An SE(3) tracking run with its saturation switches located in C, against the Python loop.

One located CF4 run (``sasaki.tracking._integrate_located``, the scenario's own steps)
of each case, measured in one process: the C kernel (``kernels/located.h``, one call),
the Python loop (``_integrate_located_py``, scipy's brentq) on the C steps and on the
numpy steps; and the SO(3) paper run in C beside them. Cases: ``se3-docking`` (cubic
nominal) with ``actuator.M_max = 0.1``, so that its first seconds saturate, and the
paper's scenario lifted to SE(3) (quintic in tension, ``tests/test_se3_scenario.py``).
C runs best of ``--repeat``, numpy runs once.

Run: ``python benchmarks/bench_se3_located.py [--repeat 5]``; prints a markdown table
(machine, load, date).
"""
from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import UTC, datetime

import numpy as np

Z = [0.0, 0.0, 0.0]


def _cases():
    from sasaki import scenario as sc

    lifted = sc.PAPER.with_(group="SE3", m=2.5, p0=Z, pT=Z, V0=Z, VT=Z, k_p=3.0, k_v=2.0,
                            offset_position=Z, offset_V=Z, force0=Z)
    return [("se3-docking, M_max = 0.1, cubic", sc.builtin("se3-docking").with_(M_max=0.1),
             "cubic"),
            ("paper lifted to SE(3), quintic", lifted, "natural_quintic_tension"),
            ("SO(3) paper, quintic", sc.PAPER, "natural_quintic_tension")]


def _timed(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _row(label, s, nominal, repeat) -> list[str]:
    from sasaki.dynamics import load_system
    from sasaki.experiment import plan
    from sasaki.tracking import (
        _integrate_located,
        _integrate_located_py,
        initial_state,
        tracking_params,
        tracking_system,
    )

    y0 = initial_state(s, nominal, plan(s, nominal, "numpy").y0)
    name, p = tracking_system(s, nominal), tracking_params(s, nominal)
    h, n = s.T / s.n_steps, s.n_steps
    c, py = load_system(name, "c").bind(**p), load_system(name, "numpy").bind(**p)
    M_raw = c.system.output_slices["M_raw"]
    t_c, (yc, ev) = _timed(lambda: _integrate_located(c, y0, h, n, s.M_max, M_raw), repeat)
    cells = [label, str(n), str(len(ev)), f"{1e3 * t_c:.1f} ms"]
    if s.group == "SE3":
        t_pc, (yp, ev_p) = _timed(
            lambda: _integrate_located_py(c, y0, h, n, s.M_max, M_raw), repeat)
        t_pn, _ = _timed(lambda: _integrate_located_py(py, y0, h, n, s.M_max, M_raw), 1)
        gap = max(float(np.abs(np.subtract(ev, ev_p)).max()), float(np.abs(yc - yp).max()))
        cells += [f"{1e3 * t_pc:.1f} ms", f"{t_pn:.2f} s", f"{t_pc / t_c:.1f}x",
                  f"{t_pn / t_c:.0f}x", f"{gap:.1e}"]
    else:
        cells += ["", "", "", "", ""]
    return cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    load0 = os.getloadavg()
    rows = [_row(*case, args.repeat) for case in _cases()]
    load1 = os.getloadavg()
    print(f"{datetime.now(UTC):%Y-%m-%d %H:%M} UTC, {platform.machine()}, "
          f"{os.cpu_count()} cores, load {'/'.join(f'{x:.2f}' for x in load0)} at the "
          f"start, {'/'.join(f'{x:.2f}' for x in load1)} at the end; C best of "
          f"{args.repeat}, numpy once\n")
    print("| case | steps | switches | C located | Python loop, C steps | Python loop, numpy "
          "| C vs Python/C | C vs Python/numpy | max gap (switch times, states) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


if __name__ == "__main__":
    main()
