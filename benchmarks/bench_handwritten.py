"""The generated SE(3) cubic rhs against a hand-written structured one, in C.

``generated/c_se3_cubic.c`` and ``benchmarks/handwritten/se3_cubic.c`` are
compiled together in one translation unit with the runtime's flags
(:data:`sasaki.c_source.DEFAULT_CFLAGS` plus the ISA flags of
:func:`sasaki.backends.build.build_shared`, never ``-ffast-math``); a C loop
calls each rhs ``ITERS`` times over 64 random poses and twists with one
random SPD metric, the two in turn, best of 9 each (the machine's speed drifts
between seconds).  Rows: ns per rhs call of each and their ratio (target:
generated <= 1.0 x hand-written); the machine and its load are printed with
them, since the figures are only comparable on a quiet machine.
``tests/test_handwritten_se3.py`` checks that the two compute the same rhs.

``python benchmarks/bench_handwritten.py`` prints the rows; ``benchmarks/run.py``
collects every ``bench_*.py``'s ``run()``.
"""
from __future__ import annotations

import ctypes
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_rhs  # noqa: E402

NAME = "se3_cubic"
N = 34
ITERS = 1_000_000

#: bench_rhs's C loop (``bench_loop(which, iters, Y, P, sink)``: the generated
#: ``eval_rhs`` for ``which = 0``, the hand-written rhs for 1) on this rhs
_HARNESS = bench_rhs._HARNESS.replace("handwritten_quintic_rhs", f"handwritten_{NAME}_rhs")


def _inputs(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """64 states (a pose, three twists) and the packed ``[I, Iinv]`` of a random SPD metric."""
    rng = np.random.default_rng(seed)
    Y = np.empty((64, N))
    for row in Y:
        g = np.eye(4)
        g[:3, :3] = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
        g[:3, 3] = rng.normal(size=3)
        row[:16] = g.ravel()
        row[16:] = rng.normal(size=N - 16)
    A = rng.standard_normal((6, 6))
    I = A @ A.T + 0.5 * np.eye(6)  # noqa: E741
    return Y, np.concatenate([I.ravel(), np.linalg.inv(I).ravel()])


def machine() -> str:
    """The processor, the core count and the 1-minute load average."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}"


def run(iters: int = ITERS, directory=None) -> list[tuple[str, float, str, str]]:
    """``(name, value, unit, note)`` rows: ns per rhs of each, and the ratio.

    ``directory``: where ``c_se3_cubic.c`` is (default: the generated package).
    """
    from sasaki.backends import generated_dir
    from sasaki.backends.build import build_shared

    harness = _HARNESS % {
        "generated": (Path(directory or generated_dir()) / f"c_{NAME}.c").read_text(),
        "handwritten": (HERE / "handwritten" / f"{NAME}.c").read_text(),
    }
    lib = ctypes.CDLL(str(build_shared(harness, "bench_handwritten")))
    loop = lib.bench_loop
    loop.argtypes = [ctypes.c_int, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    loop.restype = ctypes.c_double
    Y, P = _inputs()
    sink = np.zeros(1)
    ts: dict[int, list[float]] = {0: [], 1: []}
    for _ in range(9):
        for which in (0, 1):
            ts[which].append(loop(which, iters, Y.ctypes.data, P.ctypes.data, sink.ctypes.data))
    t_gen, t_hand = min(ts[0]), min(ts[1])
    where = machine()
    return [
        (f"C loop: generated {NAME} rhs", t_gen, "ns/rhs", where),
        (f"C loop: hand-written structured {NAME} rhs", t_hand, "ns/rhs", ""),
        ("ratio generated / hand-written", t_gen / t_hand, "", "target <= 1.0"),
    ]


if __name__ == "__main__":
    t = time.perf_counter()
    print(bench_rhs.format_rows(run()))
    print(f"({time.perf_counter() - t:.1f} s)")
